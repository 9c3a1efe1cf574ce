// The dashboard server (TCP 29999) and the primary interface (TCP 30001) of robocut-sim serve.
// Dashboard: newline-terminated ASCII, the real reply strings, state shared with the simulated
// robot (power, brakes, program, protective stop with the 5 s unlock rule). Primary: accepts
// URScript; a script defining robocut_control() starts the control program.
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
  [[nodiscard]] int scripts_received() const noexcept { return scripts_.load(); }
  /// The reply to one dashboard command line (exposed for unit tests).
  std::string handle(const std::string& line);

 private:
  void run();
  SimRobot& robot_;
  int dash_fd_ = -1, prim_fd_ = -1;
  int dash_port_, prim_port_;
  std::thread th_;
  std::atomic<bool> running_{false};
  std::atomic<int> scripts_{0};
  bool brakes_released_ = true;
  bool popup_ = false;
  std::string program_ = "robocut_control";
};

}  // namespace robocut::sim
