// robocutd: the robocut real-time daemon (docs/operations.md).
//   robocutd --config /etc/robocut/robocut.toml      a real UR5e and F/T sensor
//   robocutd --sim [--food potato]                   the simulated cell (a child robocut-sim) on
//   loopback robocutd --check-config FILE                     validate a configuration and print it
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <unistd.h>

#include <malloc.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/version.hpp"
#include "robocut/daemon/daemon.hpp"
#include "robocut/rt/rt_thread.hpp"

namespace {
constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitConfig = 2;
constexpr int kExitUnreachable = 3;  // robot, sensor or socket could not be set up
constexpr int kExitRealtime = 4;     // threads.rt_policy = "enforce" and no real time
constexpr int kExitUsage = 64;

robocut::daemon::Daemon* g_daemon = nullptr;
void on_signal(int) {
  if (g_daemon != nullptr) g_daemon->request_shutdown();
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"robocutd: real-time food-cutting controller daemon for a UR5e"};
  app.footer(
      "Exit codes: 0 clean shutdown, 1 runtime failure, 2 configuration error, 3 robot, sensor or "
      "socket unreachable at start-up, 4 real time required (threads.rt_policy = \"enforce\") "
      "but not available, 64 usage. docs/operations.md");
  std::string check_file;
  bool show_version = false;
  robocut::daemon::DaemonOptions o;
  app.add_option("--check-config", check_file,
                 "Load and validate FILE, print the effective configuration, exit non-zero on "
                 "error")
      ->option_text("FILE");
  app.add_flag("--version", show_version, "Print the version and exit");
  app.add_option("-c,--config", o.config_path,
                 "Configuration file (default " ROBOCUT_SYSCONF_DIR
                 "/robocut.toml; with --sim "
                 "the source tree's firmware_cfg/robocut.toml when run from the build tree)")
      ->option_text("FILE");
  app.add_flag("--sim", o.sim,
               "Run the simulated UR5e, sensor and food (robocut-sim serve, started as a child "
               "process) on loopback: no hardware");
  app.add_option("--food", o.food, "With --sim: the food in the vise (foods.toml id)")
      ->capture_default_str();
  app.add_option("--seed", o.seed, "With --sim: sample seed")->capture_default_str();
  app.add_option("--socket", o.socket, "Command socket (overrides paths.socket)")
      ->option_text("PATH");
  app.add_option("--log-dir", o.log_dir, "Session logs (overrides paths.log_dir)")
      ->option_text("DIR");
  app.add_option("--foods", o.foods_file, "With --sim: food library (default beside the config)")
      ->option_text("FILE");
  app.add_option("--knives", o.knives_file, "With --sim: knife library (default beside the config)")
      ->option_text("FILE");
  app.add_option("--sim-exe", o.sim_exe,
                 "With --sim: the robocut-sim to start (default: beside robocutd, else PATH)")
      ->option_text("FILE");
  std::vector<double> sim_mount;
  app.add_option("--sim-sensor-mount-rpy", sim_mount,
                 "With --sim: mount the simulated sensor at this roll pitch yaw [deg] instead of "
                 "sensor.mount_rpy_deg (to see the start-up check refuse a wrong mount)")
      ->expected(3)
      ->option_text("R P Y");
  app.add_option("--command-group", o.command_group,
                 "Group allowed to send motion commands (overrides paths.command_group)");
  app.add_flag("--learner-busy", o.learner_busy,
               "Benchmark: keep the learner thread CPU-bound when it has no job");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitUsage;
  }
  if (sim_mount.size() == 3)
    o.sim_sensor_mount_rpy_deg = {sim_mount[0], sim_mount[1], sim_mount[2]};
  if (show_version) {
    std::printf("robocutd %s (%s)\n", robocut::version_string(), robocut::git_hash());
    return kExitOk;
  }
  if (!check_file.empty()) {
    try {
      const auto cfg = robocut::common::load_config(check_file);
      robocut::daemon::check_configured_files(cfg);
      std::cout << "# effective configuration from " << check_file << " (digest "
                << robocut::common::config_digest(cfg) << ")\n"
                << robocut::common::to_toml(cfg);
      return kExitOk;
    } catch (const robocut::Error& e) {
      std::cerr << "robocutd: " << e.what() << '\n';
      return kExitConfig;
    }
  }
  if (o.config_path.empty()) {
    // --sim: the source tree's firmware_cfg when this binary runs from its build tree, else the
    // installed configuration.
    const std::string src = std::string(ROBOCUT_FIRMWARE_DIR) + "/robocut.toml";
    o.config_path = o.sim && ::access(src.c_str(), R_OK) == 0
                        ? src
                        : std::string(ROBOCUT_SYSCONF_DIR) + "/robocut.toml";
  }
  // Log to stderr (the journal under systemd, which stamps the time itself).
  spdlog::set_default_logger(spdlog::stderr_color_mt("robocutd"));
  if (std::getenv("JOURNAL_STREAM") != nullptr) spdlog::set_pattern("[%l] %v");
  std::signal(SIGPIPE, SIG_IGN);
  // mlockall locks every thread's whole stack: 2 MiB each instead of glibc's 8 MiB; and one
  // malloc arena, not one 64 MiB reservation per allocating thread (the real-time threads do not
  // allocate, so nothing contends for it). docs/performance.md, "Memory". Sanitizer builds keep
  // glibc's stacks: their instrumentation needs several times the stack (a TSan robocutd
  // overflowed 1 MiB starting its threads).
  ::mallopt(M_ARENA_MAX, 1);
#if !defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
  try {
    robocut::rt::set_default_thread_stack(robocut::rt::kDaemonThreadStackBytes);
  } catch (const robocut::Error& e) {
    spdlog::warn("{}; the threads keep glibc's default stack", e.what());
  }
#endif
  robocut::daemon::Daemon d(o);
  g_daemon = &d;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    d.start();
  } catch (const robocut::ConfigError& e) {
    spdlog::critical("{}", e.what());
    return kExitConfig;
  } catch (const robocut::RealtimeError& e) {
    spdlog::critical("{} (set threads.rt_policy = \"best_effort\" to run without real time)",
                     e.what());
    return kExitRealtime;
  } catch (const robocut::IoError& e) {
    spdlog::critical("{}", e.what());
    return kExitUnreachable;
  } catch (const std::exception& e) {
    spdlog::critical("start-up failed: {}", e.what());
    return kExitFailure;
  }
  const int rc = d.run();
  g_daemon = nullptr;
  spdlog::info("robocutd stopped");
  return rc == 0 ? kExitOk : kExitFailure;
}
