// Safety supervisor: runs every control tick before the command goes out. Each check latches a
// named fault (common::Fault); a latched fault stops the knife and refuses motion until reset().
// Pure and allocation-free: the same in the daemon, lockstep and replay.
#pragma once

#include <cstdint>

#include "robocut/common/clock.hpp"
#include "robocut/common/config.hpp"
#include "robocut/common/fault.hpp"
#include "robocut/common/robot_status.hpp"

namespace robocut::control {

struct SafetyLimits {
  double force_limit_n = 60;    ///< any |force component| beyond this latches force_limit
  double torque_limit_nm = 15;  ///< any |torque component| beyond this latches force_limit
  common::TimeNs sensor_max_age_ns = 20 * common::kNsPerMs;
  common::TimeNs robot_max_age_ns = 20 * common::kNsPerMs;
  /// A slice still running this long after it started is a sequencer failure: fault. The
  /// sequencer itself ends a slice at slice_timeout_s (the paper's 10 s) as "stuck"; the
  /// supervisor's guard is that plus 2 s.
  double slice_guard_s = 12;
  double workspace_min_m[3] = {-0.8, -0.8, -0.05};
  double workspace_max_m[3] = {0.8, 0.8, 0.8};
  bool reduced_mode_allowed = false;  ///< reduced mode is a fault unless the cell allows it

  static SafetyLimits from_config(const common::SafetyConfig& s);
};

struct SafetyInput {
  common::TimeNs now_ns = 0;
  common::TimeNs sensor_stamp_ns = 0;  ///< when the newest F/T sample arrived
  common::TimeNs robot_stamp_ns = 0;   ///< when the newest robot state arrived
  double wrench[6] = {};               ///< measured, task frame
  double edge_m[3] = {};               ///< the down knife's edge, base frame (workspace box)
  double cmd_mps[2] = {};              ///< the command about to go out (vx, vz)
  common::SafetyState safety = common::SafetyState::kNormal;  ///< the controller's safety state
  bool robot_running = true;                                  ///< powered, brakes released, running
  bool program_running = true;
  bool slice_active = false;
  double slice_elapsed_s = 0;
};

/// The fault of a safety state (kNone for normal, and for reduced when it is allowed).
common::Fault safety_state_fault(common::SafetyState s, bool reduced_allowed) noexcept;

class SafetySupervisor {
 public:
  explicit SafetySupervisor(const SafetyLimits& l) : l_(l) {}
  /// Check one tick; returns the latched fault (kNone if running). RT-safe.
  common::Fault rt_check(const SafetyInput& in) noexcept;
  /// Latch a fault from outside (operator stop, connection lost).
  void rt_latch(common::Fault f) noexcept {
    if (latched_ == common::Fault::kNone) latched_ = f;
  }
  [[nodiscard]] common::Fault latched() const noexcept { return latched_; }
  /// Clear the latch. The next rt_check() must pass before motion is allowed again.
  void reset() noexcept { latched_ = common::Fault::kNone; }
  [[nodiscard]] const SafetyLimits& limits() const noexcept { return l_; }

 private:
  SafetyLimits l_;
  common::Fault latched_ = common::Fault::kNone;
};

}  // namespace robocut::control
