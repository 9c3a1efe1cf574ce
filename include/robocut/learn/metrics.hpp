// The paper's reward and metrics, one definition for every source of control ticks: the
// lockstep simulation, the daemon's session logs and any recorded log (docs/metrics.md).
//
// Per policy step (10 control ticks at 100 Hz, 10 Hz; a step also ends at an episode boundary and
// at the end of the slice):
//   r = -K_e (|E^x| + |E^z|) + K_z dz,  E^x = sum F_x dx,  E^z = sum F_z dz,  dz = downward
//   progress [m], with F the measured task-frame force and dx, dz the TCP's displacement per tick;
//   a slice that ends at the time-out has `timeout_penalty` subtracted on its last step.
// Per slice: R = the mean of its step rewards (the paper's "average reward": per 0.1 s step, so a
//   faster cut at the same energy scores higher); return = their sum; energy = the sum of the
//   steps' |E^x| + |E^z| [J]; time = contact to the end of the cutting phase [s]; CR = diameter /
//   time [cm/s] (a slice that did not cut: the depth it cut, at most the diameter, / time); CE =
//   mean vertical cutting speed [cm/s] / energy [J]. Over the last 3 slices: the
//   means of R and CR, and CE = mean speed / mean energy (the paper's "average vertical cutting
//   speed divided by average energy").
//
// Thread contract: SliceMeter's rt_ members are allocation-free and may run on the control thread.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/log/session_log.hpp"

namespace robocut::learn {

struct RewardParams {
  double k_energy_per_j = 10.0;      ///< K_e
  double k_progress_per_m = 1000.0;  ///< K_z
  double timeout_penalty = 10.0;
  double gamma = 0.9;       ///< discount of the per-episode return that is reported beside R
  int ticks_per_step = 10;  ///< control ticks per policy step (control.policy_decimation)
  /// Only for session logs older than v4, whose rows do not flag the time-out: a slice whose
  /// cutting lasted this long is taken to have ended at it. Every newer source (lockstep, the
  /// daemon, v4 logs) uses the sequencer's kLimitSliceTimeout flag instead.
  double timeout_s = 10.0;
  static RewardParams from_config(const common::Config& cfg);
};

/// One policy step's sums.
struct StepSums {
  double work_x_j = 0, work_z_j = 0;  ///< E^x, E^z
  double progress_m = 0;              ///< dz, downward positive
  int ticks = 0;
  [[nodiscard]] double energy_j() const noexcept;
  [[nodiscard]] double reward(const RewardParams& p) const noexcept;
};

struct SliceMetrics {
  std::int32_t slice = -1;
  bool cut = false;         ///< reached the board (not timed out, not faulted, not unfinished)
  bool timed_out = false;   ///< ended by the slice time-out ("stuck"; the penalty is in R)
  bool faulted = false;     ///< the cutting phase ended in a fault
  bool unfinished = false;  ///< the rows ended while cutting (a truncated log): no outcome
  double time_s = 0;    ///< contact to the end of the cutting phase (incl. the press on the board)
  double depth_m = 0;   ///< TCP descent while cutting
  double energy_j = 0;  ///< sum over steps of |E^x| + |E^z|
  double work_x_j = 0, work_z_j = 0;  ///< E^x, E^z summed over the slice
  double reward = 0;                  ///< R of the slice: mean step reward (penalty included)
  double return_sum = 0;              ///< sum of its step rewards (penalty included)
  int steps = 0;
  int episodes = 0;
  double discounted_return = 0;  ///< mean over its episodes of sum_k gamma^k r_k
  double mean_vz_cm_s = 0;       ///< depth / time
  double ce = 0;                 ///< mean_vz_cm_s / energy_j [(cm/s)/J]
  /// diameter / time [cm/s]; a slice that did not cut: min(depth, diameter) / time
  double cr_cm_s = 0;
};

/// "cut", "stuck" (timed out), "fault" or "unfinished": the slice's outcome as tools print it.
[[nodiscard]] const char* outcome_name(const SliceMetrics& m) noexcept;

/// Means over the last `n` slices (fewer if there are fewer), standard deviations beside them.
struct MetricsSummary {
  int slices = 0;
  double r = 0, r_std = 0;
  double ce = 0;  ///< mean speed / mean energy
  double cr = 0, cr_std = 0;
  double discounted_return = 0;
};

/// Consumes the control ticks of a session, one log row each, in order, and measures each slice
/// (a run of rows in the cutting phase).
class SliceMeter {
 public:
  /// How the meter learns that a slice ended at the time-out.
  enum class TimeoutFrom : std::uint8_t {
    kRowFlag,   ///< the sequencer's kLimitSliceTimeout on the row that ends the slice
    kDuration,  ///< the measured cutting time reached RewardParams::timeout_s (logs before v4)
  };
  /// `diameter_m`: the food's size across the cut, for CR (<= 0: the measured depth instead).
  explicit SliceMeter(const RewardParams& p, double diameter_m = 0,
                      TimeoutFrom from = TimeoutFrom::kRowFlag) noexcept;
  /// One tick; true when this row ended a slice (then last() holds it).
  bool rt_add(const log::LogRecord& r) noexcept;
  /// A log that ends while cutting: close the slice as it stands, `unfinished` (true if there
  /// was one).
  bool rt_finish() noexcept;
  [[nodiscard]] const SliceMetrics& last() const noexcept { return last_; }
  [[nodiscard]] const RewardParams& params() const noexcept { return p_; }
  /// Close the running step now (a policy tick: the learner's steps are the policy's). The rows
  /// fed so far form the step; the next row starts a new one. No-op on an empty step.
  void rt_close_step() noexcept { close_step(); }
  /// Steps closed since construction.
  [[nodiscard]] std::uint64_t steps_closed() const noexcept { return steps_closed_; }
  /// Sum of every closed step's reward since construction, penalties included: the reward
  /// between two instants is the difference of two readings.
  [[nodiscard]] double rewards_total() const noexcept { return rewards_total_; }

 private:
  void close_step() noexcept;
  void close_episode() noexcept;
  enum class End : std::uint8_t { kRow, kFault, kTimeoutFlag, kUnfinished };
  void close_slice(End how) noexcept;
  RewardParams p_;
  double diameter_m_;
  TimeoutFrom from_;
  bool have_prev_ = false, cutting_ = false;
  double prev_t_ = 0, prev_x_ = 0, prev_z_ = 0;
  std::int32_t episode_ = 0;
  StepSums step_;
  SliceMetrics cur_, last_;
  double ep_return_ = 0, ep_discount_ = 1, last_discount_ = 1, disc_sum_ = 0;
  int ep_steps_ = 0;
  std::uint64_t steps_closed_ = 0;
  double rewards_total_ = 0;
};

/// Every slice of a session log (robocut-session v1..v4; before v4 the time-out is judged by
/// duration). Throws what the reader throws (IoError, FormatError naming the line).
std::vector<SliceMetrics> metrics_from_log(const std::string& path, const RewardParams& p,
                                           double diameter_m = 0);
MetricsSummary summarise(const std::vector<SliceMetrics>& slices, int last_n = 3);

}  // namespace robocut::learn
