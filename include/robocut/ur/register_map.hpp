// The register contract between robocutd and the URScript control program
// (firmware_cfg/robocut_control.script), in the external-client range (registers 24-47) so a
// fieldbus keeps 0-23. One header for the client, the simulator and the script check.
#pragma once

#include <cstdint>

namespace robocut::ur::regs {

// ---- inputs (robocutd -> robot) ----
inline constexpr int kCommand = 24;     ///< input_int_register_24: Command below
inline constexpr int kCommandSeq = 25;  ///< input_int_register_25: increments with each new command
inline constexpr int kParam0 = 24;      ///< input_double_register_24..31: parameters
inline constexpr int kParamCount = 8;

enum Command : std::int32_t {
  kCmdNone = 0,
  kCmdSpeedL = 1,     ///< params: vx, vy, vz [m/s], acceleration [m/s^2]
  kCmdStop = 2,       ///< params: deceleration [m/s^2]
  kCmdMoveL = 3,      ///< params: x, y, z [m], speed [m/s], acceleration [m/s^2]
  kCmdMoveWrist = 4,  ///< params: target wrist 3 angle [rad], speed [rad/s]
};

// ---- outputs (robot -> robocutd) ----
inline constexpr int kState = 24;       ///< output_int_register_24: ProgramState below
inline constexpr int kAckSeq = 25;      ///< output_int_register_25: last command sequence executed
inline constexpr int kMotionDone = 26;  ///< output_int_register_26: 1 when the last move finished

enum ProgramState : std::int32_t {
  kStateNotRunning = 0,
  kStateReady = 1,
  kStateMoving = 2,
  kStateStopped = 3,
};

/// The program's RTDE input watchdog: no input package for this long and the controller stops the
/// program (action "stop"), which stops the arm. robocutd sees the program-running bit of
/// robot_status_bits clear (program_not_running); `reset` sends the program again.
inline constexpr double kWatchdogS = 0.1;

}  // namespace robocut::ur::regs
