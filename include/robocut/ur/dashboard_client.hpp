// UR dashboard server client (TCP 29999): newline-terminated commands, one reply line each, parsed
// against the real reply strings. Not for RT threads (blocking I/O).
#pragma once

#include <functional>
#include <string>

#include "robocut/common/clock.hpp"

namespace robocut::ur {

enum class RobotMode {
  kNoController,
  kDisconnected,
  kConfirmSafety,
  kBooting,
  kPowerOff,
  kPowerOn,
  kIdle,
  kBackdrive,
  kRunning,
  kUnknown
};
enum class SafetyStatus {
  kNormal,
  kReduced,
  kProtectiveStop,
  kRecovery,
  kSafeguardStop,
  kSystemEmergencyStop,
  kRobotEmergencyStop,
  kViolation,
  kFault,
  kUnknown
};
enum class UnlockResult { kUnlocked, kTooEarly };

class DashboardClient {
 public:
  DashboardClient(std::string host, int port = 29999, int timeout_ms = 2000);
  ~DashboardClient();
  /// Connect and check the banner. Throws IoError / FormatError naming the problem.
  void connect();
  void disconnect();
  /// Send one command and return the reply line (without the newline).
  std::string command(const std::string& cmd);

  void power_on();       ///< "Powering on"
  void power_off();      ///< "Powering off"
  void brake_release();  ///< "Brake releasing"
  void play();           ///< "Starting program"; FormatError with the reply otherwise
  void stop();           ///< "Stopped"
  UnlockResult unlock_protective_stop();  ///< kTooEarly inside the 5 s rule
  void close_safety_popup();
  RobotMode robot_mode();
  SafetyStatus safety_status();
  bool program_running();  ///< programState starts with PLAYING
  bool is_in_remote_control();

 private:
  std::string expect(const std::string& cmd, const std::string& prefix);
  std::string host_;
  int port_, timeout_ms_;
  int fd_ = -1;
  std::string buf_;
};

/// The recovery a daemon runs after a protective stop: confirm PROTECTIVE_STOP, wait out the
/// 5 s rule (retrying unlock every second, at most `max_wait_s`), close the safety popup, wait for
/// RUNNING, restart the program (play, or re-send the script through `resend_program`).
/// `progress` receives each step as text. Throws Error with the step that failed.
struct RecoveryOptions {
  double max_wait_s = 30;
  std::function<void(const std::string&)> progress;
  std::function<void()> resend_program;  ///< if set, used instead of `play` (a checked upload)
};
void recover_from_protective_stop(DashboardClient& d, common::Clock& clock,
                                  const RecoveryOptions& o = {});

const char* to_string(RobotMode m);
const char* to_string(SafetyStatus s);

}  // namespace robocut::ur
