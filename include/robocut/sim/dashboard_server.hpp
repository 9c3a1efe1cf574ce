// The dashboard server (TCP 29999) and the primary interface (TCP 30001) of robocut-sim serve.
// Dashboard: newline-terminated ASCII, the real reply strings, state shared with the simulated
// robot (power, brakes, program, the safety states with their rules: the 5 s unlock of a
// protective stop, restart safety after a fault).
// Primary: streams as the controller does (a version message on connect, robot state at 10 Hz)
// and takes URScript: a program is compiled when its top-level `end` arrives; a syntax error is a
// runtime exception with its line, a program sent in local control is refused with C210, one
// that compiled replaces the running program (key message PROGRAM_XXX_STARTED, and
// PROGRAM_XXX_STOPPED when it ends). The connection stays open after a program.
#pragma once

#include <atomic>
#include <string>
#include <thread>

#include "robocut/sim/sim_robot.hpp"

namespace robocut::sim {

class DashboardServer {
 public:
  DashboardServer(SimRobot& robot, int dashboard_port = 0, int primary_port = 0);
  ~DashboardServer();
  void start();
  void stop();
  [[nodiscard]] int dashboard_port() const noexcept { return dash_port_; }
  [[nodiscard]] int primary_port() const noexcept { return prim_port_; }
  /// Programs that compiled and were handed to the robot.
  [[nodiscard]] int scripts_received() const noexcept { return scripts_.load(); }
  /// Programs refused (syntax error, local control, robot not ready).
  [[nodiscard]] int scripts_refused() const noexcept { return refused_.load(); }
  /// Fault knob: the pendant is in local control (dashboard motion commands and programs over
  /// the primary interface are refused).
  void set_local_control(bool on) noexcept { local_.store(on); }
  /// The reply to one dashboard command line (exposed for unit tests).
  std::string handle(const std::string& line);

 private:
  void run();
  SimRobot& robot_;
  int dash_fd_ = -1, prim_fd_ = -1;
  int dash_port_, prim_port_;
  std::thread th_;
  std::atomic<bool> running_{false};
  std::atomic<int> scripts_{0}, refused_{0};
  std::atomic<bool> local_{false};
  bool popup_ = false;
};

}  // namespace robocut::sim
