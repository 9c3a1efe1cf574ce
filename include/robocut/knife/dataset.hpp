// Trial-cut datasets: one CSV row per trial cut, grouped into classifier samples by food and
// repetition. Written by `robocut-knife collect` and by the daemon when a lab records its own
// trial cuts; read by `robocut-knife train|eval|experiment`.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "robocut/knife/features.hpp"

namespace robocut::knife {

/// The header of a dataset written now; descent_mm is empty for a trial recorded without it.
inline constexpr const char* kDatasetHeader =
    "food,label,rep,seed,fz_n,vs_cm_s,fx_mean_n,fz_mean_n,descent_mm";
/// The header of datasets written before the descent feature: still read (and appended to).
inline constexpr const char* kDatasetHeaderV1 =
    "food,label,rep,seed,fz_n,vs_cm_s,fx_mean_n,fz_mean_n";

struct TrialRow {
  std::string food;
  std::string label;  ///< "fruit" or "serrated"
  int rep = 0;        ///< repetition (sample) index: rows of one rep form one sample
  std::uint64_t seed = 0;
  double fz_n = 0, vs_cm_s = 0;                                  ///< the trial cut's set-points
  double fx_mean_n = 0, fz_mean_n = 0;                           ///< its features
  double descent_mm = std::numeric_limits<double>::quiet_NaN();  ///< NaN: not recorded
};

/// Class encoding of the classifier: +1 switch to the serrated knife, -1 keep the fruit knife.
int label_sign(const std::string& label);
const char* label_name(int sign);

struct Sample {
  std::string food;
  int rep = 0;
  int y = 0;              ///< +1 serrated, -1 fruit
  std::vector<double> x;  ///< features in FeatureSpec order
};

class Dataset {
 public:
  std::vector<TrialRow> rows;

  /// Load; throws FormatError naming file:line for a wrong header, a missing column, a non-number
  /// or NaN, an unknown label.
  static Dataset load(const std::string& path);
  /// Write atomically (all rows). Throws IoError.
  void save(const std::string& path) const;
  /// Append rows to `path`, creating it with a header if needed.
  static void append(const std::string& path, const std::vector<TrialRow>& rows);

  /// Classifier samples for `spec`: for every (food, rep) the rows of each trial cut in spec
  /// order. Throws UsageError if a (food, rep) lacks one of the trials, or if no row matches,
  /// or (spec.descent) a row has no descent recorded.
  [[nodiscard]] std::vector<Sample> samples(const FeatureSpec& spec) const;
};

/// Checks a training set: throws UsageError if it has one class only or fewer samples than
/// `folds` (naming the counts).
void check_trainable(const std::vector<Sample>& s, int folds);

}  // namespace robocut::knife
