// robocutd's start-up, command loop and tear-down (the rooms are described in daemon_impl.hpp).
#include "robocut/daemon/daemon.hpp"

#include <grp.h>
#include <sys/un.h>
#include <systemd/sd-daemon.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <vector>

#include "daemon_impl.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/ft/file_player.hpp"
#include "robocut/ft/gravity.hpp"
#include "robocut/ft/netft_http.hpp"
#include "robocut/ft/source_factory.hpp"
#include "robocut/learn/model_file.hpp"
#include "robocut/rt/rt_thread.hpp"
#include "robocut/ur/command_map.hpp"

namespace robocut::daemon {

namespace fs = std::filesystem;

void Daemon::Impl::load_configuration() {
  cfg = common::load_config(opt.config_path);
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
  recordings = std::make_unique<Recordings>(cfg, log_dir, [this](const json& ev) {
    broadcast(ev, 0);  // job 0: subscribers only
  });
}

void Daemon::Impl::start_sim() {
  SimChildOptions so;
  so.exe = opt.sim_exe;
  so.food = opt.food;
  so.seed = opt.seed;
  so.config_file = opt.config_path;
  const std::string config_dir = fs::path(opt.config_path).parent_path().string();
  const std::string dir = config_dir.empty() ? "." : config_dir;
  so.foods_file = opt.foods_file.empty() ? dir + "/foods.toml" : opt.foods_file;
  so.knives_file = opt.knives_file.empty() ? dir + "/knives.toml" : opt.knives_file;
  so.netft_rate_hz = cfg.sensor.netft.rate_hz;
  so.sensor_mount_rpy_deg = opt.sim_sensor_mount_rpy_deg.value_or(cfg.sensor.mount_rpy_deg);
  sim = std::make_unique<SimChild>(so);
  if (cfg.sensor.transport == "file") {
    // A recorded F/T file replaces the simulated sensor: the arm moves in the simulated cell,
    // the forces come from the file.
    spdlog::info(
        "simulated cell: {} in the vise; RTDE :{}, dashboard :{}, primary :{}; F/T from "
        "the file {}",
        sim->food(), sim->rtde_port(), sim->dashboard_port(), sim->primary_port(),
        cfg.sensor.file.path);
    return;
  }
  cfg.sensor.transport = "netft_udp";
  cfg.sensor.netft.host = "127.0.0.1";
  cfg.sensor.netft.port = sim->netft_port();
  cfg.sensor.netft.counts_per_force = 1e6;
  cfg.sensor.netft.counts_per_torque = 1e6;
  cfg.sensor.netft.mode = "realtime";
  cfg.sensor.netft.http_port = sim->cell().value("netft_http_port", 0);
  spdlog::info("simulated cell: {} in the vise; RTDE :{}, dashboard :{}, primary :{}, Net F/T :{}",
               sim->food(), sim->rtde_port(), sim->dashboard_port(), sim->primary_port(),
               sim->netft_port());
}

control::SequencerConfig Daemon::Impl::sequencer_config() const {
  auto sc = control::SequencerConfig::from_config(cfg);
  if (sim) sim->apply_geometry(sc);
  return sc;
}

void Daemon::Impl::read_device_calibration() {
  auto& n = cfg.sensor.netft;
  if (cfg.sensor.transport != "netft_udp") return;
  calibration_source = "config";
  if (n.calibration != "device") return;
  try {
    // Three tries of 1 s: the sensor's web server answers in milliseconds, but one lost answer
    // (a loaded host at start-up, a sensor still booting) must not cost its calibration.
    static constexpr int kAttempts = 3;
    const auto d = ft::read_netft_config(
        n.host, n.http_port, 1000, kAttempts, [](int attempt, const std::string& why) {
          spdlog::warn("F/T sensor calibration: attempt {} of {} failed ({}); trying again",
                       attempt, kAttempts, why);
        });
    spdlog::info(
        "F/T sensor {}: {} counts per {}, {} per {} (netftapi2.xml: {:.6g} counts/N, {:.6g} "
        "counts/N m; robocut.toml says {:.6g} and {:.6g}){}",
        d.product.empty() ? n.host : d.product, d.cpf, d.force_unit, d.cpt, d.torque_unit,
        d.counts_per_n(), d.counts_per_nm(), n.counts_per_force, n.counts_per_torque,
        d.rdt_rate_hz > 0 ? fmt::format(", RDT rate {} Hz", d.rdt_rate_hz) : std::string());
    n.counts_per_force = d.counts_per_n();
    n.counts_per_torque = d.counts_per_nm();
    calibration_source = "device";
  } catch (const Error& e) {
    calibration_error = e.what();
    spdlog::warn(
        "F/T sensor calibration not read from the sensor ({}): using robocut.toml's "
        "counts_per_force = {} and counts_per_torque = {}",
        e.what(), n.counts_per_force, n.counts_per_torque);
  }
}

void Daemon::Impl::connect_sensor() {
  read_device_calibration();
  rt::RtThreadSpec t;
  t.name = "rc-ft";
  t.priority = cfg.threads.sensor.priority;
  t.cpu = cfg.threads.sensor.cpu;
  t.stack_prefault_bytes = 64 * 1024;
  t.lock_memory = false;  // the control thread locks the process's memory
  t.policy = rt::parse_rt_policy(cfg.threads.rt_policy);
  // Net F/T or CAN; a gravity model compensates at the orientation the control loop publishes
  // (nothing is compensated, and no tare taken, before it has published one).
  common::SensorConfig sc = cfg.sensor;
  if (sc.transport == "file") sc.file.path = common::config_relative(cfg, sc.file.path);
  if (!sc.gravity_file.empty()) sc.gravity_file = common::config_relative(cfg, sc.gravity_file);
  sensor = ft::make_wrench_source(sc, &t, &sensor_orientation);
  sensor->start();
  // The filter is designed at the rate the sensor really streams at: measure it first, over a
  // whole second (the second estimate; the first covers 0.25 s, which a burst at the start of
  // the stream or a scheduling hiccup on a loaded machine moves by more than 10 %).
  // (A recorded file: the rate of its stamps.)
  const double want = cfg.sensor.transport == "can"    ? cfg.sensor.can.rate_hz
                      : cfg.sensor.transport == "file" ? sensor->rate_hz()
                                                       : cfg.sensor.netft.rate_hz;
  // The second estimate of one stream (a stream requested again after a silence starts its
  // count anew, FtStats::rate_estimates), decided and read from one snapshot. It needs 1.25 s of
  // stream without a silence; 10 s allow for a few (a simulated sensor on a loaded 2-core
  // machine was silent twice in 4 s while two daemons started).
  const auto t0 = clock.now_ns();
  ft::FtStats rated = sensor->stats();
  const std::uint64_t asked0 = rated.start_requests;
  for (; rated.rate_estimates < 2 || rated.rate_hz <= 0; rated = sensor->stats()) {
    if (clock.now_ns() - t0 > 10 * common::kNsPerS) {
      const std::uint64_t asked = rated.start_requests - asked0;
      throw IoError(fmt::format(
          "the F/T sensor ({}) started but no sample rate could be measured within 10 s (1.25 s "
          "of stream without a silence is needed; {}): it streams nothing, or intermittently "
          "(check the sensor, its cable and the network)",
          cfg.sensor.transport,
          asked > 0 ? fmt::format("the stream went silent and was requested again {} times", asked)
                    : std::string("no silence was seen")));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const double got = rated.rate_hz;
  if (std::abs(got - want) > cfg.sensor.rate_tolerance * want) {
    throw ConfigError(fmt::format(
        "the F/T sensor streams at {:.0f} Hz, the configuration says {:.0f} Hz (sensor.{}.rate_hz; "
        "more than sensor.rate_tolerance = {:.0f} % apart): set the rate on the sensor's web page "
        "or in robocut.toml so that they agree; the filter and the staleness checks depend on it",
        got, want,
        cfg.sensor.transport == "can"    ? "can"
        : cfg.sensor.transport == "file" ? "file (the recording's own stamps)"
                                         : "netft",
        cfg.sensor.rate_tolerance * 100));
  }
  const auto st = sensor->stats();
  spdlog::info("F/T sensor streaming ({}, {:.0f} Hz measured, {:.0f} Hz configured{})",
               cfg.sensor.transport, got, want,
               st.receive_buffer_bytes > 0
                   ? fmt::format(", receive buffer {} kB", st.receive_buffer_bytes / 1024)
                   : std::string());
  if (cfg.sensor.transport == "netft_udp" && st.receive_buffer_bytes > 0 &&
      st.receive_buffer_bytes < 1024 * 1024) {
    spdlog::warn(
        "the Net F/T receive buffer is {} kB, not the 4 MB asked for (no CAP_NET_ADMIN, and "
        "net.core.rmem_max is lower): a scheduling hiccup of about {:.0f} ms can lose samples "
        "(the kernel charges ~1 kB per datagram); install 60-robocut.conf into /etc/sysctl.d "
        "or raise net.core.rmem_max (docs/operations.md)",
        st.receive_buffer_bytes / 1024, st.receive_buffer_bytes / 1024.0 / got * 1000.0);
  }
}

void Daemon::Impl::check_static_load_and_tare() {
  // With a gravity model, before the tare: the compensated static reading must be near zero and
  // the load must hang along gravity, or the mount, the tool offset or the file is wrong.
  if (!cfg.sensor.gravity_file.empty()) {
    const auto g = ft::GravityModel::load(common::config_relative(cfg, cfg.sensor.gravity_file));
    common::Vec3 raw = common::Vec3::Zero(), comp = common::Vec3::Zero();
    int n = 0;
    std::uint32_t last_seq = 0;
    const auto t0 = clock.now_ns();
    while (n < 50) {
      if (clock.now_ns() - t0 > 3 * common::kNsPerS)
        throw IoError("no compensated F/T samples within 3 s of the first robot state");
      ft::FtSample s;
      if (sensor->rt_latest(s) && s.sequence != last_seq && sensor_orientation.version() > 0) {
        last_seq = s.sequence;
        raw += s.raw_wrench().force_n;
        comp += s.wrench().force_n;
        ++n;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    raw /= n;
    comp /= n;
    ft::Rotation r;
    (void)sensor_orientation.read(r);
    const common::Vec3 load = r.matrix() * (raw - g.force_bias_n);
    const double mg = g.mass_kg * 9.80665;
    const double angle_deg =
        load.norm() > 1e-9 ? std::acos(std::clamp(-load.z() / load.norm(), -1.0, 1.0)) * 180 / M_PI
                           : 0.0;
    spdlog::info(
        "F/T static check: compensated {:.2f} N (limit {:.1f} N), load {:.2f} N at {:.1f} deg "
        "from the vertical (model: {:.2f} N)",
        comp.norm(), cfg.sensor.static_check_n, load.norm(), angle_deg, mg);
    if (comp.norm() > cfg.sensor.static_check_n || (mg > 1.0 && angle_deg > 25.0)) {
      throw ConfigError(fmt::format(
          "F/T static check failed: at rest the compensated force is {:.2f} N (allowed {:.1f} N, "
          "sensor.static_check_n) and the load hangs {:.0f} deg from the vertical: the gravity "
          "file ({}) does not fit this tool, or sensor.mount_rpy_deg or the controller's TCP "
          "offset is wrong (docs/protocols.md, frames); re-run robocut-ft-calib or fix the mount",
          comp.norm(), cfg.sensor.static_check_n, angle_deg, cfg.sensor.gravity_file));
    }
  }
  // The zero is taken before READY: a client's first status (or cut) must not see the load the
  // tare is about to remove. Then as many samples again for the filter to settle on the new zero.
  const std::uint64_t tares = sensor->stats().tares;
  sensor->tare(cfg.sensor.tare_samples);
  const auto t0 = clock.now_ns();
  while (sensor->stats().tares == tares) {
    if (clock.now_ns() - t0 > 3 * common::kNsPerS) {
      throw IoError(fmt::format(
          "the start-up tare of {} F/T samples did not complete within 3 s ({} samples withheld "
          "for want of an orientation): is the robot state reaching the control loop?",
          cfg.sensor.tare_samples, sensor->stats().unoriented));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const std::uint64_t settled = loop->status().ft_samples + 2 * cfg.sensor.tare_samples;
  while (loop->status().ft_samples < settled && clock.now_ns() - t0 < 3 * common::kNsPerS)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
}

/// The control tick's timing: the period, and its phase lock to the F/T stream where the stream
/// has one sample period to lock to (threads.sensor_phase_us; issue 16, item 11).
ControlTiming Daemon::Impl::control_timing() const {
  ControlTiming t;
  t.period_ns = static_cast<common::TimeNs>(cfg.control.period_ms * 1e6);
  if (cfg.threads.sensor_phase_us < 0) return t;
  const auto off = [&](const std::string& why) {
    spdlog::warn("threads.sensor_phase_us = {}: the control tick runs on a free-running timer: {}",
                 cfg.threads.sensor_phase_us, why);
    return t;
  };
  if (cfg.sensor.transport == "file") return off("a recorded sensor has no live stream to lock to");
  if (cfg.sensor.transport == "netft_udp" && cfg.sensor.netft.mode == "buffered")
    return off("in buffered RDT mode samples arrive in bursts, not one per sample period");
  double rate = sensor->stats().rate_hz;  // measured at start-up, within sensor.rate_tolerance
  if (!(rate > 0)) rate = cfg.sensor.stream_rate_hz();
  const double per_tick = cfg.control.period_ms * 1e-3 * rate;
  if (std::abs(per_tick - std::round(per_tick)) > 0.02 * per_tick || std::round(per_tick) < 1) {
    char why[128];
    std::snprintf(why, sizeof why,
                  "control.period_ms = %g is not a whole number of sample periods at %.1f Hz",
                  cfg.control.period_ms, rate);
    return off(why);
  }
  t.phase_lock = true;
  t.lock.stream_period_ns = static_cast<common::TimeNs>(1e9 / rate);
  t.lock.offset_ns = static_cast<common::TimeNs>(cfg.threads.sensor_phase_us) * 1000;
  // At most 2 % of a control period, a quarter sample period, per tick.
  t.lock.max_step_ns = std::min(t.lock.stream_period_ns / 4, t.period_ns / 50);
  t.lock.lock_window_ns = std::max<common::TimeNs>(t.lock.stream_period_ns / 8, 50'000);
  spdlog::info("control tick phase-locked to the F/T stream: {} us after a sample ({:.1f} Hz)",
               cfg.threads.sensor_phase_us, rate);
  return t;
}

void Daemon::Impl::start_control() {
  io = std::make_unique<LiveIo>(robot->rtde(), *sensor, &sensor_orientation,
                                cfg.control.stop_decel_mps2,
                                control::SensorMount::from_config(cfg.sensor));
  cell = sequencer_config();
  loop = std::make_unique<ControlLoop>(cfg, cell, *io, sensor->stats().rate_hz);
  if (cfg.threads.cpu_dma_latency_us >= 0) {
    latency_hold = std::make_unique<rt::CpuLatencyHold>(cfg.threads.cpu_dma_latency_us);
    if (!latency_hold->held()) {
      spdlog::warn(
          "threads.cpu_dma_latency_us = {}: not held ({}); idle cores may wake late (root or "
          "write access to the device is needed; -1 turns this off)",
          cfg.threads.cpu_dma_latency_us, latency_hold->error());
    }
  }
  rt::RtThreadSpec spec;
  spec.name = "rc-control";
  spec.priority = cfg.threads.control.priority;
  spec.cpu = cfg.threads.control.cpu;
  spec.policy = rt::parse_rt_policy(cfg.threads.rt_policy);
  control.start(*loop, spec, control_timing());
  if (!control.setup().warnings.empty()) {
    spdlog::warn(
        "control thread runs without full real-time set-up (threads.rt_policy = "
        "best_effort):\n{}",
        control.setup().warnings);
  }
}

void Daemon::Impl::start() {
  load_configuration();
  if (opt.sim) start_sim();
  robot = std::make_unique<RobotLink>(
      cfg, sim ? RobotEndpoints{"127.0.0.1", sim->rtde_port(), sim->dashboard_port(),
                                sim->primary_port()}
               : RobotEndpoints::from_config(cfg));
  // The order is the safety argument (docs/protocols.md): the robot checked, RTDE streaming an
  // explicit stop with this session's token, and only then the program, which obeys nothing
  // until it reads that token.
  robot->check_robot();
  robot->connect_rtde();
  connect_sensor();
  start_control();
  robot->upload_program();
  loop->arm();
  check_static_load_and_tare();
  learner = std::make_unique<Learner>(
      Learner::Context{cfg, *loop, *io, *robot, *sensor, model.get(), opt.learner_busy});
  learner->start();
  server.open(socket_path, group_found, group_gid, cfg.paths.command_group);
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
  if (cfg.telemetry.enabled) {
    telemetry = std::make_unique<Telemetry>(cfg.telemetry, *loop);
    telemetry->start();
    spdlog::info("telemetry: the status as JSON over UDP to {} at {:.0f} Hz", telemetry->target(),
                 cfg.telemetry.rate_hz);
  }
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_usec = usec;
  is_ready = true;
  sd_notifyf(0, "READY=1\nSTATUS=ready: %s, socket %s", opt.sim ? "simulated cell" : "robot",
             socket_path.c_str());
  spdlog::info("ready: command socket {}", socket_path);
}

void Daemon::Impl::feed_watchdog() {
  if (watchdog_usec == 0) return;
  const common::TimeNs now = clock.now_ns();
  if (now - last_watchdog < static_cast<common::TimeNs>(watchdog_usec) * 1000 / 3) return;
  const std::uint64_t hb = loop->heartbeat();
  last_watchdog = now;
  if (hb == last_heartbeat) {
    // The control loop is stuck: let systemd notice (WatchdogSec, then it kills and restarts the
    // daemon; the robot program's input watchdog has stopped the arm by then).
    if (watchdog_withheld++ == 0 || watchdog_withheld % 10 == 0)
      spdlog::error("control loop heartbeat stands still at tick {}: systemd watchdog not fed", hb);
    return;
  }
  last_heartbeat = hb;
  ++watchdog_feeds;
  sd_notify(0, "WATCHDOG=1");
}

int Daemon::Impl::run() {
  const auto handler = [this](Client& c, const std::string& line) { handle_request(c, line); };
  const auto refuse = [this](Client& c, const std::string& code, const std::string& msg) {
    if (code == errc::kTooLong) ++requests;  // never reached handle_request
    reply_err(c, "", code, msg);
  };
  while (!shutdown.load()) {
    (void)server.wait(10, learner->result_fd());
    server.handle_queued(handler, refuse);
    ControlEvent e;
    while (loop->poll_event(e)) on_control_event(e);
    for (auto& r : learner->take_results()) finish_job(r.job, r.ok, r.code, r.message, r.result);
    for (auto& ev : learner->take_policy_events()) broadcast(ev, ev.value("job", 0ULL));
    progress_events();
    robot->poll_messages([this](const std::string& text) {
      broadcast({{"event", "controller"}, {"level", "error"}, {"text", text}}, 0);
    });
    recordings->check(*loop, control.running());
    server.flush();
    feed_watchdog();
  }
  return 0;
}

void Daemon::Impl::stop_all() {
  if (stopped) return;  // run() and the destructor both call it
  stopped = true;
  if (is_ready.load()) sd_notify(0, "STOPPING=1");
  if (telemetry) telemetry->stop();
  if (loop && control.running()) {
    // Safe stop first: the operator stop latches, the knife stops, then the loop ends (its guard
    // sends one more stop).
    ControlRequest r;
    r.kind = RequestKind::kStop;
    control.release();  // a held thread ticks again to take it
    (void)loop->submit(r);
    const auto hb = loop->heartbeat();
    for (int i = 0; i < 500 && loop->heartbeat() < hb + 3; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (recordings && recordings->recording() && loop)
    (void)recordings->end(*loop, control.running());
  if (learner) learner->stop();
  control.stop();
  latency_hold.reset();  // the idle states are the system's again
  server.close();
  if (sensor) sensor->stop();
  if (robot) robot->disconnect();
  if (sim) sim->stop();
}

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
  for (const auto& [key, value] :
       {std::pair{"paths.fruit_policy", &cfg.paths.fruit_policy},
        std::pair{"paths.serrated_policy", &cfg.paths.serrated_policy}}) {
    check(key, *value, [&cfg](const std::string& p) {
      learn::Ppo ppo(cfg.learn, cfg.reward.gamma);
      (void)learn::load_model(p, ppo);
    });
  }
  if (!cfg.sensor.gravity_file.empty()) {
    check("sensor.gravity_file", cfg.sensor.gravity_file,
          [](const std::string& p) { (void)ft::GravityModel::load(p); });
  }
  if (cfg.sensor.transport == "file") {
    check("sensor.file.path", cfg.sensor.file.path, [](const std::string& p) {
      ft::FilePlayerSource probe(ft::RecordedWrenches::load(p), false);  // refuses an empty one
    });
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
