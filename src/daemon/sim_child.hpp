// robocutd --sim: the simulated cell as a child process. The daemon starts `robocut-sim serve
// --control-stdin` with kernel-assigned ports, reads the ports and the cell geometry from its
// first line, and from then on reaches the cell only as it reaches a real UR5e and Net F/T
// sensor: over RTDE, the dashboard and primary interfaces, and RDT on loopback. The child's
// stdin/stdout stay open as a control channel (JSON lines) for what only a simulator can do:
// faults on the devices and another food in the vise.
//
// Why a process and not a library: production robocutd then contains no cutting model, plant or
// simulated controller (docs/architecture.md, "the simulator seam"); the stand-in keeps its own
// real-time threads and clock, as the devices do; and a crash of either side is seen by the
// other as the hardware would show it (a dropped connection, a silent stream).
//
// The child dies with the daemon: PR_SET_PDEATHSIG, and end of its stdin. Thread contract: one
// thread (the daemon's command thread, or start-up) calls everything.
#pragma once

#include <sys/types.h>

#include <nlohmann/json.hpp>

#include <array>
#include <string>
#include <vector>

#include "robocut/control/sequencer.hpp"

namespace robocut::daemon {

struct SimChildOptions {
  std::string exe;  ///< robocut-sim ("" = beside this executable, else on PATH)
  std::string food = "cucumber";
  std::uint64_t seed = 1;
  std::string config_file;              ///< the daemon's robocut.toml
  std::string foods_file, knives_file;  ///< libraries ("" = the simulator's defaults)
  double netft_rate_hz = 1000;
  std::array<double, 3> sensor_mount_rpy_deg{0, 0, 0};  ///< the simulated adapter [deg]
  int rt_priority = 70;          ///< SCHED_FIFO of the simulated controller and sensor
  double start_timeout_s = 20;   ///< for the first line (the child loads its libraries)
  double request_timeout_s = 5;  ///< for each control reply
};

class SimChild {
 public:
  /// Start the child and read its first line; throws IoError (cannot start, no line, exited)
  /// naming the executable and what to do.
  explicit SimChild(const SimChildOptions& o);
  ~SimChild();
  SimChild(const SimChild&) = delete;
  SimChild& operator=(const SimChild&) = delete;

  /// Ports, food and geometry (the child's describe reply; updated by load_food).
  [[nodiscard]] const nlohmann::json& cell() const noexcept { return cell_; }
  [[nodiscard]] int rtde_port() const { return cell_.at("rtde_port").get<int>(); }
  [[nodiscard]] int dashboard_port() const { return cell_.at("dashboard_port").get<int>(); }
  [[nodiscard]] int primary_port() const { return cell_.at("primary_port").get<int>(); }
  [[nodiscard]] int netft_port() const { return cell_.at("netft_port").get<int>(); }
  [[nodiscard]] std::string food() const { return cell_.value("food", std::string("unknown")); }
  /// The cell's geometry into `sc` (start, board, edge offsets).
  void apply_geometry(control::SequencerConfig& sc) const;

  /// One control request; the child's reply ({"ok":true,...} or {"ok":false,"error":...}).
  /// Throws IoError when the child does not answer (it exited, or took longer than the
  /// request time-out).
  nlohmann::json request(const nlohmann::json& q);
  /// Put `food` in the vise (the child waits for its controller to take it); updates cell().
  nlohmann::json load_food(const std::string& food, std::uint64_t seed);

  /// End the child: close its stdin, SIGTERM after 2 s, SIGKILL after 5 s. Idempotent.
  void stop();
  [[nodiscard]] pid_t pid() const noexcept { return pid_; }

 private:
  std::string read_line(double timeout_s, const char* what);
  pid_t pid_ = -1;
  int to_child_ = -1, from_child_ = -1;
  std::string buf_;
  std::string exe_;
  SimChildOptions opt_;
  nlohmann::json cell_;
};

/// The robocut-sim to start: `configured` if set, else the one beside /proc/self/exe, else
/// "robocut-sim" (PATH).
std::string find_sim_executable(const std::string& configured);

}  // namespace robocut::daemon
