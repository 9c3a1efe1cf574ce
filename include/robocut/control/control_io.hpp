// The seam between the control step and the world: the daemon's live I/O (RTDE client and F/T
// source), the lockstep I/O (the simulated controller on a virtual clock), or a test fake.
//
// Thread contract: every member is called from the control step's thread only, and is RT-safe
// (no allocation, lock, exception or syscall but the device's own I/O).
#pragma once

#include <cstdint>

#include "robocut/common/fault.hpp"
#include "robocut/common/motion.hpp"
#include "robocut/common/robot_feedback.hpp"
#include "robocut/ft/wrench_source.hpp"

namespace robocut::control {

class ControlIo {
 public:
  virtual ~ControlIo() = default;
  /// Newest robot feedback; false if no consistent copy was had (none yet on this connection,
  /// or the receive thread was preempted mid-write). The step keeps the last good one, and only
  /// its age decides robot_stale.
  virtual bool rt_robot(common::RobotFeedback& out) noexcept = 0;
  [[nodiscard]] virtual bool rt_robot_connected() const noexcept = 0;
  /// The command of this tick; kNone repeats the last one (one package every tick feeds the
  /// program's input watchdog). False when it did not go out.
  virtual bool rt_command(const common::MotionCommand& c) noexcept = 0;
  /// An explicit stop now with deceleration `decel_mps2` (every exit path of the control thread).
  virtual bool rt_safe_stop(double decel_mps2) noexcept = 0;
  /// Next full-rate F/T sample, oldest first; false when none is queued.
  virtual bool rt_next_ft(ft::FtSample& s) noexcept = 0;
  /// Host-side tare over the next `samples` samples.
  virtual void rt_tare(int samples) noexcept = 0;
  /// A fault of the sensor's transport that no sample can show (CAN bus-off), else kNone.
  [[nodiscard]] virtual common::Fault rt_sensor_fault() const noexcept {
    return common::Fault::kNone;
  }
};

}  // namespace robocut::control
