// Constant set-points over a grid, through the control step the daemon runs (lockstep), measured
// with the shared reward and metrics (learn/metrics.hpp): what `robocut-sim sweep` prints and
// what tells whether the set-points have something to learn.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "robocut/sim/lockstep.hpp"

namespace robocut::eval {

struct SweepSpec {
  std::string food;
  sim::KnifeId knife = sim::KnifeId::kFruit;
  std::vector<double> fz_n;     ///< target forces Fz~ [N]
  std::vector<double> vs_cm_s;  ///< sawing speeds Vs~ [cm/s]
  int seeds = 5;                ///< food samples per cell (seeds seed0 .. seed0 + seeds - 1)
  std::uint64_t seed0 = 1;
};

struct SweepCell {
  double fz_n = 0, vs_cm_s = 0;
  int runs = 0, cuts = 0;
  double cut_share = 0;
  // Means over the runs.
  double time_s = 0, energy_j = 0, peak_fz_n = 0, peak_fx_n = 0;
  double reward = 0;             ///< R (mean step reward), mean over the runs
  double discounted_return = 0;  ///< per episode, gamma of [reward]
  double ce = 0;                 ///< mean speed / mean energy over the runs
  double cr_cm_s = 0;
};

struct SweepResult {
  std::string food;
  sim::KnifeId knife = sim::KnifeId::kFruit;
  std::vector<SweepCell> cells;  ///< fz-major: cells[i * vs.size() + j]
  int best = -1;                 ///< the highest R among cells that always cut (-1: none)
  SweepCell fixed_policy;        ///< the paper's fixed policy for this knife, same seeds
};

/// The paper's fixed policy for a knife: fruit chops (-30 N, 0), serrated saws (-30 N, 2 cm/s).
SweepCell fixed_policy_point(sim::KnifeId k);
/// 12 forces (-30 to -2.5 N) x 9 speeds (0 to 2 cm/s).
std::vector<double> default_sweep_forces();
std::vector<double> default_sweep_speeds();

/// `progress(done, total)` after every slice (may be empty).
SweepResult run_sweep(const sim::Lockstep& ls, const SweepSpec& spec,
                      const std::function<void(int, int)>& progress = {});

}  // namespace robocut::eval
