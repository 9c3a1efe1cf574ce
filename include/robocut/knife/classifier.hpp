// Knife classifier: C-SVC with an RBF kernel trained by libsvm, C and gamma chosen by seeded,
// stratified k-fold cross-validation on the training set only; min-max scaling to [-1, 1] fitted
// on the training set and stored with the model.
//
// After training, the support vectors are copied out of libsvm into KnifeModel: prediction is our
// own decision function (allocation-free, locale-free, RT-safe), and the model file is our own
// versioned, checksummed text format written atomically, with the feature spec inside.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "robocut/knife/dataset.hpp"
#include "robocut/knife/features.hpp"

namespace robocut::knife {

inline constexpr int kMaxFeatures = 16;
inline constexpr int kModelVersion = 1;

struct GridOptions {
  std::vector<double> log2_c{-5, -3, -1, 1, 3, 5, 7, 9, 11, 13, 15};  ///< libsvm grid.py default
  std::vector<double> log2_gamma{3, 1, -1, -3, -5, -7, -9, -11, -13, -15};
  int folds = 5;
  std::uint64_t seed = 1;  ///< fold assignment
};

struct Prediction {
  int y = 0;            ///< +1 serrated, -1 fruit
  double decision = 0;  ///< signed distance-like margin: > 0 serrated
};

class KnifeModel {
 public:
  FeatureSpec spec;
  std::vector<double> scale_lo, scale_hi;  ///< per feature, fitted on the training set
  double c = 1, gamma = 0.25, rho = 0;
  std::vector<double> coef;  ///< y_i alpha_i per support vector (sign: serrated +)
  std::vector<double> sv;    ///< support vectors, scaled, row-major (n_sv x n_feat)
  double cv_accuracy = 0;    ///< best cross-validation accuracy in the grid
  int n_train = 0;
  std::string trained_on;  ///< foods in the training set, comma separated

  [[nodiscard]] int features() const { return static_cast<int>(scale_lo.size()); }
  [[nodiscard]] int support_vectors() const { return static_cast<int>(coef.size()); }

  /// Decision value for raw (unscaled) features `x` (features() of them). RT-safe: no allocation.
  [[nodiscard]] double decision(const double* x) const noexcept;
  [[nodiscard]] Prediction predict(const std::vector<double>& x) const;

  /// Text of the model file (version, checksum, spec, scaling, SVs).
  [[nodiscard]] std::string serialize() const;
  /// Parse a model file's text. Throws FormatError for a wrong magic or version, a checksum
  /// mismatch, truncation or a bad number; `source` names the file in messages.
  static KnifeModel deserialize(const std::string& text, const std::string& source);
  /// Atomic save (temporary file, fsync, rename).
  void save(const std::string& path) const;
  /// Load; if `expected` is given, a model trained on another feature spec is refused
  /// (UsageError naming both).
  static KnifeModel load(const std::string& path, const FeatureSpec* expected = nullptr);
};

struct TrainReport {
  double best_log2_c = 0, best_log2_gamma = 0;
  double cv_accuracy = 0;
  int evaluated = 0;  ///< grid points tried
};

/// Train on `train` (checked with check_trainable). Deterministic for a given grid seed.
KnifeModel train_model(const std::vector<Sample>& train, const FeatureSpec& spec,
                       const GridOptions& grid = {}, TrainReport* report = nullptr);

/// Fraction of `samples` the model classifies correctly.
double accuracy(const KnifeModel& m, const std::vector<Sample>& samples);

/// For tests: decision value libsvm itself computes for the same training and parameters, to
/// check that the exported decision function is exact.
double libsvm_reference_decision(const std::vector<Sample>& train, const KnifeModel& m,
                                 const std::vector<double>& x);

}  // namespace robocut::knife
