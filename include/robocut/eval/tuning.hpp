// Constant set-points per slice in lockstep, through the daemon's control step: the paper's fixed
// policy (run_constant) and the few-trial tuner (run_tuned, learn/tuner.hpp), which proposes a
// point per slice on the same hand-off the daemon uses (learn/tuned_source.hpp): published
// between slices, taken at a slice's first policy tick. One food item, one cut request, a fresh
// cross-section per slice, as in eval::run_ppo.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "robocut/learn/metrics.hpp"
#include "robocut/learn/tuner.hpp"
#include "robocut/sim/lockstep.hpp"

namespace robocut::eval {

struct TunedSlice {
  learn::SliceMetrics metrics;
  double fz_n = 0, vs_cm_s = 0;  ///< the constant set-points it was cut with
  double peak_fz_n = 0;          ///< magnitude
  double told_reward = 0;        ///< what the tuner was told (R, or the peak-aware variant)
  bool recommended = false;      ///< cut at the tuner's recommendation (the final slices)
};

struct TuneSpec {
  std::string food;
  sim::KnifeId knife = sim::KnifeId::kFruit;
  int budget = 12;       ///< slices the tuner chooses (design included)
  int final_slices = 3;  ///< then cut at its recommendation
  std::uint64_t seed = 1;
  bool randomise = true;
  learn::TunerOptions tuner;  ///< box, start, safe bound; its seed is set from `seed`
  /// The reward the tuner maximises: R - peak_weight * (peak |Fz| / 30 N)^2 (0: the paper's R).
  double peak_weight = 0;
};

struct TuneResult {
  std::vector<TunedSlice> slices;
  learn::TunerPoint best;       ///< the recommendation after the budget
  learn::MetricsSummary last3;  ///< over the final slices
  double sim_s = 0, wall_s = 0;
  common::Fault fault = common::Fault::kNone;
};

/// The tuner's reward for a slice (see TuneSpec::peak_weight).
double peak_aware_reward(double reward, double peak_fz_n, double peak_weight) noexcept;

TuneResult run_tuned(const sim::Lockstep& ls, const TuneSpec& spec,
                     const std::function<void(int, const TunedSlice&)>& progress = {});

/// `slices` slices at constant set-points (the fixed policy), same session shape.
TuneResult run_constant(const sim::Lockstep& ls, const std::string& food, sim::KnifeId knife,
                        double fz_n, double vs_cm_s, int slices, std::uint64_t seed,
                        bool randomise = true);

/// 1-based index of the first slice whose R is within `tol` (relative to |target|) of `target`;
/// -1 if none.
int slices_to_reach(const std::vector<double>& rewards, double target, double tol = 0.05);

}  // namespace robocut::eval
