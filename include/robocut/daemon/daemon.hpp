// robocutd: the thread wiring of the live daemon (docs/architecture.md, thread table).
//
//   control  SCHED_FIFO (threads.control)  ControlLoop::rt_tick every control period
//   rtde     SCHED_FIFO (threads.rtde)     RtdeClient receive thread -> robot-state slot
//   sensor   SCHED_FIFO (threads.sensor)   F/T source receive thread (Net F/T or CAN) -> ring
//   learner  SCHED_OTHER, nice             knife selection (trial cuts + SVM), CPU-bound work
//   logger   SCHED_OTHER                   SessionRecorder drain thread
//   command  SCHED_OTHER (the caller of run()) Unix-socket JSON-lines API, systemd notify and
//            watchdog, black-box dumps, recordings
//
// With `sim` the daemon starts `robocut-sim serve` as a child process (src/daemon/sim_child.hpp):
// its RTDE, dashboard/primary and Net F/T servers listen on loopback (kernel-assigned ports) and
// the daemon reaches them through the same protocols as a real UR5e and sensor. robocutd links
// no part of the simulator.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "robocut/common/config.hpp"

namespace robocut::daemon {

/// The files a configuration names, as the daemon will load them: robot.control_script (robocut's
/// program, with its SESSION_TOKEN and STOP_DECEL lines), paths.knife_model (a valid, checksummed
/// model), sensor.gravity_file (when set). Throws ConfigError listing every problem with the key
/// and the path (robocutd --check-config).
void check_configured_files(const common::Config& cfg);

struct DaemonOptions {
  std::string config_path;        ///< robocut.toml
  bool sim = false;               ///< start the simulated cell (robocut-sim serve) as a child
  std::string food = "cucumber";  ///< --sim: the food in the vise
  std::uint64_t seed = 1;         ///< --sim: sample seed
  std::string socket;             ///< overrides paths.socket
  std::string log_dir;            ///< overrides paths.log_dir
  std::string foods_file;         ///< --sim: food library ("" = foods.toml beside the config)
  std::string knives_file;        ///< --sim: knife library ("" = knives.toml beside the config)
  bool learner_busy = false;      ///< benchmark: the learner spins a CPU-bound stand-in when idle
  std::string command_group;      ///< overrides paths.command_group ("" = keep)
  std::string sim_exe;            ///< --sim: robocut-sim ("" = beside this executable, or PATH)
  /// --sim: the simulated sensor's adapter, roll pitch yaw [deg] about the flange (unset = as
  /// sensor.mount_rpy_deg says, a correctly configured cell; set it to try a wrong mount).
  std::optional<std::array<double, 3>> sim_sensor_mount_rpy_deg;
};

class Daemon {
 public:
  explicit Daemon(DaemonOptions opt);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Everything up to READY: configuration, simulator (if any), control program, RTDE, sensor,
  /// threads, socket. Throws robocut::Error naming what failed and what to do.
  void start();
  /// The command loop on the calling thread until shutdown (request, signal). Then a safe stop
  /// and an orderly tear-down. Returns the process exit code.
  int run();
  /// Ask run() to return (async-signal-safe).
  void request_shutdown() noexcept;
  /// True once start() finished and the socket accepts clients.
  [[nodiscard]] bool ready() const noexcept;
  [[nodiscard]] std::string socket_path() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace robocut::daemon
