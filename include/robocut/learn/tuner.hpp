// A few-trial tuner of the two constant set-points (Fz~, Vs~) of one food: Bayesian optimisation
// with a Gaussian-process surrogate of the slice reward R over the set-point box and expected
// improvement, optionally "safe": a second GP models the slice's peak |Fz| and a candidate is
// only tried when its upper confidence bound stays under a bound.
//
// One slice is one evaluation: the tuner proposes (next()), the slice is cut with those constant
// set-points, its R (the shared reward, learn/metrics.hpp) and peak force are reported (tell()).
// Ask/tell, so the same object runs between lockstep slices (eval::run_tuned) and on the daemon's
// learner thread between slices of a cut (robocutctl cut --policy tuned).
//
// Deterministic for a seed: the initial design is seeded, the acquisition is maximised over a
// fixed grid (ties to the lowest index), the GP hyper-parameters by marginal likelihood over a
// fixed set of length scales.
//
// Thread contract: not thread-safe; one thread (the learner's). Allocates: never on an RT thread.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace robocut::learn {

struct TunerOptions {
  double fz_min_n = -30, fz_max_n = -2;  ///< Fz~ range searched [N] (pressing down < 0)
  double vs_min_cm_s = 0, vs_max_cm_s = 2;
  /// The first point tried (the paper's fixed policy for the knife, or a pre-tuned point).
  double start_fz_n = -30, start_vs_cm_s = 0;
  int initial = 3;          ///< design points (the start included) before the surrogate decides
  double peak_bound_n = 0;  ///< > 0: safe mode, predicted peak |Fz| + beta sigma under this [N]
  double beta = 2.0;        ///< confidence multiplier of the safe bound
  double xi = 0.01;         ///< EI exploration margin, in units of the reward's std
  int grid = 41;            ///< acquisition grid per axis (>= 5)
  std::uint64_t seed = 1;
  /// Throws UsageError naming the field when a value is out of range.
  void validate() const;
};

struct TunerTrial {
  double fz_n = 0, vs_cm_s = 0;
  double reward = 0;
  double peak_fz_n = 0;  ///< magnitude
  bool cut = true;
};

struct TunerPoint {
  double fz_n = 0, vs_cm_s = 0;
  double mean = 0, sd = 0;     ///< the surrogate's prediction of R there (0 before a fit)
  double ei = 0;               ///< expected improvement (0 for design points)
  bool design = false;         ///< from the initial design, not the surrogate
  bool safe_fallback = false;  ///< no grid point was predicted safe: the safest was taken
};

class SetPointTuner {
 public:
  explicit SetPointTuner(const TunerOptions& opt);
  /// The point to cut next.
  [[nodiscard]] TunerPoint next() const;
  /// The result of cutting at (fz, vs). Non-finite values throw UsageError.
  void tell(const TunerTrial& t);
  /// The recommendation: the tried point with the highest posterior mean of R (among tried
  /// points that cut and, in safe mode, kept the bound); the start before any trial.
  [[nodiscard]] TunerPoint best() const;
  [[nodiscard]] const std::vector<TunerTrial>& trials() const noexcept { return trials_; }
  [[nodiscard]] const TunerOptions& options() const noexcept { return opt_; }
  /// The surrogate's mean and sd of R at a point (tests, plots).
  [[nodiscard]] TunerPoint predict(double fz_n, double vs_cm_s) const;

 private:
  void refit();
  TunerOptions opt_;
  std::vector<TunerTrial> trials_;
  std::vector<double> design_;  // initial design, unit coordinates, pairs
  // The fitted surrogates (R; peak), rebuilt on every tell.
  struct Fit {
    std::vector<double> x;      // unit coordinates, pairs
    std::vector<double> alpha;  // K^-1 (y - mean) / scale
    std::vector<double> chol;   // lower Cholesky factor, row-major n x n
    double mean = 0, scale = 1, length = 0.3, noise = 1e-3;
    int n = 0;
  };
  Fit r_fit_, peak_fit_;
  static Fit fit(const std::vector<double>& x, const std::vector<double>& y);
  static void predict(const Fit& f, double u, double v, double& mean, double& sd);
};

}  // namespace robocut::learn
