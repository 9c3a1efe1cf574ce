// The register contract seen from robocutd: a motion command packed into the input registers,
// and what the output registers and the controller's status words say back, in the robot-neutral
// terms of the control step (common/motion.hpp, common/robot_status.hpp). RT-safe, pure.
#pragma once

#include <cstdint>
#include <string>

#include "robocut/common/motion.hpp"
#include "robocut/common/robot_feedback.hpp"
#include "robocut/common/robot_status.hpp"
#include "robocut/ur/register_map.hpp"
#include "robocut/ur/robot_state.hpp"

namespace robocut::ur {

/// A command in register form: the command word and its parameters (input_double_register_24+).
struct RegisterCommand {
  std::int32_t cmd = regs::kCmdNone;
  double p[regs::kParamCount] = {};
};

/// Pack `c` (kNone packs as kCmdNone with zero parameters).
RegisterCommand to_registers(const common::MotionCommand& c) noexcept;
/// An explicit stop with deceleration `decel_mps2`.
RegisterCommand stop_registers(double decel_mps2) noexcept;

/// UR safety_mode (RTDE) as the control step's safety state: 1 normal, 2 reduced, 3 protective
/// stop, 5/12/13 safeguard stops, 6/7 emergency stops, 4/8/9/10/11 and anything unknown a fault.
common::SafetyState safety_state_of(std::int32_t ur_safety_mode) noexcept;
/// Powered, brakes released, running (robot_mode 7).
bool robot_running(const RobotState& s) noexcept;
/// Our program runs: the controller says a program runs (robot_status_bits bit 1: a program
/// stopped by its watchdog or from the pendant cannot clear its own register), it has reported
/// in, and it obeys `token` (not a program a dead session left).
bool program_running(const RobotState& s, std::int32_t token) noexcept;
/// The discrete command `seq` was taken and its move has finished.
bool motion_done(const RobotState& s, std::int32_t seq) noexcept;

/// The control step's view of a state package: `token` is the session's, `seq` the last discrete
/// command sent (for motion_done).
common::RobotFeedback feedback_of(const RobotState& s, std::int32_t token,
                                  std::int32_t seq) noexcept;

/// A fresh session token: random, positive, never 0.
std::int32_t draw_session_token();
/// The control program `text` (read from `path`) with `token`, `stop_decel_mps2` and
/// `watchdog_hz` written into its SESSION_TOKEN, STOP_DECEL and WATCHDOG_HZ lines. Throws
/// ConfigError naming `path` when the program has no such line (it is not robocut's program).
std::string prepare_control_program(const std::string& text, const std::string& path,
                                    std::int32_t token, double stop_decel_mps2,
                                    double watchdog_hz = regs::kDefaultWatchdogHz);

}  // namespace robocut::ur
