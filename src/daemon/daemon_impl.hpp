// Daemon::Impl: the composition of the daemon's rooms, and the command thread's work between
// them. Each room is its own class with its own thread contract:
//
//   robot_link     RobotLink       dashboard check, RTDE, program upload, controller messages
//   live_io        LiveIo          the control step's I/O over RTDE and the F/T ring
//                  ControlThread   the SCHED_FIFO thread ticking the ControlLoop
//   learner        Learner         knife selection, trial cuts, recovery (the learner thread)
//   recordings     Recordings      session logs, the cap and rotation, the black box
//   command_server CommandServer   the Unix socket, clients, fairness
//   sim_child      SimChild        robocutd --sim: robocut-sim serve as a child process
//
// What stays here, in files by topic: start-up and tear-down (daemon.cpp), what each request
// does (requests.cpp), the job table and the control loop's events (jobs.cpp), the status
// reply (status.cpp).
//
// Thread contract: every member function runs on the command thread (start() on the thread that
// constructs the daemon, before the command thread starts).
#pragma once

#include <nlohmann/json.hpp>

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "command_server.hpp"
#include "learner.hpp"
#include "live_io.hpp"
#include "recordings.hpp"
#include "robocut/common/clock.hpp"
#include "robocut/common/config.hpp"
#include "robocut/daemon/api.hpp"
#include "robocut/daemon/control_loop.hpp"
#include "robocut/daemon/daemon.hpp"
#include "robocut/ft/wrench_source.hpp"
#include "robocut/knife/classifier.hpp"
#include "robocut/rt/cpu_latency.hpp"
#include "robot_link.hpp"
#include "sim_child.hpp"
#include "telemetry.hpp"

namespace robocut::daemon {

using json = nlohmann::json;

/// A request waiting for the control thread or the learner.
struct Pending {
  std::uint64_t client = 0;
  std::string id_json;
  Command cmd = Command::kStatus;
  bool wait = false;
  bool learner = false;  ///< finished by the learner's result, not by the control's job end
  bool accepted = false;
  json slices = json::array();
  std::map<int, json> metrics;  ///< the paper's metrics of slices whose slice event is pending
  std::string recording;        ///< file recorded for this job
  int slices_requested = 0;
  common::TimeNs last_progress = 0;
};

/// A reply or event line: never throws on text that is not UTF-8 (such bytes become U+FFFD).
std::string dump_line(const json& j);
/// "fruit", "serrated" or "between" (turning) for wrist 3 at `q6`.
const char* knife_of(double q6);

struct Daemon::Impl {
  DaemonOptions opt;
  common::Config cfg;
  std::string socket_path, log_dir;
  gid_t group_gid = static_cast<gid_t>(-1);
  bool group_found = false;

  // Rooms, in the order they are started (and stopped in reverse).
  std::unique_ptr<SimChild> sim;
  std::unique_ptr<RobotLink> robot;
  // Declared before the sensor: its receive thread reads it until the sensor is destroyed.
  rt::LatestSlot<ft::Rotation> sensor_orientation;  ///< control thread -> gravity compensation
  std::unique_ptr<ft::WrenchSource> sensor;
  /// Net F/T counts per N and N m in use: "device" (read from netftapi2.xml), "config"
  /// (calibration = "config", or the sensor did not answer: calibration_error says why).
  std::string calibration_source;
  std::string calibration_error;
  std::unique_ptr<LiveIo> io;
  std::unique_ptr<ControlLoop> loop;
  std::unique_ptr<rt::CpuLatencyHold> latency_hold;  ///< while the RT threads run
  ControlThread control;
  std::unique_ptr<knife::KnifeModel> model;
  std::string model_error;
  std::unique_ptr<Learner> learner;
  std::unique_ptr<Telemetry> telemetry;  ///< [telemetry] enabled: the status over UDP
  std::unique_ptr<Recordings> recordings;
  CommandServer server;

  std::atomic<bool> shutdown{false};
  std::atomic<bool> is_ready{false};
  bool stopped = false;

  // Jobs (jobs.cpp).
  std::uint64_t next_job = 1;
  std::map<std::uint64_t, Pending> pending;  ///< by job
  std::uint64_t motion_job = 0;              ///< the job holding motion, 0 = none
  std::uint64_t motion_client = 0;
  control::SequencerConfig cell;  ///< the cell geometry the sequencer has (command thread's copy)

  // Watchdog and counters.
  std::uint64_t watchdog_usec = 0;
  std::uint64_t watchdog_feeds = 0;     ///< WATCHDOG=1 sent
  std::uint64_t watchdog_withheld = 0;  ///< feeds skipped because the heartbeat stood still
  std::uint64_t last_heartbeat = 0;
  common::TimeNs last_watchdog = 0;
  common::MonotonicClock clock;
  std::uint64_t requests = 0, request_errors = 0;
  int fault_count = 0;

  explicit Impl(DaemonOptions o) : opt(std::move(o)) {}

  // daemon.cpp: start-up, the command loop, tear-down.
  void load_configuration();
  void start_sim();
  void read_device_calibration();
  void connect_sensor();
  void check_static_load_and_tare();
  void start_control();
  [[nodiscard]] ControlTiming control_timing() const;
  void start();
  int run();
  void feed_watchdog();
  void stop_all();
  [[nodiscard]] control::SequencerConfig sequencer_config() const;

  // requests.cpp: what each request does.
  void handle_request(Client& c, const std::string& line);
  void submit_motion(Client& c, const Request& q);
  void submit_reset(Client& c, const Request& q);
  void load_food(Client& c, const Request& q);
  void sim_fault(Client& c, const Request& q);
  json version_json();

  // jobs.cpp: the job table, replies, events.
  void reply_ok(Client& c, const std::string& id_json, Command cmd, const json& result);
  void reply_err(Client& c, const std::string& id_json, const std::string& code,
                 const std::string& msg);
  void broadcast(const json& ev, std::uint64_t job);
  void finish_job(std::uint64_t job, bool ok, const std::string& code, const std::string& msg,
                  json result);
  void on_control_event(const ControlEvent& e);
  void progress_events();
  /// Session-log metadata of the cell now (food, knife, source, geometry).
  [[nodiscard]] log::Metadata cell_metadata() const;
  /// Start recording a job; "" or the error.
  std::string record_job(std::uint64_t job, const std::string& what, const json& policy,
                         const std::string& food_name);

  // status.cpp
  json status_json();
};

}  // namespace robocut::daemon
