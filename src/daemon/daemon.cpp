#include "robocut/daemon/daemon.hpp"

#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <pwd.h>
#include <sys/eventfd.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/un.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include "robocut/common/clock.hpp"
#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/common/knife.hpp"
#include "robocut/common/version.hpp"
#include "robocut/daemon/api.hpp"
#include "robocut/daemon/control_loop.hpp"
#include "robocut/daemon/replay.hpp"
#include "robocut/ft/gravity.hpp"
#include "robocut/ft/netft_udp.hpp"
#include "robocut/ft/source_factory.hpp"
#include "robocut/knife/classifier.hpp"
#include "robocut/knife/dataset.hpp"
#include "robocut/knife/features.hpp"
#include "robocut/log/session_recorder.hpp"
#include "robocut/rt/periodic_timer.hpp"
#include "robocut/rt/rt_thread.hpp"
#include "robocut/sim/cell_geometry.hpp"
#include "robocut/sim/dashboard_server.hpp"
#include "robocut/sim/food.hpp"
#include "robocut/sim/netft_server.hpp"
#include "robocut/sim/plant.hpp"
#include "robocut/sim/rtde_server.hpp"
#include "robocut/sim/sim_robot.hpp"
#include "robocut/ur/command_map.hpp"
#include "robocut/ur/dashboard_client.hpp"
#include "robocut/ur/primary_client.hpp"
#include "robocut/ur/register_map.hpp"
#include "robocut/ur/rtde_client.hpp"

namespace robocut::daemon {

using json = nlohmann::json;
using common::Fault;
using common::Phase;
namespace fs = std::filesystem;

namespace {

std::string errno_str(int e) { return std::strerror(e); }

/// A reply or event line: never throws on text that is not UTF-8 (such bytes become U+FFFD).
std::string dump_line(const json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string now_stamp() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y%m%d-%H%M%S", &tm);
  return b;
}

const char* knife_of(double q6) {
  const auto k = common::knife_down(q6);
  return k ? common::knife_name(*k).data() : "between";
}

const char* safety_state_name(common::SafetyState s) {
  switch (s) {
    case common::SafetyState::kNormal:
      return "normal";
    case common::SafetyState::kReduced:
      return "reduced";
    case common::SafetyState::kProtectiveStop:
      return "protective_stop";
    case common::SafetyState::kSafeguardStop:
      return "safeguard_stop";
    case common::SafetyState::kEmergencyStop:
      return "emergency_stop";
    case common::SafetyState::kFault:
      return "fault";
  }
  return "fault";
}

// ---------------------------------------------------------------- the simulated cell (--sim)
struct SimCell {
  sim::FoodLibrary foods;
  sim::KnifeLibrary knives;
  sim::Plant plant;
  sim::SimRobot robot;
  sim::RtdeServer rtde;
  sim::NetFtServer netft;
  sim::DashboardServer dash;
  std::string food;

  SimCell(const std::string& foods_file, const std::string& knives_file, const std::string& f,
          std::uint64_t seed, double rate_hz)
      : foods(sim::FoodLibrary::load(foods_file)),
        knives(sim::KnifeLibrary::load(knives_file)),
        plant(foods, knives, sim::PlantConfig{}, seed),
        robot([&]() -> sim::Plant& {
          plant.load_food(f, seed, true);
          plant.arm().set_wrist(0.0);  // fruit knife down: the trial cuts use it
          plant.place_edge_above_food(0.02);
          return plant;
        }()),
        rtde(
            [] {
              sim::RtdeServerOptions o;
              o.rt_priority = 70;  // the controller's 500 Hz cycle is hard real time
              return o;
            }(),
            robot),
        netft(
            [&] {
              sim::NetFtServerOptions o;
              o.rate_hz = rate_hz;
              o.seed = seed;
              o.rt_priority = 70;
              return o;
            }(),
            [this, v = std::array<std::int32_t, 6>{}](std::int32_t out[6]) mutable {
              (void)robot.sensor_counts().read(v);  // a missed read repeats the last counts
              std::copy(v.begin(), v.end(), out);
            }),
        dash(robot, 0, 0),
        food(f) {}
};

// ---------------------------------------------------------------- control I/O over the wire
/// The control step's I/O on the robot PC: RTDE (the register map, the session token) and the
/// F/T source's full-rate ring. It also publishes the sensor orientation for the source's
/// gravity compensation from every state it reads. Thread contract: the rt_ members on the
/// control thread; pause()/resume() from the learner (a reconnect).
class LiveIo final : public control::ControlIo {
 public:
  LiveIo(ur::RtdeClient& r, ft::WrenchSource& s, rt::LatestSlot<ft::Rotation>* orientation,
         double stop_decel)
      : rtde_(r), src_(s), orient_(orientation) {
    // The first package of a session is an explicit stop (with the token): the registers may
    // hold what a dead session left there.
    reg_ = ur::stop_registers(stop_decel);
    seq_ = ur::regs::own_stop_seq(0);
  }
  bool rt_robot(common::RobotFeedback& f) noexcept override {
    if (pause_req_.load()) {
      pause_ack_.store(true);
      return false;
    }
    ur::RobotState s;
    if (!rtde_.rt_latest(s)) return false;
    f = ur::feedback_of(s, rtde_.session_token(), seq_);
    if (orient_ != nullptr) {
      orient_->write(ft::Rotation::of(
          ft::rotvec_to_matrix(common::Vec3(s.tcp_pose[3], s.tcp_pose[4], s.tcp_pose[5]))));
    }
    return true;
  }
  [[nodiscard]] bool rt_robot_connected() const noexcept override {
    return !pause_req_.load() && rtde_.connected();
  }
  bool rt_command(const common::MotionCommand& c) noexcept override {
    // A new command replaces the registers; kNone repeats the last one (a discrete command is
    // not re-executed: same sequence number; a speedl outside cutting has been superseded by a
    // stop or a move already).
    if (c.kind != common::MotionCommand::kNone) {
      reg_ = ur::to_registers(c);
      if (c.kind != common::MotionCommand::kSpeedL) seq_ = c.seq;
    }
    if (pause_req_.load()) return false;
    return rtde_.rt_send_command(reg_.cmd, seq_, reg_.p);
  }
  bool rt_safe_stop(double decel) noexcept override {
    reg_ = ur::stop_registers(decel);
    seq_ = ur::regs::own_stop_seq(seq_);  // a new number: the program takes it as new
    return rtde_.rt_send_command(reg_.cmd, seq_, reg_.p);
  }
  bool rt_next_ft(ft::FtSample& s) noexcept override { return src_.rt_next(s); }
  void rt_tare(int samples) noexcept override { src_.tare(samples); }

  /// Keep the control thread away from the RTDE client (for a reconnect). Returns once the
  /// control thread has acknowledged (or `heartbeat` stopped: no control thread).
  void pause(const std::function<std::uint64_t()>& heartbeat) {
    pause_ack_.store(false);
    pause_req_.store(true);
    const auto hb0 = heartbeat();
    for (int i = 0; i < 2000 && !pause_ack_.load(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      if (i > 500 && heartbeat() == hb0) break;  // the control loop is not running
    }
  }
  void resume() { pause_req_.store(false); }

 private:
  ur::RtdeClient& rtde_;
  ft::WrenchSource& src_;
  rt::LatestSlot<ft::Rotation>* orient_;
  ur::RegisterCommand reg_;
  std::int32_t seq_ = 0;
  std::atomic<bool> pause_req_{false}, pause_ack_{false};
};

// ---------------------------------------------------------------- loop statistics
struct LoopStats {
  std::uint64_t ticks = 0, overruns = 0, missed = 0;
  double wake_p50_us = 0, wake_p99_us = 0, wake_max_us = 0;
  double ft_to_cmd_p50_us = 0, ft_to_cmd_p99_us = 0, ft_to_cmd_max_us = 0;
  std::uint64_t ft_to_cmd_count = 0;
};

// ---------------------------------------------------------------- command clients
struct Client {
  int fd = -1;
  std::uint64_t id = 0;
  std::string in, out;
  struct Line {
    std::string text;
    bool too_long = false;  // the place of a line that was over kMaxRequestBytes
  };
  std::deque<Line> lines;   // complete requests not yet handled (oldest first)
  bool discarding = false;  // inside an over-long line
  bool subscribed = false;
  bool may_move = false;
  bool closing = false;  // close once `out` is flushed
  uid_t uid = 0;
  pid_t pid = 0;
};

struct Pending {  // a request waiting for the control thread or the learner
  std::uint64_t client = 0;
  std::string id_json;
  Command cmd = Command::kStatus;
  bool wait = false;
  bool learner = false;  // finished by the learner's result, not by the control's job end
  bool accepted = false;
  json slices = json::array();
  std::string recording;  // file recorded for this job
  int slices_requested = 0;
  common::TimeNs last_progress = 0;
};

struct LearnerJob {
  std::uint64_t job = 0;
  Request req;
  uid_t uid = 0;  ///< who asked (the socket's peer credentials)
  pid_t pid = 0;
  enum Kind { kSelectKnife, kTrialCut, kRecover } kind = kSelectKnife;
};

struct LearnerResult {
  std::uint64_t job = 0;
  bool ok = false;
  std::string code, message;
  json result;
};

}  // namespace

// ================================================================ Impl
struct Daemon::Impl {
  DaemonOptions opt;
  common::Config cfg;
  std::string config_dir;
  std::string socket_path, log_dir;
  gid_t group_gid = static_cast<gid_t>(-1);
  bool group_found = false;

  std::unique_ptr<SimCell> simcell;
  std::string robot_host;
  int rtde_port = 0, dash_port = 0, primary_port = 0;
  std::string script;  // the program as uploaded (token and stop deceleration written in)
  std::string script_path;
  std::int32_t session_token = 0;
  std::unique_ptr<ur::PrimaryClient> primary;
  std::string program_error;  // the controller's last word on the program (status, faults)
  std::unique_ptr<ur::RtdeClient> rtde;
  // Declared before the sensor: its receive thread reads it until the sensor is destroyed.
  rt::LatestSlot<ft::Rotation> sensor_orientation;  ///< control thread -> F/T gravity compensation
  std::unique_ptr<ft::WrenchSource> sensor;
  std::unique_ptr<LiveIo> io;
  std::unique_ptr<ControlLoop> loop;
  std::unique_ptr<knife::KnifeModel> model;
  std::string model_error;
  log::SessionRecorder recorder{16384};
  std::string recording_path;  // "" = not recording
  bool recording_manual = false;
  std::uint64_t recording_job = 0;

  // threads
  std::thread control_th, learner_th;
  std::atomic<bool> control_run{false}, learner_run{false};
  rt::LatestSlot<LoopStats> loop_stats;
  rt::RtSetupReport control_report;
  std::atomic<bool> shutdown{false};
  std::atomic<bool> is_ready{false};
  bool stopped = false;

  // learner
  std::mutex lmu;
  std::condition_variable lcv;
  std::deque<LearnerJob> ljobs;
  std::deque<ControlEvent> levents;  // events of learner jobs, forwarded by the command thread
  std::deque<LearnerResult> lresults;
  int lresult_fd = -1;  // eventfd: the learner woke the command loop
  std::atomic<std::uint64_t> learner_job{0};
  std::atomic<std::uint64_t> busy_iterations{0};

  // command
  int listen_fd = -1;
  bool socket_bound = false;      // we created the socket file (and so remove it)
  std::map<int, Client> clients;  // by fd
  std::uint64_t next_client = 1;
  std::uint64_t next_job = 1;
  std::map<std::uint64_t, Pending> pending;  // by job
  std::uint64_t motion_job = 0;              // the job holding motion, 0 = none
  std::uint64_t motion_client = 0;
  std::uint64_t watchdog_usec = 0;
  std::uint64_t watchdog_feeds = 0;        ///< WATCHDOG=1 sent
  std::uint64_t watchdog_withheld = 0;     ///< feeds skipped because the heartbeat stood still
  std::atomic<bool> control_stall{false};  ///< sim_fault control_stall
  std::uint64_t last_heartbeat = 0;
  common::TimeNs last_watchdog = 0;
  common::MonotonicClock clock;
  std::uint64_t requests = 0, request_errors = 0, clients_total = 0, blackbox_dumps = 0;
  std::string last_blackbox;
  int fault_count = 0;
  control::SequencerConfig cell;  // the cell geometry the sequencer has (command thread's copy)

  explicit Impl(DaemonOptions o) : opt(std::move(o)) {}

  // ---------------------------------------------------------- start-up
  void load_configuration() {
    cfg = common::load_config(opt.config_path);
    const auto slash = opt.config_path.rfind('/');
    config_dir = slash == std::string::npos ? "." : opt.config_path.substr(0, slash);
    socket_path = opt.socket.empty() ? cfg.paths.socket : opt.socket;
    log_dir = opt.log_dir.empty() ? cfg.paths.log_dir : opt.log_dir;
    if (!opt.command_group.empty()) cfg.paths.command_group = opt.command_group;
    if (socket_path.size() >= sizeof(sockaddr_un::sun_path)) {
      throw UsageError("socket path '" + socket_path + "' is too long for a Unix socket (" +
                       std::to_string(socket_path.size()) + " characters, at most 107)");
    }
    // Group for motion commands.
    std::vector<char> buf(16384);
    group grp{};
    group* res = nullptr;
    if (getgrnam_r(cfg.paths.command_group.c_str(), &grp, buf.data(), buf.size(), &res) == 0 &&
        res != nullptr) {
      group_gid = grp.gr_gid;
      group_found = true;
    } else {
      spdlog::warn(
          "group '{}' (paths.command_group) does not exist: only root may send motion "
          "commands (create it with: groupadd --system {})",
          cfg.paths.command_group, cfg.paths.command_group);
    }
    // Knife model (libsvm-free decision function; loading touches no locale on RT threads: done
    // here, before any real-time thread starts).
    const std::string mpath = common::config_relative(cfg, cfg.paths.knife_model);
    try {
      model = std::make_unique<knife::KnifeModel>(knife::KnifeModel::load(mpath));
    } catch (const Error& e) {
      model_error = e.what();
      spdlog::warn("knife model not loaded, select_knife is unavailable: {}", model_error);
    }
    fs::create_directories(log_dir);
  }

  void start_sim() {
    const std::string foods = opt.foods_file.empty() ? config_dir + "/foods.toml" : opt.foods_file;
    const std::string knives =
        opt.knives_file.empty() ? config_dir + "/knives.toml" : opt.knives_file;
    simcell =
        std::make_unique<SimCell>(foods, knives, opt.food, opt.seed, cfg.sensor.netft.rate_hz);
    (void)simcell->foods.get(opt.food);  // unknown food: UsageError naming the known ones
    simcell->rtde.start();
    simcell->netft.start();
    simcell->dash.start();
    robot_host = "127.0.0.1";
    rtde_port = simcell->rtde.port();
    dash_port = simcell->dash.dashboard_port();
    primary_port = simcell->dash.primary_port();
    cfg.sensor.transport = "netft_udp";
    cfg.sensor.netft.host = "127.0.0.1";
    cfg.sensor.netft.port = simcell->netft.port();
    cfg.sensor.netft.counts_per_force = 1e6;
    cfg.sensor.netft.counts_per_torque = 1e6;
    cfg.sensor.netft.mode = "realtime";
    spdlog::info(
        "simulated cell: {} in the vise; RTDE :{}, dashboard :{}, primary :{}, "
        "Net F/T :{}",
        opt.food, rtde_port, dash_port, primary_port, cfg.sensor.netft.port);
  }

  control::SequencerConfig sequencer_config() const {
    auto sc = control::SequencerConfig::from_config(cfg);
    if (simcell) sim::apply_cell_geometry(sim::geometry_of(simcell->robot), sc);
    return sc;
  }

  /// The robot must be able to run the program before anything is sent: remote control, powered
  /// and brakes released, safety NORMAL (each refusal names what to do at the cell).
  void check_robot() {
    if (!simcell) {
      robot_host = cfg.robot.host;
      rtde_port = cfg.robot.rtde_port;
      dash_port = cfg.robot.dashboard_port;
      primary_port = cfg.robot.primary_port;
    }
    script_path = common::config_relative(cfg, cfg.robot.control_script);
    std::string text;
    try {
      text = common::read_file(script_path);
    } catch (const Error& e) {
      throw IoError(std::string("cannot read the control program: ") + e.what() +
                    " (robot.control_script in the configuration)");
    }
    session_token = ur::draw_session_token();
    script =
        ur::prepare_control_program(text, script_path, session_token, cfg.control.stop_decel_mps2);
    ur::DashboardClient d(robot_host, dash_port);
    try {
      d.connect();
      const auto mode = d.robot_mode();
      const auto safety = d.safety_status();
      spdlog::info("robot mode: {}; safety status: {}", ur::to_string(mode), ur::to_string(safety));
      if (!d.is_in_remote_control()) {
        throw RobotError(
            "the robot is in local control: switch the teach pendant to remote "
            "control (Settings > System > Remote Control) and restart robocutd");
      }
      if (mode != ur::RobotMode::kRunning) {
        throw RobotError(std::string("the robot is in mode ") + ur::to_string(mode) +
                         ", not RUNNING: power it on and release the brakes at the teach "
                         "pendant, then start robocutd");
      }
      if (safety != ur::SafetyStatus::kNormal && safety != ur::SafetyStatus::kReduced) {
        throw RobotError(std::string("the robot's safety status is ") + ur::to_string(safety) +
                         ": clear it at the cell (docs/operations.md, faults and recovery), then "
                         "start robocutd");
      }
    } catch (const IoError& e) {
      throw IoError(std::string("dashboard server ") + robot_host + ":" +
                    std::to_string(dash_port) + ": " + e.what());
    }
  }

  void connect_rtde() {
    ur::RtdeClientOptions ro;
    ro.host = robot_host;
    ro.port = rtde_port;
    ro.frequency_hz = cfg.robot.rtde_frequency_hz;
    ro.read_timeout_ms = static_cast<int>(cfg.robot.read_timeout_ms);
    ro.realtime_thread = true;
    ro.thread.priority = cfg.threads.rtde.priority;
    ro.thread.cpu = cfg.threads.rtde.cpu;
    ro.thread.policy = rt::parse_rt_policy(cfg.threads.rt_policy);
    ro.session_token = session_token;
    ro.stop_decel_mps2 = cfg.control.stop_decel_mps2;
    rtde = std::make_unique<ur::RtdeClient>(ro);
    rtde->connect();
    const auto* v = rtde->controller_version();
    spdlog::info("RTDE connected to {}:{}: controller {}.{}.{}.{}, {} Hz", robot_host, rtde_port,
                 v[0], v[1], v[2], v[3], cfg.robot.rtde_frequency_hz);
  }

  /// Send the program once the controller holds this session's stop and token (so the program
  /// obeys nothing a dead session left), and wait until it reports in over RTDE. Throws
  /// RobotError with the controller's text when it refuses the program.
  void upload_program(double timeout_s = 5.0) {
    const auto t0 = clock.now_ns();
    const auto within = [&] { return common::ns_to_s(clock.now_ns() - t0) < timeout_s; };
    ur::RobotState rs;
    while (!(rtde->rt_latest(rs) && rs.in_token == session_token)) {
      if (!within()) {
        throw IoError("the controller did not take robocutd's stop and session token within " +
                      std::to_string(timeout_s) + " s (RTDE input registers 24-26 in use?)");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (!primary) primary = std::make_unique<ur::PrimaryClient>(robot_host, primary_port);
    if (!primary->connected()) primary->connect();
    primary->upload(script, "robocut_control", static_cast<int>(timeout_s * 1000));
    spdlog::info("control program started on {}:{} ({} bytes, session token {})", robot_host,
                 primary_port, script.size(), session_token);
    while (!(rtde->rt_latest(rs) && ur::program_running(rs, session_token))) {
      if (!within()) {
        throw RobotError(
            "the control program started but did not report in with this session's token "
            "within " +
            std::to_string(timeout_s) + " s (program state " +
            std::to_string(rs.out_int[ur::regs::kState - 24]) + ")");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  /// What the controller said since the last call: logged, and the last error kept for status.
  void poll_controller_messages() {
    if (primary) {
      for (const auto& m : primary->drain()) {
        const std::string text = ur::primary::describe(m);
        if (m.type == ur::primary::MessageType::kRuntimeException ||
            (m.type == ur::primary::MessageType::kErrorCode &&
             m.level >= ur::primary::kLevelViolation)) {
          spdlog::error("controller: {}", text);
          program_error = text;
          broadcast({{"event", "controller"}, {"level", "error"}, {"text", text}}, 0);
        } else {
          spdlog::info("controller: {}", text);
        }
      }
    }
    if (rtde) {
      rtde->poll_messages([](const ur::TextMessage& m) {
        const char* lvl[] = {"exception", "error", "warning", "info"};
        spdlog::warn("controller (RTDE, {}): {} [{}]", lvl[m.level < 4 ? m.level : 3], m.text,
                     m.source);
      });
    }
  }

  void connect_sensor() {
    rt::RtThreadSpec t;
    t.name = "rc-ft";
    t.priority = cfg.threads.sensor.priority;
    t.cpu = cfg.threads.sensor.cpu;
    t.stack_prefault_bytes = 64 * 1024;
    t.lock_memory = false;  // the control thread locks the process's memory
    t.policy = rt::parse_rt_policy(cfg.threads.rt_policy);
    // Net F/T or CAN; a gravity model compensates at the orientation the control loop publishes.
    sensor = ft::make_wrench_source(cfg.sensor, &t, &sensor_orientation);
    sensor->start();
    sensor->tare(100);
    spdlog::info("F/T sensor streaming ({})", cfg.sensor.transport);
  }

  void start_control() {
    io = std::make_unique<LiveIo>(*rtde, *sensor, &sensor_orientation, cfg.control.stop_decel_mps2);
    const auto sc = sequencer_config();
    cell = sc;
    loop = std::make_unique<ControlLoop>(cfg, sc, *io, cfg.sensor.netft.rate_hz);
    rt::RtThreadSpec spec;
    spec.name = "rc-control";
    spec.priority = cfg.threads.control.priority;
    spec.cpu = cfg.threads.control.cpu;
    spec.policy = rt::parse_rt_policy(cfg.threads.rt_policy);
    control_run = true;
    const auto period = static_cast<common::TimeNs>(cfg.control.period_ms * 1e6);
    control_th = rt::start_rt_thread(
        spec,
        [this, period] {
          common::MonotonicClock c;
          rt::PeriodicTimer timer(c, period);
          rt::LatencyHistogram ft_lat;
          timer.start();
          // Every exit path commands a safe stop first (also when the loop is asked to end).
          struct Guard {
            ControlLoop& l;
            ~Guard() { l.rt_safe_stop(); }
          } guard{*loop};
          std::uint64_t n = 0;
          while (control_run.load(std::memory_order_acquire)) {
            if (control_stall.load(std::memory_order_relaxed)) {
              // Fault injection (--sim only): a control thread that stops ticking. Not an RT
              // path any more: the heartbeat stops, the watchdog is withheld, the robot
              // program's input watchdog stops the arm.
              while (control_stall.load() && control_run.load())
                std::this_thread::sleep_for(std::chrono::milliseconds(1));
            }
            timer.rt_wait_next();
            const common::TimeNs now = c.now_ns();
            loop->rt_tick(now);
            const Status st = loop->status();
            if (st.sensor_age_ms >= 0) {
              ft_lat.add(c.now_ns() - (now - static_cast<common::TimeNs>(st.sensor_age_ms * 1e6)));
            }
            if (++n % 50 == 0) {
              const auto& ts = timer.stats();
              LoopStats ls;
              ls.ticks = ts.ticks;
              ls.overruns = ts.overruns;
              ls.missed = ts.missed;
              ls.wake_p50_us = static_cast<double>(ts.latency.percentile_ns(0.5)) * 1e-3;
              ls.wake_p99_us = static_cast<double>(ts.latency.percentile_ns(0.99)) * 1e-3;
              ls.wake_max_us = static_cast<double>(ts.latency.max_ns()) * 1e-3;
              ls.ft_to_cmd_p50_us = static_cast<double>(ft_lat.percentile_ns(0.5)) * 1e-3;
              ls.ft_to_cmd_p99_us = static_cast<double>(ft_lat.percentile_ns(0.99)) * 1e-3;
              ls.ft_to_cmd_max_us = static_cast<double>(ft_lat.max_ns()) * 1e-3;
              ls.ft_to_cmd_count = ft_lat.count();
              loop_stats.write(ls);
            }
          }
        },
        &control_report);
    if (!control_report.warnings.empty()) {
      spdlog::warn(
          "control thread runs without full real-time set-up (threads.rt_policy = "
          "best_effort):\n{}",
          control_report.warnings);
    }
  }

  void start_learner() {
    lresult_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (lresult_fd < 0) throw IoError("eventfd: " + errno_str(errno));
    learner_run = true;
    learner_th = std::thread([this] { learner_main(); });
  }

  void open_socket() {
    listen_fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (listen_fd < 0) throw IoError("socket(AF_UNIX): " + errno_str(errno));
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, socket_path.c_str(), sizeof a.sun_path - 1);
    // A socket file left by a daemon that died: remove it, unless someone still answers.
    if (::access(socket_path.c_str(), F_OK) == 0) {
      const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
      const bool alive =
          ::connect(probe, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;  // NOLINT
      ::close(probe);
      if (alive) {
        throw IoError("another robocutd is answering on " + socket_path +
                      ": stop it first (systemctl stop robocutd) or use --socket");
      }
      ::unlink(socket_path.c_str());
    }
    const mode_t old = ::umask(0117);
    const int rc = ::bind(listen_fd, reinterpret_cast<sockaddr*>(&a), sizeof a);  // NOLINT
    const int e = errno;
    ::umask(old);
    if (rc != 0) {
      throw IoError("cannot create the command socket " + socket_path + ": " + errno_str(e) +
                    (e == ENOENT ? " (its directory does not exist: create it, or let systemd's "
                                   "RuntimeDirectory= do it)"
                                 : ""));
    }
    socket_bound = true;
    ::chmod(socket_path.c_str(), 0660);
    if (group_found && ::chown(socket_path.c_str(), static_cast<uid_t>(-1), group_gid) != 0) {
      spdlog::warn("cannot give {} to group {}: {}", socket_path, cfg.paths.command_group,
                   errno_str(errno));
    }
    if (::listen(listen_fd, 64) != 0)
      throw IoError("listen " + socket_path + ": " + errno_str(errno));
  }

  void start() {
    load_configuration();
    if (opt.sim) start_sim();
    // The order is the safety argument (docs/protocols.md): the robot checked, RTDE streaming
    // an explicit stop with this session's token, and only then the program, which obeys
    // nothing until it reads that token.
    check_robot();
    connect_rtde();
    connect_sensor();
    start_control();
    upload_program();
    loop->arm();
    start_learner();
    open_socket();
    // Wait for the first robot state and F/T sample through the control loop, then READY.
    const auto t0 = clock.now_ns();
    for (;;) {
      const Status s = loop->status();
      if (s.robot_seen && s.ft_seen) break;
      if (clock.now_ns() - t0 > 5 * common::kNsPerS) {
        throw IoError(std::string("no ") + (s.robot_seen ? "F/T samples" : "robot state") +
                      " reached the control loop within 5 s: check the " +
                      (s.robot_seen ? "sensor address and port" : "RTDE connection"));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    std::uint64_t usec = 0;
    if (sd_watchdog_enabled(0, &usec) > 0) watchdog_usec = usec;
    is_ready = true;
    sd_notifyf(0, "READY=1\nSTATUS=ready: %s, socket %s", opt.sim ? "simulated cell" : "robot",
               socket_path.c_str());
    spdlog::info("ready: command socket {}", socket_path);
  }

  // ---------------------------------------------------------- learner thread
  void learner_post(LearnerResult r) {
    {
      const std::lock_guard<std::mutex> l(lmu);
      lresults.push_back(std::move(r));
    }
    const std::uint64_t one = 1;
    (void)!::write(lresult_fd, &one, sizeof one);
  }

  /// Wait for an event of `job` of one of the kinds; false on shutdown or time-out.
  bool learner_wait(std::uint64_t job, std::initializer_list<EventKind> kinds, ControlEvent& out,
                    double timeout_s) {
    std::unique_lock<std::mutex> l(lmu);
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      for (auto it = levents.begin(); it != levents.end(); ++it) {
        if (it->job != job) continue;
        for (auto k : kinds) {
          if (it->kind == k) {
            out = *it;
            levents.erase(it);
            return true;
          }
        }
      }
      if (!learner_run.load()) return false;
      if (lcv.wait_until(l, until) == std::cv_status::timeout) return false;
    }
  }

  /// One motion for a learner job; throws with the reason when it is refused or faults.
  void learner_motion(std::uint64_t job, const ControlRequest& r, double timeout_s) {
    ControlRequest q = r;
    q.job = job;
    {
      const std::lock_guard<std::mutex> l(lmu);
      std::erase_if(levents, [&](const ControlEvent& e) { return e.job == job; });
    }
    if (!loop->submit_learner(q)) throw Error("the control loop's request queue is full");
    ControlEvent e;
    if (!learner_wait(job, {EventKind::kAccepted, EventKind::kRefused}, e, 5))
      throw Error("the control loop did not answer");
    if (e.kind == EventKind::kRefused) {
      throw Error(e.fault != Fault::kNone
                      ? "refused: fault " + std::string(common::fault_name(e.fault)) +
                            " is latched; clear it with reset"
                      : std::string("refused: the sequencer is busy"));
    }
    if (!learner_wait(job, {EventKind::kJobDone}, e, timeout_s))
      throw Error("the motion did not finish within " + std::to_string(timeout_s) + " s");
    if (e.fault != Fault::kNone)
      throw Error("fault " + std::string(common::fault_name(e.fault)) + ": " +
                  std::string(common::fault_description(e.fault)));
  }

  json run_trial(std::uint64_t job, double fz, double vs_cm_s, int samples,
                 knife::TrialFeatures* feat, const knife::FeatureSpec* spec) {
    ControlRequest r;
    r.kind = RequestKind::kTrialCut;
    r.fz_n = fz;
    r.vs_mps = vs_cm_s * 0.01;
    r.count = samples;
    learner_motion(job, r, 60);
    TrialRecord t;
    bool got = false;
    for (int i = 0; i < 200 && !got; ++i) {
      got = loop->poll_trial(t) && t.job == job;
      if (!got) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (!got) throw Error("the trial cut's samples did not arrive");
    if (t.fault != Fault::kNone || t.result.samples < samples)
      throw Error("the trial cut ended early (" + std::to_string(t.result.samples) + " samples)");
    const std::vector<double> fx(t.result.fx.begin(), t.result.fx.begin() + t.result.samples);
    const std::vector<double> fzv(t.result.fz.begin(), t.result.fz.begin() + t.result.samples);
    json j{{"fz_n", fz}, {"vs_cm_s", vs_cm_s}, {"samples", t.result.samples}};
    if (spec != nullptr && feat != nullptr) {
      *feat = knife::trial_features(fx, fzv, *spec);
      j["fx_mean_n"] = feat->fx_n;
      j["fz_mean_n"] = feat->fz_n;
    } else {
      knife::FeatureSpec s;
      s.trials = {{fz, vs_cm_s}};
      s.samples = samples;
      s.drop_first = std::min(50, samples / 4);
      s.drop_last = std::min(50, samples / 4);
      const auto f = knife::trial_features(fx, fzv, s);
      j["fx_mean_n"] = f.fx_n;
      j["fz_mean_n"] = f.fz_n;
    }
    return j;
  }

  LearnerResult do_select_knife(const LearnerJob& lj) {
    LearnerResult res;
    res.job = lj.job;
    if (!model) {
      res.code = errc::kUnavailable;
      res.message = "no knife model: " + model_error;
      return res;
    }
    const auto& spec = model->spec;
    std::vector<double> x;
    json trials = json::array();
    // Trial cuts are made with the fruit knife (paper): turn it down first if needed.
    bool switched_for_trials = false;
    if (std::string(knife_of(loop->status().q6_rad)) != "fruit") {
      ControlRequest r;
      r.kind = RequestKind::kSwitchKnife;
      learner_motion(lj.job, r, 60);
      switched_for_trials = true;
    }
    for (const auto& t : spec.trials) {
      knife::TrialFeatures f;
      trials.push_back(run_trial(lj.job, t.fz_n, t.vs_cm_s, spec.samples, &f, &spec));
      x.push_back(f.fx_n);
      x.push_back(f.fz_n);
    }
    // Classification here, on the learner thread (libsvm-free decision function).
    const auto pred = model->predict(x);
    const bool serrated = pred.y > 0;
    const Status st = loop->status();
    const std::string before = knife_of(st.q6_rad);
    const std::string want = serrated ? "serrated" : "fruit";
    bool switched = false;
    if (before != want) {
      ControlRequest r;
      r.kind = RequestKind::kSwitchKnife;
      learner_motion(lj.job, r, 60);
      switched = true;
    }
    res.ok = true;
    res.result = {{"trials", trials},
                  {"features", x},
                  {"decision", pred.decision},
                  {"margin", std::abs(pred.decision)},
                  {"knife", want},
                  {"switched", switched},
                  {"fruit_knife_turned_down_for_trials", switched_for_trials},
                  {"model", model->spec.to_string()}};
    if (!lj.req.dataset.empty()) {
      const std::string path = cfg.paths.model_dir + "/" + lj.req.dataset;
      int rep = 0;
      if (fs::exists(path)) {
        for (const auto& r : knife::Dataset::load(path).rows)
          if (r.food == lj.req.food) rep = std::max(rep, r.rep + 1);
      }
      std::vector<knife::TrialRow> rows;
      for (std::size_t i = 0; i < spec.trials.size(); ++i) {
        knife::TrialRow r;
        r.food = lj.req.food;
        r.label = lj.req.label;
        r.rep = rep;
        r.seed = 0;
        r.fz_n = spec.trials[i].fz_n;
        r.vs_cm_s = spec.trials[i].vs_cm_s;
        r.fx_mean_n = x[2 * i];
        r.fz_mean_n = x[2 * i + 1];
        rows.push_back(r);
      }
      fs::create_directories(cfg.paths.model_dir);
      knife::Dataset::append(path, rows);
      res.result["dataset"] = path;
      res.result["dataset_rep"] = rep;
    }
    return res;
  }

  LearnerResult do_trial_cut(const LearnerJob& lj) {
    LearnerResult res;
    res.job = lj.job;
    const double fz = lj.req.fz_n.value_or(-5.0);
    const double vs = lj.req.vs_cm_s.value_or(0.0);
    res.result = run_trial(lj.job, fz, vs, lj.req.samples, nullptr, nullptr);
    res.ok = true;
    return res;
  }

  LearnerResult do_recover(const LearnerJob& lj) {
    LearnerResult res;
    res.job = lj.job;
    json steps = json::array();
    const auto refuse = [&](const std::string& why) {
      res.code = errc::kRefused;
      res.message = "reset refused: " + why;
      return res;
    };
    // Judge the robot on state newer than the request (a person may have just cleared something).
    const auto hb0 = loop->heartbeat();
    for (int i = 0; i < 1000 && loop->heartbeat() < hb0 + 3; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const Status st = loop->status();
    if (!st.robot_connected || !rtde->connected()) {
      steps.push_back("RTDE reconnect (full initialisation)");
      io->pause([this] { return loop->heartbeat(); });
      try {
        rtde->reconnect();
      } catch (...) {
        io->resume();
        throw;
      }
      io->resume();
      for (int i = 0; i < 200 && !loop->status().robot_connected; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (st.fault == Fault::kSensorStale || st.fault == Fault::kSensorStatus) {
      // The stream may have been taken by another client or stopped: ask for it again and wait
      // for samples newer than the request.
      steps.push_back("F/T stream requested again");
      const auto n0 = loop->status().ft_samples;
      sensor->restart();
      for (int i = 0; i < 500 && loop->status().ft_samples < n0 + 20; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    // Each safety state has its own rule; a software reset never clears what a person at the
    // cell must clear.
    using common::SafetyState;
    const auto safety = [&] { return ur::safety_state_of(loop->status().safety_mode); };
    switch (safety()) {
      case SafetyState::kNormal:
        break;
      case SafetyState::kReduced:
        if (!cfg.safety.allow_reduced_mode)
          return refuse(
              "the robot is in reduced mode (a safety plane or input): bring it back to normal "
              "mode at the cell, or set safety.allow_reduced_mode = true");
        break;
      case SafetyState::kProtectiveStop: {
        // The controller's own rule: "always inspect cause of protective stop before
        // unlocking". Only a person at the cell may say so.
        const bool by_button = cfg.safety.protective_stop_ack == "digital_input";
        if (by_button) {
          const auto bit = std::uint64_t{1} << cfg.safety.protective_stop_ack_input;
          if ((loop->status().digital_in & bit) == 0) {
            return refuse(
                "a protective stop is unlocked only after a person inspected the cell: "
                "hold the acknowledge button (digital input " +
                std::to_string(cfg.safety.protective_stop_ack_input) + ") and reset again");
          }
          steps.push_back("protective stop acknowledged at the cell (digital input " +
                          std::to_string(cfg.safety.protective_stop_ack_input) + ")");
        } else {
          if (!lj.req.protective_stop || lj.uid != 0) {
            return refuse(
                "a protective stop is unlocked only after a person inspected the cell: as root, "
                "robocutctl reset --protective-stop (safety.protective_stop_ack = \"root\")");
          }
          steps.push_back("protective stop acknowledged by root (uid 0, pid " +
                          std::to_string(lj.pid) + ")");
        }
        ur::DashboardClient d(robot_host, dash_port);
        d.connect();
        ur::RecoveryOptions ro;
        ro.progress = [&](const std::string& s) {
          spdlog::info("recovery: {}", s);
          steps.push_back(s);
        };
        ro.resend_program = [this] { upload_program(); };
        common::MonotonicClock c;
        ur::recover_from_protective_stop(d, c, ro);
        // The robot reports NORMAL again before the reset is accepted.
        for (int i = 0; i < 400 && safety() == SafetyState::kProtectiveStop; ++i)
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        break;
      }
      case SafetyState::kSafeguardStop:
        return refuse(
            "the robot is in a safeguard stop: close or reset the safeguard (light "
            "curtain, door, enabling device) at the cell, then reset");
      case SafetyState::kEmergencyStop:
        return refuse(
            "an emergency stop is pressed: release it, then power the arm on and "
            "release the brakes at the teach pendant, then reset");
      case SafetyState::kFault:
        return refuse(
            "the robot reports a safety fault or violation: read the pendant's log, "
            "restart safety there, power on and release the brakes, then reset");
    }
    if (loop->status().robot_mode != ur::kRobotModeRunning) {
      return refuse("the robot is in mode " + std::to_string(loop->status().robot_mode) +
                    ", not RUNNING: power it on and release the brakes at the teach pendant");
    }
    if (!loop->status().program_running) {
      // Stopped by its input watchdog (the control loop stalled or the link dropped), from the
      // pendant, by a safety stop or an error: send it again and wait for it to report in.
      steps.push_back("control program sent again (it was not running)");
      spdlog::info("recovery: the control program is not running: sending it again");
      upload_program();
    }
    ControlRequest r;
    r.kind = RequestKind::kReset;
    r.job = lj.job;
    {
      const std::lock_guard<std::mutex> l(lmu);
      std::erase_if(levents, [&](const ControlEvent& e) { return e.job == lj.job; });
    }
    if (!loop->submit_learner(r)) throw Error("the control loop's request queue is full");
    ControlEvent e;
    if (!learner_wait(lj.job, {EventKind::kAccepted, EventKind::kRefused}, e, 5))
      throw Error("the control loop did not answer");
    if (e.kind == EventKind::kRefused) {
      res.code = errc::kRefused;
      res.message = "reset refused: the cause of the fault persists (" +
                    std::string(common::fault_name(loop->status().fault)) + ")";
      return res;
    }
    // The supervisor checks again on the next ticks: a cause that persists latches again.
    const auto hb = loop->heartbeat();
    for (int i = 0; i < 2000 && loop->heartbeat() < hb + 3; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const Status after = loop->status();
    if (after.phase == Phase::kFault) {
      res.code = errc::kRefused;
      res.message = "reset refused: the cause persists (" +
                    std::string(common::fault_name(after.fault)) + ": " +
                    std::string(common::fault_description(after.fault)) + ")";
      return res;
    }
    res.ok = true;
    res.result = {{"steps", steps}};
    return res;
  }

  void learner_main() {
    pthread_setname_np(pthread_self(), "rc-learner");
    (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)),
                        cfg.threads.learner_nice);
    while (learner_run.load()) {
      LearnerJob lj;
      {
        std::unique_lock<std::mutex> l(lmu);
        if (ljobs.empty()) {
          if (opt.learner_busy) {
            l.unlock();
            busy_work();
            continue;
          }
          lcv.wait_for(l, std::chrono::milliseconds(100));
          continue;
        }
        lj = ljobs.front();
        ljobs.pop_front();
      }
      learner_job = lj.job;
      LearnerResult r;
      try {
        switch (lj.kind) {
          case LearnerJob::kSelectKnife:
            r = do_select_knife(lj);
            break;
          case LearnerJob::kTrialCut:
            r = do_trial_cut(lj);
            break;
          case LearnerJob::kRecover:
            r = do_recover(lj);
            break;
        }
      } catch (const std::exception& e) {
        r.job = lj.job;
        r.ok = false;
        r.code = std::strstr(e.what(), "fault ") == e.what() ? errc::kFault : errc::kRefused;
        r.message = e.what();
      }
      learner_job = 0;
      learner_post(std::move(r));
    }
  }

  /// CPU-bound stand-in for PPO updates (benchmarks: jitter with the learner busy).
  void busy_work() {
    std::vector<double> a(64 * 64, 1.0001), b(64 * 64, 0.9999), c(64 * 64);
    for (int rep = 0; rep < 20; ++rep) {
      for (int i = 0; i < 64; ++i)
        for (int k = 0; k < 64; ++k) {
          const double aik = a[i * 64 + k];
          for (int j = 0; j < 64; ++j) c[i * 64 + j] += aik * b[k * 64 + j];
        }
      a.swap(c);
    }
    busy_iterations.fetch_add(1);
  }

  // ---------------------------------------------------------- command loop
  void send_line(Client& c, const std::string& line) {
    if (c.out.size() > 4 * 1024 * 1024) {
      if (!c.closing) spdlog::warn("client {} does not read its replies: dropped", c.id);
      c.closing = true;
      c.out.clear();
      return;
    }
    c.out += line;
    c.out += '\n';
  }

  Client* client_by_id(std::uint64_t id) {
    for (auto& [fd, c] : clients)
      if (c.id == id) return &c;
    return nullptr;
  }

  void reply_ok(Client& c, const std::string& id_json, Command cmd, const json& result) {
    json j{{"ok", true}, {"cmd", command_name(cmd)}, {"result", result}};
    if (!id_json.empty()) j["id"] = json::parse(id_json, nullptr, false);
    send_line(c, dump_line(j));
  }
  void reply_err(Client& c, const std::string& id_json, const std::string& code,
                 const std::string& msg) {
    ++request_errors;
    send_line(c, error_reply({code, msg, id_json}));
  }

  json status_json() {
    const Status s = loop->status();
    LoopStats ls;
    loop_stats.read(ls);
    json j{{"phase", common::phase_name(s.phase)},
           {"fault", common::fault_name(s.fault)},
           {"knife", knife_of(s.q6_rad)},
           {"slice", s.slice},
           {"slices_done", s.slices_done},
           {"episode", s.episode},
           {"force_n", {{"fx", s.fx_n}, {"fz", s.fz_n}}},
           {"tcp_m", {s.tcp_m[0], s.tcp_m[1], s.tcp_m[2]}},
           {"wrist3_rad", s.q6_rad},
           {"set_points", {{"fz_n", s.sp_fz_n}, {"vs_cm_s", s.sp_vs_mps * 100}}},
           {"limits", common::limit_names(s.limits)},
           {"robot",
            {{"connected", s.robot_connected},
             {"robot_mode", s.robot_mode},
             {"safety_mode", s.safety_mode},
             {"program_state", s.program_state},
             {"program_running", s.program_running},
             {"session_token", session_token},
             {"program_error", program_error.empty() ? json(nullptr) : json(program_error)},
             {"safety", safety_state_name(ur::safety_state_of(s.safety_mode))},
             {"age_ms", s.robot_age_ms},
             {"read_misses", s.robot_read_misses}}},
           {"sensor", {{"samples", s.ft_samples}, {"age_ms", s.sensor_age_ms}}},
           {"loop",
            {{"ticks", s.ticks},
             {"period_ms", cfg.control.period_ms},
             {"overruns", ls.overruns},
             {"wake_latency_us",
              {{"p50", ls.wake_p50_us}, {"p99", ls.wake_p99_us}, {"max", ls.wake_max_us}}},
             {"ft_to_command_us",
              {{"p50", ls.ft_to_cmd_p50_us},
               {"p99", ls.ft_to_cmd_p99_us},
               {"max", ls.ft_to_cmd_max_us},
               {"count", ls.ft_to_cmd_count}}},
             {"realtime", control_report.fifo},
             {"commands_sent", s.commands_sent},
             {"send_failures", s.send_failures}}},
           {"job", motion_job},
           {"recording", recording_path.empty() ? json(nullptr) : json(recording_path)},
           {"watchdog",
            {{"usec", watchdog_usec}, {"feeds", watchdog_feeds}, {"withheld", watchdog_withheld}}},
           {"clients", clients.size()},
           {"requests", requests},
           {"request_errors", request_errors},
           {"blackbox", last_blackbox.empty() ? json(nullptr) : json(last_blackbox)},
           {"learner", {{"job", learner_job.load()}, {"busy_iterations", busy_iterations.load()}}},
           {"mode", opt.sim ? "sim" : "live"}};
    if (simcell) {
      j["food"] = simcell->food;
      j["sim"] = {{"rtde_port", rtde_port},
                  {"dashboard_port", dash_port},
                  {"primary_port", primary_port},
                  {"netft_port", cfg.sensor.netft.port}};
    }
    const auto fs_ = sensor->stats();
    j["sensor"]["lost"] = fs_.lost;
    j["sensor"]["malformed"] = fs_.malformed;
    j["sensor"]["out_of_window"] = fs_.out_of_window;
    j["sensor"]["resyncs"] = fs_.resyncs;
    j["sensor"]["start_requests"] = fs_.start_requests;
    j["sensor"]["rate_hz"] = fs_.rate_hz;
    const auto rs = rtde->stats();
    j["robot"]["packages"] = rs.packages;
    j["robot"]["deadline_faults"] = rs.deadline_faults;
    return j;
  }

  std::uint64_t log_dir_bytes() {
    std::uint64_t total = 0;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(log_dir, ec)) {
      if (e.is_regular_file(ec) && e.path().extension() == ".csv") total += e.file_size(ec);
    }
    return total;
  }

  /// Log rotation: delete the oldest session logs (by modification time; never black boxes, never
  /// `keep`) until the directory holds at most 90 % of the cap. Every deletion is logged and told
  /// to subscribers.
  void rotate_logs(const std::string& keep) {
    if (!cfg.paths.log_rotate) return;
    const double target = 0.9 * cfg.paths.log_cap_mb * 1e6;
    auto used = static_cast<double>(log_dir_bytes());
    if (used <= target) return;
    std::vector<std::string> removed;
    struct Entry {
      fs::file_time_type t;
      std::string path;
      std::uint64_t bytes;
    };
    std::vector<Entry> logs;
    const std::string keep_name = keep.empty() ? "" : fs::path(keep).filename().string();
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(log_dir, ec)) {
      const std::string fname = e.path().filename().string();
      if (!e.is_regular_file(ec) || e.path().extension() != ".csv") continue;
      if (fname.rfind("blackbox-", 0) == 0 || fname == keep_name) continue;
      logs.push_back({e.last_write_time(ec), e.path().string(), e.file_size(ec)});
    }
    std::sort(logs.begin(), logs.end(), [](const Entry& a, const Entry& b) {
      return a.t != b.t ? a.t < b.t : a.path < b.path;
    });
    for (const auto& l : logs) {
      if (used <= target) break;
      if (!fs::remove(l.path, ec) || ec) {
        spdlog::error("log rotation: cannot delete {}: {}", l.path, ec.message());
        continue;
      }
      used -= static_cast<double>(l.bytes);
      removed.push_back(fs::path(l.path).filename().string());
      spdlog::warn("log rotation: deleted {} ({} kB) to stay under paths.log_cap_mb = {}", l.path,
                   l.bytes / 1000, cfg.paths.log_cap_mb);
    }
    if (!removed.empty()) broadcast({{"event", "logs_rotated"}, {"deleted", removed}}, 0);
  }

  /// Start recording; "" on success, else the error text.
  std::string record_begin(const std::string& name, const std::string& what, const json& policy,
                           const std::string& food_name = "") {
    if (!recording_path.empty()) return "";  // already recording (manual): rows go there
    const double cap = cfg.paths.log_cap_mb * 1e6;
    if (static_cast<double>(log_dir_bytes()) >= cap) rotate_logs("");
    const auto used = static_cast<double>(log_dir_bytes());
    if (used >= cap) {
      return "the log directory " + log_dir + " holds " + std::to_string(used / 1e6).substr(0, 8) +
             " MB, at the cap of " + std::to_string(cfg.paths.log_cap_mb) +
             " MB (paths.log_cap_mb)" +
             (cfg.paths.log_rotate ? std::string(" even after rotation (black boxes are never "
                                                 "deleted automatically)")
                                   : std::string(", log_rotate is off")) +
             ": archive or delete old logs, or raise the cap";
    }
    const std::string food =
        !food_name.empty() ? food_name : (simcell ? simcell->food : std::string("unknown"));
    const std::string file = name.empty() ? now_stamp() + "-" + what + "-" + food + "-j" +
                                                std::to_string(next_job - 1) + ".csv"
                                          : name;
    const std::string path = log_dir + "/" + file;
    log::Metadata m{{"food", food},
                    {"knife", knife_of(loop->status().q6_rad)},
                    {"policy", policy.dump()},
                    {"request", what},
                    {"control_rate_hz", std::to_string(1000.0 / cfg.control.period_ms)},
                    {"config_digest", common::config_digest(cfg)},
                    {"source", opt.sim ? "robocutd --sim (RTDE + Net F/T over loopback)"
                                       : "robocutd (robot " + robot_host + ")"}};
    if (policy.is_object() && policy.contains("slices"))
      m["slices"] = std::to_string(policy["slices"].get<int>());
    write_cell_geometry(cell, m);
    log::add_standard_metadata(m);
    try {
      recorder.start(path, m);
    } catch (const Error& e) {
      return e.what();
    }
    loop->attach_recorder(&recorder, clock.now_ns());
    recording_path = path;
    return "";
  }

  json record_end() {
    if (recording_path.empty()) return nullptr;
    loop->detach_recorder();
    // The control thread may be inside rt_push for the current tick: two ticks later it has
    // seen the detach. (No control thread running: nothing to wait for.)
    const auto hb = loop->heartbeat();
    for (int i = 0; i < 1000 && control_run.load() && loop->heartbeat() < hb + 2; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const auto st = recorder.stop();
    json j{{"path", recording_path},
           {"rows", st.rows_written},
           {"rows_dropped", st.rows_dropped},
           {"bytes", st.bytes}};
    if (st.failed) j["error"] = recorder.error();
    recording_path.clear();
    recording_manual = false;
    recording_job = 0;
    return j;
  }

  void broadcast(const json& ev, std::uint64_t job) {
    const std::string line = dump_line(ev);
    std::uint64_t waiter = 0;
    if (auto it = pending.find(job); it != pending.end() && it->second.wait)
      waiter = it->second.client;
    for (auto& [fd, c] : clients) {
      if (c.subscribed || (waiter != 0 && c.id == waiter)) send_line(c, line);
    }
  }

  void finish_job(std::uint64_t job, bool ok, const std::string& code, const std::string& msg,
                  json result) {
    auto it = pending.find(job);
    if (it == pending.end()) return;
    Pending p = std::move(it->second);
    pending.erase(it);
    if (motion_job == job) {
      motion_job = 0;
      motion_client = 0;
    }
    if (!p.recording.empty() && recording_job == job) result["log"] = record_end();
    if (!p.wait && p.accepted) return;  // replied at acceptance
    Client* c = client_by_id(p.client);
    if (c == nullptr) return;
    if (ok) {
      if (p.cmd == Command::kCut && !p.slices.empty()) result["slices"] = p.slices;
      reply_ok(*c, p.id_json, p.cmd, result);
    } else {
      reply_err(*c, p.id_json, code, msg);
    }
  }

  void dump_blackbox(Fault f) {
    const auto rows = loop->blackbox();
    if (rows.empty()) {
      loop->release_blackbox();
      return;
    }
    const std::string path =
        log_dir + "/blackbox-" + now_stamp() + "-" + std::string(common::fault_name(f)) + ".csv";
    try {
      log::Metadata m{{"food", simcell ? simcell->food : "unknown"},
                      {"knife", knife_of(loop->status().q6_rad)},
                      {"policy", "black box"},
                      {"fault", std::string(common::fault_name(f))},
                      {"source", "robocutd black box: the last seconds before the fault"}};
      log::add_standard_metadata(m);
      log::SessionLogWriter w(path, m);
      const double t_last = rows.back().t_s;
      for (auto r : rows) {
        r.t_s -= t_last;  // seconds before the last row (negative)
        w.write(r);
      }
      w.close();
      last_blackbox = path;
      ++blackbox_dumps;
      spdlog::warn("fault {}: black box ({} rows) written to {}", common::fault_name(f),
                   rows.size(), path);
    } catch (const Error& e) {
      spdlog::error("fault {}: the black box could not be written: {}", common::fault_name(f),
                    e.what());
    }
    loop->release_blackbox();
  }

  void on_control_event(const ControlEvent& e) {
    // Learner jobs: forward every event of theirs.
    {
      const std::lock_guard<std::mutex> l(lmu);
      if (e.job != 0 && e.job == learner_job.load()) {
        levents.push_back(e);
        lcv.notify_all();
      }
    }
    auto it = pending.find(e.job);
    json ev{{"event", ""}, {"job", e.job}};
    switch (e.kind) {
      case EventKind::kAccepted:
        if (it != pending.end() && !it->second.learner) {
          it->second.accepted = true;
          if (!it->second.wait) {
            if (Client* c = client_by_id(it->second.client)) {
              reply_ok(*c, it->second.id_json, it->second.cmd,
                       {{"job", e.job}, {"accepted", true}});
            }
          }
        }
        return;
      case EventKind::kRefused:
        if (it != pending.end() && !it->second.learner) {
          std::string msg =
              e.fault != Fault::kNone
                  ? "fault " + std::string(common::fault_name(e.fault)) +
                        " is latched: find the cause (status, black box), then send reset"
                  : std::string("not possible in phase ") + common::phase_name(e.phase).data();
          if (e.request == RequestKind::kReset)
            msg = "reset refused: no fault is latched, or its cause persists";
          it->second.accepted = false;
          it->second.wait = true;  // the refusal is the reply
          finish_job(e.job, false, errc::kRefused, msg, nullptr);
        }
        return;
      case EventKind::kPhase:
        ev["event"] = "phase";
        ev["phase"] = common::phase_name(e.phase);
        ev["slice"] = e.slice;
        break;
      case EventKind::kSliceFinished: {
        const auto& s = e.slice_stats;
        ev["event"] = "slice";
        ev["slice"] = e.slice - 1;
        ev["outcome"] = s.cut ? "cut" : "stuck";
        ev["time_s"] = s.time_s;
        ev["energy_j"] = s.energy_j;
        ev["peak_fz_n"] = s.peak_fz_n;
        ev["peak_fx_n"] = s.peak_fx_n;
        ev["episodes"] = s.episodes;
        if (it != pending.end()) {
          json sl = ev;
          sl.erase("event");
          sl.erase("job");
          it->second.slices.push_back(sl);
        }
        break;
      }
      case EventKind::kTrialFinished:
        ev["event"] = "trial";
        break;
      case EventKind::kFault:
        ev["event"] = "fault";
        ev["fault"] = common::fault_name(e.fault);
        ev["tick"] = e.tick;
        ev["description"] = common::fault_description(e.fault);
        ++fault_count;
        dump_blackbox(e.fault);
        ev["blackbox"] = last_blackbox;
        sd_notifyf(0, "STATUS=fault %s: robocutctl reset after fixing the cause",
                   common::fault_name(e.fault).data());
        break;
      case EventKind::kJobDone:
        ev["event"] = "done";
        ev["fault"] = common::fault_name(e.fault);
        broadcast(ev, e.job);
        if (it != pending.end() && !it->second.learner) {
          if (e.fault != Fault::kNone && e.request != RequestKind::kStop &&
              e.request != RequestKind::kReset) {
            finish_job(e.job, false, errc::kFault,
                       "fault " + std::string(common::fault_name(e.fault)) + ": " +
                           std::string(common::fault_description(e.fault)) +
                           "; the knife was stopped. Fix the cause, then robocutctl reset",
                       nullptr);
          } else {
            finish_job(e.job, true, "", "", status_json());
          }
        }
        return;
    }
    broadcast(ev, e.job);
  }

  void progress_events() {
    const common::TimeNs now = clock.now_ns();
    for (auto& [job, p] : pending) {
      if (!p.accepted && !p.learner) continue;
      if (now - p.last_progress < 250 * common::kNsPerMs) continue;
      p.last_progress = now;
      const Status s = loop->status();
      double depth = 0;
      if (s.phase == Phase::kCutting || s.phase == Phase::kTrialCut) {
        const double span = s.start_z_m - s.board_z_m;
        depth = span > 0 ? std::clamp((s.start_z_m - s.tcp_m[2]) / span, 0.0, 1.0) : 0;
      }
      json ev{{"event", "progress"},
              {"job", job},
              {"phase", common::phase_name(s.phase)},
              {"slice", s.slice},
              {"slices_done", s.slices_done},
              {"slices", p.slices_requested},
              {"depth", depth},
              {"fz_n", s.fz_n},
              {"fx_n", s.fx_n}};
      if (p.wait)
        if (Client* c = client_by_id(p.client)) send_line(*c, dump_line(ev));
    }
  }

  bool peer_may_move(int fd, Client& c) {
    ucred cr{};
    socklen_t len = sizeof cr;
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cr, &len) != 0) return false;
    c.uid = cr.uid;
    c.pid = cr.pid;
    if (cr.uid == 0 || cr.uid == ::geteuid()) return true;
    if (!group_found) return false;
    if (cr.gid == group_gid) return true;
    std::vector<char> buf(16384);
    passwd pw{};
    passwd* res = nullptr;
    if (getpwuid_r(cr.uid, &pw, buf.data(), buf.size(), &res) != 0 || res == nullptr) return false;
    int n = 64;
    std::vector<gid_t> groups(static_cast<std::size_t>(n));
    if (getgrouplist(pw.pw_name, pw.pw_gid, groups.data(), &n) < 0) {
      groups.resize(static_cast<std::size_t>(n));
      if (getgrouplist(pw.pw_name, pw.pw_gid, groups.data(), &n) < 0) return false;
    }
    for (int i = 0; i < n; ++i)
      if (groups[static_cast<std::size_t>(i)] == group_gid) return true;
    return false;
  }

  void accept_clients() {
    for (;;) {
      const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) return;
      Client c;
      c.fd = fd;
      c.id = next_client++;
      c.may_move = peer_may_move(fd, c);
      ++clients_total;
      if (clients.size() >= 256) {
        const std::string e =
            error_reply({errc::kBusy, "too many clients (256): close some connections", ""}) + "\n";
        (void)!::send(fd, e.data(), e.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
        ::close(fd);
        continue;
      }
      clients.emplace(fd, std::move(c));
    }
  }

  static Pending pending_for(const Client& c, const Request& q) {
    Pending p;
    p.client = c.id;
    p.id_json = q.id_json;
    p.cmd = q.cmd;
    p.wait = q.wait;
    return p;
  }

  void submit_motion(Client& c, const Request& q) {
    if (motion_job != 0) {
      reply_err(c, q.id_json, errc::kBusy,
                "job " + std::to_string(motion_job) + " (client " + std::to_string(motion_client) +
                    ") is moving the robot: wait for it, or send stop");
      return;
    }
    const Status st = loop->status();
    if (st.phase == Phase::kFault) {
      reply_err(c, q.id_json, errc::kRefused,
                "fault " + std::string(common::fault_name(st.fault)) +
                    " is latched: find the cause (robocutctl status), then robocutctl reset");
      return;
    }
    const std::uint64_t job = next_job++;
    Pending p = pending_for(c, q);
    p.slices_requested = q.cmd == Command::kCut ? q.slices : 0;
    json policy = nullptr;
    ControlRequest r;
    r.job = job;
    switch (q.cmd) {
      case Command::kHome:
        r.kind = RequestKind::kHome;
        break;
      case Command::kSwitchKnife:
        r.kind = RequestKind::kSwitchKnife;
        break;
      case Command::kCut: {
        r.kind = RequestKind::kCut;
        r.count = q.slices;
        // The paper's fixed policies: chop with the fruit knife, saw with the serrated knife.
        const auto fp = common::paper_fixed_policy(
            common::knife_down(st.q6_rad).value_or(common::Knife::kFruit));
        r.fz_n = q.fz_n.value_or(fp.fz_n);
        r.vs_mps = q.vs_cm_s.value_or(fp.vs_cm_s) * 0.01;
        policy = {{"policy", "fixed"},
                  {"fz_n", r.fz_n},
                  {"vs_cm_s", r.vs_mps * 100},
                  {"slices", q.slices}};
        break;
      }
      case Command::kTrialCut:
      case Command::kSelectKnife:
        p.learner = true;
        policy = q.cmd == Command::kTrialCut ? json{{"policy", "trial"},
                                                    {"fz_n", q.fz_n.value_or(-5.0)},
                                                    {"vs_cm_s", q.vs_cm_s.value_or(0.0)}}
                                             : json{{"policy", "trial cuts of the knife model"}};
        break;
      default:
        break;
    }
    if (q.cmd == Command::kSelectKnife && !model) {
      reply_err(c, q.id_json, errc::kUnavailable, "no knife model loaded: " + model_error);
      return;
    }
    if (q.record && (q.cmd == Command::kCut || p.learner)) {
      const std::string err = record_begin("", std::string(command_name(q.cmd)), policy, q.food);
      if (!err.empty()) {
        reply_err(c, q.id_json, errc::kIo, "cannot record the session: " + err);
        return;
      }
      if (recording_job == 0 && !recording_manual) {
        recording_job = job;
        p.recording = recording_path;
      }
    }
    motion_job = job;
    motion_client = c.id;
    pending.emplace(job, p);
    if (p.learner) {
      LearnerJob lj;
      lj.job = job;
      lj.req = q;
      lj.kind = q.cmd == Command::kTrialCut ? LearnerJob::kTrialCut : LearnerJob::kSelectKnife;
      {
        const std::lock_guard<std::mutex> l(lmu);
        ljobs.push_back(lj);
        learner_job = job;  // events of this job go to the learner from now on
      }
      lcv.notify_all();
      if (!q.wait) {
        pending[job].accepted = true;
        reply_ok(c, q.id_json, q.cmd, {{"job", job}, {"accepted", true}});
      }
      return;
    }
    if (!loop->submit(r)) {
      pending.erase(job);
      motion_job = 0;
      reply_err(c, q.id_json, errc::kBusy, "the control loop's request queue is full");
    }
  }

  void handle_request(Client& c, const std::string& line) {
    ++requests;
    auto pr = parse_request(line, cfg.control);
    if (!pr.request) {
      ++request_errors;
      send_line(c, error_reply(pr.error));
      return;
    }
    const Request& q = *pr.request;
    if (!is_read_only(q.cmd) && !c.may_move) {
      reply_err(c, q.id_json, errc::kPermission,
                std::string(command_name(q.cmd)) + " needs root or membership of group '" +
                    cfg.paths.command_group + "' (uid " + std::to_string(c.uid) +
                    " is neither); read-only requests: status, version, subscribe");
      return;
    }
    switch (q.cmd) {
      case Command::kStatus:
        reply_ok(c, q.id_json, q.cmd, status_json());
        return;
      case Command::kVersion:
        reply_ok(c, q.id_json, q.cmd,
                 {{"robocutd", robocut::version_string()},
                  {"api", 1},
                  {"controller",
                   {rtde->controller_version()[0], rtde->controller_version()[1],
                    rtde->controller_version()[2], rtde->controller_version()[3]}},
                  {"config", cfg.source},
                  {"config_digest", common::config_digest(cfg)}});
        return;
      case Command::kSubscribe:
        c.subscribed = true;
        reply_ok(c, q.id_json, q.cmd, {{"subscribed", true}});
        return;
      case Command::kStop: {
        // Immediate: straight to the control thread, whoever holds motion.
        ControlRequest r;
        r.kind = RequestKind::kStop;
        r.job = next_job++;
        if (!loop->submit(r)) {
          reply_err(c, q.id_json, errc::kInternal, "the control loop's request queue is full");
          return;
        }
        reply_ok(c, q.id_json, q.cmd, {{"stopping", true}});
        return;
      }
      case Command::kReset: {
        const Status st = loop->status();
        if (st.phase != Phase::kFault) {
          reply_err(
              c, q.id_json, errc::kRefused,
              "no fault is latched (phase " + std::string(common::phase_name(st.phase)) + ")");
          return;
        }
        if (motion_job != 0) {
          reply_err(c, q.id_json, errc::kBusy,
                    "a recovery is already running (job " + std::to_string(motion_job) + ")");
          return;
        }
        const std::uint64_t job = next_job++;
        Pending p = pending_for(c, q);
        p.wait = true;  // a reset always answers when the recovery is over
        p.learner = true;
        pending.emplace(job, p);
        motion_job = job;
        motion_client = c.id;
        LearnerJob lj;
        lj.job = job;
        lj.req = q;
        lj.uid = c.uid;
        lj.pid = c.pid;
        lj.kind = LearnerJob::kRecover;
        {
          const std::lock_guard<std::mutex> l(lmu);
          ljobs.push_back(lj);
          learner_job = job;
        }
        lcv.notify_all();
        return;
      }
      case Command::kRecordStart: {
        if (!recording_path.empty()) {
          reply_err(c, q.id_json, errc::kBusy, "already recording to " + recording_path);
          return;
        }
        const std::string err = record_begin(q.path, "manual", {{"policy", "manual recording"}});
        if (!err.empty()) {
          reply_err(c, q.id_json, errc::kIo, err);
          return;
        }
        recording_manual = true;
        reply_ok(c, q.id_json, q.cmd, {{"path", recording_path}});
        return;
      }
      case Command::kRecordStop:
        if (recording_path.empty() || !recording_manual) {
          reply_err(c, q.id_json, errc::kRefused, "no manual recording is running");
          return;
        }
        reply_ok(c, q.id_json, q.cmd, record_end());
        return;
      case Command::kLoadFood: {
        if (!simcell) {
          reply_err(c, q.id_json, errc::kUnavailable, "load_food exists only with robocutd --sim");
          return;
        }
        if (motion_job != 0 || loop->status().phase != Phase::kIdle) {
          if (loop->status().phase != Phase::kDone || motion_job != 0) {
            reply_err(c, q.id_json, errc::kBusy, "the cell is not idle");
            return;
          }
        }
        try {
          (void)simcell->foods.get(q.food);
        } catch (const Error& e) {
          reply_err(c, q.id_json, errc::kBadRequest, e.what());
          return;
        }
        const int before = simcell->robot.foods_loaded();
        simcell->robot.request_food(q.food, q.seed);
        for (int i = 0; i < 1000 && simcell->robot.foods_loaded() == before; ++i)
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
        simcell->food = q.food;
        const auto sc = sequencer_config();
        ControlRequest r;
        r.kind = RequestKind::kSetCell;
        r.job = next_job++;
        cell = sc;
        for (int i = 0; i < 3; ++i) r.start_edge_m[i] = sc.start_edge_m[i];
        r.board_z_m = sc.board_z_m;
        (void)loop->submit(r);
        reply_ok(c, q.id_json, q.cmd,
                 {{"food", q.food},
                  {"seed", q.seed},
                  {"start_edge_z_m", sc.start_edge_m[2]},
                  {"board_z_m", sc.board_z_m}});
        return;
      }
      case Command::kSimFault: {
        if (!simcell) {
          reply_err(c, q.id_json, errc::kUnavailable, "sim_fault exists only with robocutd --sim");
          return;
        }
        inject_sim_fault(*q.fault);
        reply_ok(c, q.id_json, q.cmd, {{"injected", sim_fault_name(*q.fault)}});
        return;
      }
      case Command::kShutdown:
        reply_ok(c, q.id_json, q.cmd, {{"shutting_down", true}});
        shutdown = true;
        return;
      default:
        submit_motion(c, q);
        return;
    }
  }

  void inject_sim_fault(SimFault f) {
    auto& robot = simcell->robot;
    using sim::SafetyEvent;
    switch (f) {
      case SimFault::kSensorSilent:
        simcell->netft.set_silent(true);
        break;
      case SimFault::kSensorResume:
        simcell->netft.set_silent(false);
        break;
      case SimFault::kRtdeDrop:
        simcell->rtde.drop_connections();
        break;
      case SimFault::kControlStall:
        control_stall = true;
        break;
      case SimFault::kControlResume:
        control_stall = false;
        break;
      case SimFault::kProtectiveStop:
        robot.inject_safety(SafetyEvent::kProtectiveStop);
        break;
      case SimFault::kSafeguardStop:
        robot.inject_safety(SafetyEvent::kSafeguardStop);
        break;
      case SimFault::kSafeguardReset:
        robot.clear_safety(SafetyEvent::kSafeguardStop);
        break;
      case SimFault::kReducedMode:
        robot.inject_safety(SafetyEvent::kReducedMode);
        break;
      case SimFault::kReducedModeEnd:
        robot.clear_safety(SafetyEvent::kReducedMode);
        break;
      case SimFault::kEmergencyStop:
        robot.inject_safety(SafetyEvent::kEmergencyStop);
        break;
      case SimFault::kEmergencyRelease:
        robot.clear_safety(SafetyEvent::kEmergencyStop);
        break;
      case SimFault::kSafetyFault:
        robot.inject_safety(SafetyEvent::kSafetyFault);
        break;
      case SimFault::kAckButton:
        robot.set_digital_input(cfg.safety.protective_stop_ack_input, true);
        break;
      case SimFault::kLocalControl:
        simcell->dash.set_local_control(true);
        break;
      case SimFault::kRemoteControl:
        simcell->dash.set_local_control(false);
        break;
      case SimFault::kPowerOn:
        robot.set_robot_mode(ur::kRobotModeRunning);
        break;
    }
  }

  /// Fairness: per wake-up a client gets one read of at most kReadChunk bytes, and at most
  /// kLinesPerWake of its requests are handled; a client with kMaxQueuedLines waiting is not
  /// read until they are (its socket buffer fills, and it blocks, not the others). Stops are
  /// taken out of every queue first.
  static constexpr std::size_t kReadChunk = 8192;
  static constexpr std::size_t kLinesPerWake = 16;
  static constexpr std::size_t kMaxQueuedLines = 64;

  void read_client(Client& c) {
    if (c.closing || c.lines.size() >= kMaxQueuedLines) return;
    char buf[kReadChunk];
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n == 0) {
      c.closing = true;
      c.out.clear();
      return;
    }
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
        c.closing = true;
        c.out.clear();
      }
      return;
    }
    for (ssize_t i = 0; i < n; ++i) {
      const char ch = buf[i];
      if (ch == '\n') {
        if (c.discarding) {
          c.discarding = false;
        } else {
          std::string line;
          line.swap(c.in);
          if (!line.empty() && line.back() == '\r') line.pop_back();
          if (!line.empty()) c.lines.push_back({std::move(line), false});
        }
        continue;
      }
      if (c.discarding) continue;
      c.in.push_back(ch);
      if (c.in.size() > kMaxRequestBytes) {
        c.in.clear();
        c.discarding = true;
        c.lines.push_back({"", true});  // answered in its turn
      }
    }
  }

  /// One request, whatever it contains: an exception is an error reply, never the end of the
  /// command loop.
  void handle_line(Client& c, const Client::Line& line) {
    if (line.too_long) {
      ++requests;
      reply_err(c, "", errc::kTooLong,
                "request longer than " + std::to_string(kMaxRequestBytes) +
                    " bytes: discarded up to the next newline");
      return;
    }
    try {
      handle_request(c, line.text);
    } catch (const std::exception& e) {
      spdlog::error("request from client {} failed: {}", c.id, printable(e.what(), 300));
      reply_err(c, "", errc::kInternal, std::string("the request failed: ") + printable(e.what()));
    }
  }

  /// Stops first, wherever they wait; then each client's queue in turn, a bounded number each.
  void handle_queued() {
    for (auto& [fd, c] : clients) {
      if (c.closing) continue;
      for (auto it = c.lines.begin(); it != c.lines.end();) {
        if (!it->too_long && it->text.find("\"stop\"") != std::string::npos &&
            is_stop_request(it->text)) {
          const Client::Line line = std::move(*it);
          it = c.lines.erase(it);
          handle_line(c, line);
        } else {
          ++it;
        }
      }
    }
    for (auto& [fd, c] : clients) {
      for (std::size_t k = 0; k < kLinesPerWake && !c.lines.empty() && !c.closing; ++k) {
        const Client::Line line = std::move(c.lines.front());
        c.lines.pop_front();
        handle_line(c, line);
      }
      if (c.closing) c.lines.clear();  // a client being dropped is not served
    }
  }

  [[nodiscard]] bool requests_waiting() const {
    for (const auto& [fd, c] : clients)
      if (!c.lines.empty() && !c.closing) return true;
    return false;
  }

  void flush_client(Client& c) {
    while (!c.out.empty()) {
      const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n <= 0) {
        if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
          c.closing = true;
          c.out.clear();
        }
        return;
      }
      c.out.erase(0, static_cast<std::size_t>(n));
    }
  }

  void feed_watchdog() {
    if (watchdog_usec == 0) return;
    const common::TimeNs now = clock.now_ns();
    if (now - last_watchdog < static_cast<common::TimeNs>(watchdog_usec) * 1000 / 3) return;
    const std::uint64_t hb = loop->heartbeat();
    last_watchdog = now;
    if (hb == last_heartbeat) {
      // The control loop is stuck: let systemd notice (WatchdogSec, then it kills and restarts
      // the daemon; the robot program's input watchdog has stopped the arm by then).
      if (watchdog_withheld++ == 0 || watchdog_withheld % 10 == 0)
        spdlog::error("control loop heartbeat stands still at tick {}: systemd watchdog not fed",
                      hb);
      return;
    }
    last_heartbeat = hb;
    ++watchdog_feeds;
    sd_notify(0, "WATCHDOG=1");
  }

  int run() {
    std::vector<pollfd> pfds;
    while (!shutdown.load()) {
      pfds.clear();
      pfds.push_back({listen_fd, POLLIN, 0});
      pfds.push_back({lresult_fd, POLLIN, 0});
      for (auto& [fd, c] : clients)
        pfds.push_back({fd, static_cast<short>(POLLIN | (c.out.empty() ? 0 : POLLOUT)), 0});
      (void)::poll(pfds.data(), pfds.size(), requests_waiting() ? 0 : 10);
      if (pfds[0].revents & POLLIN) accept_clients();
      for (std::size_t i = 2; i < pfds.size(); ++i) {
        auto it = clients.find(pfds[i].fd);
        if (it == clients.end()) continue;
        if (pfds[i].revents & (POLLIN | POLLHUP | POLLERR)) read_client(it->second);
      }
      handle_queued();
      // Control events.
      ControlEvent e;
      while (loop->poll_event(e)) on_control_event(e);
      // Learner results.
      std::uint64_t cnt = 0;
      (void)!::read(lresult_fd, &cnt, sizeof cnt);
      std::deque<LearnerResult> res;
      {
        const std::lock_guard<std::mutex> l(lmu);
        res.swap(lresults);
      }
      for (auto& r : res) finish_job(r.job, r.ok, r.code, r.message, r.result);
      progress_events();
      poll_controller_messages();
      // Recording over the cap: stop it, say so.
      if (!recording_path.empty()) {
        const auto st = recorder.stats();
        const double cap = cfg.paths.log_cap_mb * 1e6;
        bool over = static_cast<double>(log_dir_bytes()) > cap;
        if (over && !st.failed) {
          rotate_logs(recording_path);
          over = static_cast<double>(log_dir_bytes()) > cap;
        }
        if (st.failed || over) {
          const json info = record_end();
          spdlog::error("recording stopped: {}", info.dump());
          broadcast({{"event", "recording_stopped"},
                     {"reason", st.failed ? "write failed" : "log cap reached"},
                     {"log", info}},
                    0);  // job 0: subscribers only
        }
      }
      for (auto& [fd, c] : clients) flush_client(c);
      for (auto it = clients.begin(); it != clients.end();) {
        if (it->second.closing && it->second.out.empty()) {
          ::close(it->first);
          it = clients.erase(it);
        } else {
          ++it;
        }
      }
      feed_watchdog();
    }
    return 0;
  }

  void stop_all() {
    if (stopped) return;  // run() and the destructor both call it
    stopped = true;
    if (is_ready.load()) sd_notify(0, "STOPPING=1");
    if (loop && control_run.load()) {
      // Safe stop first: the operator stop latches, the knife stops, then the loop ends (its
      // guard sends one more stop).
      ControlRequest r;
      r.kind = RequestKind::kStop;
      (void)loop->submit(r);
      const auto hb = loop->heartbeat();
      for (int i = 0; i < 500 && loop->heartbeat() < hb + 3; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    if (!recording_path.empty()) (void)record_end();
    learner_run = false;
    lcv.notify_all();
    if (learner_th.joinable()) learner_th.join();
    control_run = false;
    if (control_th.joinable()) control_th.join();
    for (auto& [fd, c] : clients) {
      flush_client(c);
      ::close(fd);
    }
    clients.clear();
    if (listen_fd >= 0) {
      ::close(listen_fd);
      if (socket_bound) ::unlink(socket_path.c_str());
      socket_bound = false;
      listen_fd = -1;
    }
    if (sensor) sensor->stop();
    if (rtde) rtde->disconnect();
    if (primary) primary->disconnect();
    if (simcell) {
      simcell->dash.stop();
      simcell->netft.stop();
      simcell->rtde.stop();
    }
    if (lresult_fd >= 0) {
      ::close(lresult_fd);
      lresult_fd = -1;
    }
  }
};

void check_configured_files(const common::Config& cfg) {
  std::vector<std::string> errs;
  const auto check = [&](const char* key, const std::string& value,
                         const std::function<void(const std::string&)>& load) {
    const std::string path = common::config_relative(cfg, value);
    try {
      load(path);
    } catch (const Error& e) {
      errs.push_back(std::string(key) + " = \"" + value + "\" (" + path + "): " + e.what());
    }
  };
  check("robot.control_script", cfg.robot.control_script, [](const std::string& p) {
    if (!fs::is_regular_file(p)) throw IoError("not a readable regular file");
    (void)ur::prepare_control_program(common::read_file(p), p, 1, 2.0);
  });
  check("paths.knife_model", cfg.paths.knife_model,
        [](const std::string& p) { (void)knife::KnifeModel::load(p); });
  if (!cfg.sensor.gravity_file.empty()) {
    check("sensor.gravity_file", cfg.sensor.gravity_file,
          [](const std::string& p) { (void)ft::GravityModel::load(p); });
  }
  if (errs.empty()) return;
  std::string msg = cfg.source + ": " + std::to_string(errs.size()) + " configured file" +
                    (errs.size() == 1 ? "" : "s") + " cannot be used:";
  for (const auto& e : errs) msg += "\n  " + e;
  throw ConfigError(msg);
}

Daemon::Daemon(DaemonOptions opt) : impl_(std::make_unique<Impl>(std::move(opt))) {}
Daemon::~Daemon() { impl_->stop_all(); }

void Daemon::start() {
  try {
    impl_->start();
  } catch (...) {
    impl_->stop_all();
    throw;
  }
}

int Daemon::run() {
  int rc = 0;
  try {
    rc = impl_->run();
  } catch (const std::exception& e) {
    spdlog::critical("command loop failed: {}; stopping safely", e.what());
    rc = 1;
  }
  impl_->stop_all();
  return rc;
}

void Daemon::request_shutdown() noexcept { impl_->shutdown.store(true); }
bool Daemon::ready() const noexcept { return impl_->is_ready.load(); }
std::string Daemon::socket_path() const { return impl_->socket_path; }

}  // namespace robocut::daemon
