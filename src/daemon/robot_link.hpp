// The daemon's link to the UR5e controller (or the simulated one behind the same protocols): the
// dashboard check before anything is sent, RTDE, the checked upload of robocut's program through
// the primary interface, the controller's messages, and the protective-stop recovery through
// the dashboard. docs/protocols.md gives the order and why it is the safety argument.
//
// Thread contract: start-up and the learner thread (recovery) call the set-up functions, one at
// a time; poll_messages() from the command thread; rtde() is shared with the control thread as
// RtdeClient's own contract says.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "robocut/common/config.hpp"
#include "robocut/ur/primary_client.hpp"
#include "robocut/ur/rtde_client.hpp"

namespace robocut::daemon {

struct RobotEndpoints {
  std::string host;
  int rtde_port = 30004, dashboard_port = 29999, primary_port = 30001;
  static RobotEndpoints from_config(const common::Config& cfg);
};

class RobotLink {
 public:
  RobotLink(const common::Config& cfg, RobotEndpoints ep);
  ~RobotLink();

  /// Read and prepare the program (a fresh session token), and ask the dashboard whether the
  /// robot can run it: remote control, RUNNING, safety NORMAL (or REDUCED). Throws RobotError
  /// naming what to do at the cell, IoError naming the endpoint.
  void check_robot();
  /// Connect RTDE (its receive thread at threads.rtde); streams this session's stop and token.
  void connect_rtde();
  /// Send the program once the controller echoes this session's token, and wait until it
  /// reports in. Throws RobotError with the controller's text when it refuses the program.
  void upload_program(double timeout_s = 5.0);
  /// The controller's messages since the last call: logged; an error or runtime exception kept
  /// (program_error) and given to `on_error`.
  void poll_messages(const std::function<void(const std::string&)>& on_error);
  /// Unlock a protective stop (the caller checked who may), then send the program again.
  void recover_protective_stop(const std::function<void(const std::string&)>& progress);
  void disconnect();

  [[nodiscard]] ur::RtdeClient& rtde() { return *rtde_; }
  [[nodiscard]] bool has_rtde() const noexcept { return rtde_ != nullptr; }
  [[nodiscard]] std::int32_t session_token() const noexcept { return token_; }
  [[nodiscard]] const std::string& program_error() const noexcept { return program_error_; }
  [[nodiscard]] const RobotEndpoints& endpoints() const noexcept { return ep_; }

 private:
  const common::Config& cfg_;
  RobotEndpoints ep_;
  std::string script_path_, script_;  // the program as uploaded (token, stop deceleration in)
  std::int32_t token_ = 0;
  std::unique_ptr<ur::RtdeClient> rtde_;
  std::unique_ptr<ur::PrimaryClient> primary_;
  std::string program_error_;
};

}  // namespace robocut::daemon
