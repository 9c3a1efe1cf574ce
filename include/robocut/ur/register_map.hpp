// The register contract between robocutd and the URScript control program
// (firmware_cfg/robocut_control.script), in the external-client range (registers 24-47) so a
// fieldbus keeps 0-23. One header for the client, the simulator and the script check.
#pragma once

#include <cstdint>

namespace robocut::ur::regs {

// ---- inputs (robocutd -> robot) ----
inline constexpr int kCommand = 24;     ///< input_int_register_24: Command below
inline constexpr int kCommandSeq = 25;  ///< input_int_register_25: increments with each new command
inline constexpr int kSessionToken = 26;  ///< input_int_register_26: the session token
inline constexpr int kParam0 = 24;        ///< input_double_register_24..31: parameters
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
inline constexpr int kProgramToken = 27;  ///< output_int_register_27: the token the program obeys

enum ProgramState : std::int32_t {
  kStateNotRunning = 0,
  kStateReady = 1,    ///< the session token was seen; no motion
  kStateMoving = 2,   ///< speedl, or a move in the motion thread
  kStateStopped = 3,  ///< the last command was a stop
  kStateWaiting = 4,  ///< started; waiting for its session token (nothing moves)
};

/// The program's RTDE input watchdog: no input package for 1 / WATCHDOG_HZ and the controller
/// stops the program (action "stop"), which stops the arm. robocutd sees the program-running bit
/// of robot_status_bits clear (program_not_running); `reset` sends the program again. The program
/// arms it when it first reads its session token (inputs are streaming by then). The frequency
/// is robot.watchdog_hz, substituted at upload into the line `WATCHDOG_HZ = <hz>`; 10 Hz shipped.
inline constexpr double kDefaultWatchdogHz = 10.0;
inline constexpr const char* kWatchdogLine = "WATCHDOG_HZ = ";

/// The session token rule (docs/protocols.md, "the control program's contract"): robocutd draws a
/// token at start-up, streams it in kSessionToken with an explicit stop before it uploads the
/// program, and writes it into the program text (the line `SESSION_TOKEN = <n>`). The program
/// obeys no command until it reads its token, and stops the arm and ends when the register holds
/// another one. Registers keep their values when a client dies, so a restarted daemon's program
/// never executes what a dead session left there. Tokens are never 0 (the registers' reset value).
inline constexpr const char* kTokenLine = "SESSION_TOKEN = ";
/// Sequence numbers: the control step counts its commands from 1; robocutd's own stops (the first
/// package of a session, the stop on a receive gap, the stop on exit) are negative, so they never
/// repeat a number the program has already taken.
constexpr std::int32_t own_stop_seq(std::int32_t last) noexcept {
  return last > 0 ? -last : last - 1;
}

/// Likewise substituted at upload: the deceleration a stop uses after it kills a move.
inline constexpr const char* kStopDecelLine = "STOP_DECEL = ";

}  // namespace robocut::ur::regs
