#include "robocut/ur/command_map.hpp"

#include <sys/random.h>
#include <unistd.h>

#include <cstdio>
#include <ctime>

#include "robocut/common/error.hpp"

namespace robocut::ur {

using common::MotionCommand;
using common::SafetyState;

RegisterCommand to_registers(const MotionCommand& c) noexcept {
  RegisterCommand r;
  double* p = r.p;
  switch (c.kind) {
    case MotionCommand::kSpeedL:
      r.cmd = regs::kCmdSpeedL;
      p[0] = c.v_mps[0];
      p[1] = c.v_mps[1];
      p[2] = c.v_mps[2];
      p[3] = c.accel;
      break;
    case MotionCommand::kStop:
      r.cmd = regs::kCmdStop;
      p[0] = c.accel;
      break;
    case MotionCommand::kMoveL:
      r.cmd = regs::kCmdMoveL;
      p[0] = c.target_m[0];
      p[1] = c.target_m[1];
      p[2] = c.target_m[2];
      p[3] = c.speed;
      p[4] = c.accel;
      break;
    case MotionCommand::kMoveWrist:
      r.cmd = regs::kCmdMoveWrist;
      p[0] = c.q6_rad;
      p[1] = c.speed;
      break;
    case MotionCommand::kNone:
      break;
  }
  return r;
}

RegisterCommand stop_registers(double decel_mps2) noexcept {
  RegisterCommand r;
  r.cmd = regs::kCmdStop;
  r.p[0] = decel_mps2;
  return r;
}

SafetyState safety_state_of(std::int32_t m) noexcept {
  switch (m) {
    case 1:
      return SafetyState::kNormal;
    case 2:
      return SafetyState::kReduced;
    case 3:
      return SafetyState::kProtectiveStop;
    case 5:   // SAFEGUARD_STOP
    case 12:  // AUTOMATIC_MODE_SAFEGUARD_STOP
    case 13:  // SYSTEM_THREE_POSITION_ENABLING_STOP
      return SafetyState::kSafeguardStop;
    case 6:  // SYSTEM_EMERGENCY_STOP
    case 7:  // ROBOT_EMERGENCY_STOP
      return SafetyState::kEmergencyStop;
    default:  // 4 RECOVERY, 8 VIOLATION, 9 FAULT, 10 VALIDATE_JOINT_ID, 11 UNDEFINED, unknown
      return SafetyState::kFault;
  }
}

bool robot_running(const RobotState& s) noexcept { return s.robot_mode == kRobotModeRunning; }

bool program_running(const RobotState& s, std::int32_t token) noexcept {
  const std::int32_t state = s.out_int[regs::kState - 24];
  return (s.robot_status_bits & 2U) != 0U && state != regs::kStateNotRunning &&
         state != regs::kStateWaiting && s.out_int[regs::kProgramToken - 24] == token;
}

bool motion_done(const RobotState& s, std::int32_t seq) noexcept {
  return s.out_int[regs::kAckSeq - 24] == seq && s.out_int[regs::kMotionDone - 24] == 1;
}

common::RobotFeedback feedback_of(const RobotState& s, std::int32_t token,
                                  std::int32_t seq) noexcept {
  common::RobotFeedback f;
  f.stamp_ns = s.received_ns;
  for (int i = 0; i < 6; ++i) {
    f.tcp_pose[i] = s.tcp_pose[i];
    f.tcp_speed[i] = s.tcp_speed[i];
    f.tcp_offset[i] = s.tcp_offset[i];
  }
  f.q6_rad = s.q[5];
  f.motion_done = motion_done(s, seq);
  f.safety = safety_state_of(s.safety_mode);
  f.robot_running = robot_running(s);
  f.program_running = program_running(s, token);
  f.robot_mode = s.robot_mode;
  f.safety_mode = s.safety_mode;
  f.program_state = s.out_int[regs::kState - 24];
  f.digital_in = s.digital_in;
  return f;
}

std::int32_t draw_session_token() {
  std::uint32_t v = 0;
  while (v == 0) {
    if (::getrandom(&v, sizeof v, 0) != static_cast<ssize_t>(sizeof v)) {
      v = static_cast<std::uint32_t>(::getpid()) * 2654435761U ^
          static_cast<std::uint32_t>(std::time(nullptr));
    }
    v &= 0x7fffffffU;
  }
  return static_cast<std::int32_t>(v);
}

std::string prepare_control_program(const std::string& text, const std::string& path,
                                    std::int32_t token, double stop_decel_mps2,
                                    double watchdog_hz) {
  std::string out = text;
  const auto put = [&](const char* key, const std::string& value) {
    const auto at = out.find(key);
    if (at == std::string::npos) {
      throw ConfigError(path + ": the control program has no line '" + std::string(key) +
                        "...': it is not robocut's program (robot.control_script; the shipped "
                        "one is firmware_cfg/robocut_control.script)");
    }
    const auto eol = out.find('\n', at);
    out.replace(at, eol - at, key + value);
  };
  put(regs::kTokenLine, std::to_string(token));
  char b[32];
  std::snprintf(b, sizeof b, "%.4f", stop_decel_mps2);
  put(regs::kStopDecelLine, b);
  std::snprintf(b, sizeof b, "%.4f", watchdog_hz);
  put(regs::kWatchdogLine, b);
  return out;
}

}  // namespace robocut::ur
