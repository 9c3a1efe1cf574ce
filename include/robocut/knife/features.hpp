// Trial cuts and their force features (the paper's knife-selection module).
#pragma once

#include <limits>
#include <string>
#include <vector>

namespace robocut::knife {

/// One trial cut: a fixed-parameter cut with the fruit knife, halted after `samples` samples.
struct TrialCut {
  double fz_n = -5.0;    ///< target force Fz~ [N]
  double vs_cm_s = 0.0;  ///< sawing speed Vs~ [cm/s]
  bool operator==(const TrialCut&) const = default;
};

/// How features are computed: which trial cuts, how many samples, what to drop and average.
/// Default: the paper's pair (-5 N, 0) and (-10 N, 0.5 cm/s), 200 samples, drop 50 + 50, average
/// Fx and Fz over the middle 100: 4 features.
struct FeatureSpec {
  std::vector<TrialCut> trials{{-5.0, 0.0}, {-10.0, 0.5}};
  int samples = 200;
  int drop_first = 50;
  int drop_last = 50;
  /// Average |Fx| rather than Fx: the sign of Fx follows the stroke direction, which says
  /// nothing about the food (default true; the paper does not say which it used).
  bool fx_abs = true;
  /// A third feature per trial beside the paper's two: how far the knife went down over the
  /// averaged samples [mm] (with the admittance force loop: the food's compliance at the trial's
  /// force). Off by default: the paper's four features.
  bool descent = false;

  [[nodiscard]] int per_trial() const { return descent ? 3 : 2; }
  [[nodiscard]] int feature_count() const { return per_trial() * static_cast<int>(trials.size()); }
  /// Canonical text, e.g. "trials=-5:0,-10:0.5;samples=200;drop=50,50;fx=abs", with
  /// ";descent=on" appended when the descent is a feature. Stored in models.
  [[nodiscard]] std::string to_string() const;
  /// Inverse of to_string(); throws FormatError naming what is wrong.
  static FeatureSpec parse(const std::string& s);
  /// Throws UsageError if the numbers do not make sense (nothing left after dropping, ...).
  void validate() const;
  bool operator==(const FeatureSpec&) const = default;
};

/// Mean Fx (or |Fx|) and mean Fz over samples [drop_first, samples - drop_last) of one trial.
/// `fx`, `fz`: the measured task-frame forces of the trial, at least spec.samples long.
/// Throws UsageError if too short or a value is not finite.
struct TrialFeatures {
  double fx_n = 0;
  double fz_n = 0;
  /// TCP height at the first averaged sample minus at the last [mm] (> 0: went down); NaN when
  /// the heights were not given.
  double descent_mm = std::numeric_limits<double>::quiet_NaN();
};
TrialFeatures trial_features(const std::vector<double>& fx, const std::vector<double>& fz,
                             const FeatureSpec& spec);
/// The same, with the TCP height [m] of every sample (`z`, at least spec.samples long): also
/// the descent. Throws UsageError if too short or a value is not finite.
TrialFeatures trial_features(const std::vector<double>& fx, const std::vector<double>& fz,
                             const std::vector<double>& z, const FeatureSpec& spec);

}  // namespace robocut::knife
