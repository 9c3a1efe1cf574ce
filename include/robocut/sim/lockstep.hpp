// Slices and trial cuts in lockstep, through the one control step (sim/lockstep_cell.hpp): the
// tools (robocut-sim cut, table, min-force), the knife experiments and the tests run the
// sequencer, supervisor and controller exactly as the daemon does: approach from above until
// contact, cut with the set-points until the board or the time-out, stop and retract.
#pragma once

#include <string>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/control/sequencer.hpp"
#include "robocut/learn/metrics.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/sim/lockstep_cell.hpp"

namespace robocut::sim {

struct SliceSpec {
  std::string food;
  KnifeId knife = KnifeId::kFruit;
  double fz_n = -15.0;      ///< target force Fz~ [N]
  double vs_cm_s = 1.0;     ///< sawing speed Vs~ [cm/s]
  std::uint64_t seed = 1;   ///< food sample, heterogeneity and sensor noise
  bool randomise = true;    ///< per-sample variability on
  double timeout_s = 20.0;  ///< a slice not through by then is "stuck" (safety.slice_timeout_s)
};

/// A measured sample at the control rate (task frame: pressing down reads negative).
struct ForceSample {
  double t_s, fx_n, fz_n;  ///< t from the first contact (negative during the descent)
};

struct SliceResult {
  bool cut = false;                   ///< reached the board within the time-out
  double time_s = 0;                  ///< contact to the end of the slice
  double energy_j = 0;                ///< |E^x| + |E^z| (sequencer: measured force, TCP motion)
  double work_x_j = 0, work_z_j = 0;  ///< E^x, E^z
  double peak_fz_n = 0, peak_fx_n = 0;
  double crack_m = 0;      ///< crack depth reached
  double height_m = 0;     ///< food height (cut depth)
  double descent_m = 0;    ///< TCP descent from contact to the end of the slice
  int control_ticks = 0;   ///< ticks while cutting
  double simulated_s = 0;  ///< virtual time from the cut request to the end (approach to retract)
  int episodes = 0;
  common::Fault fault = common::Fault::kNone;  ///< kNone unless the step faulted
  learn::SliceMetrics metrics;       ///< reward, energy, CE, CR (learn/metrics.hpp, [reward])
  std::vector<ForceSample> samples;  ///< the descent and every cutting tick (when requested)
  std::string log_error;             ///< non-empty if writing the log failed (the cut went on)
};

struct SliceOptions {
  log::SessionLogWriter* log = nullptr;  ///< every control tick of the session
  bool keep_samples = false;
};

/// A trial cut: `samples` control ticks at fixed set-points after contact (the paper's 200).
struct TrialSpec {
  std::string food;
  double fz_n = -5.0, vs_cm_s = 0.0;
  int samples = 200;
  std::uint64_t seed = 1;
  bool randomise = true;
  int cross_section = 0;  ///< which cross-section of the sample (a fresh toughness field)
};

/// One log row from a step's output (the daemon's rows carry the same fields).
log::LogRecord log_record(const control::StepOutput& o, double t_s);

class Lockstep {
 public:
  Lockstep(const FoodLibrary& foods, const KnifeLibrary& knives, const common::Config& cfg);
  /// One slice with fixed set-points on a fresh sample.
  SliceResult run_slice(const SliceSpec& spec, const SliceOptions& opt = {}) const;
  /// One trial cut with the fruit knife; its samples (fx, fz of every tick after contact).
  control::TrialResult run_trial(const TrialSpec& spec) const;
  [[nodiscard]] const common::Config& config() const { return cfg_; }
  [[nodiscard]] const FoodLibrary& foods() const { return foods_; }
  [[nodiscard]] const KnifeLibrary& knives() const { return knives_; }

 private:
  const FoodLibrary& foods_;
  const KnifeLibrary& knives_;
  common::Config cfg_;
};

}  // namespace robocut::sim
