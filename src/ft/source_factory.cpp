#include "robocut/ft/source_factory.hpp"

#include "robocut/ft/file_player.hpp"

#include "robocut/common/error.hpp"
#include "robocut/ft/netft_udp.hpp"
#include "robocut/ft/status.hpp"
#include "robocut/rt/counter.hpp"
#include "robocut/rt/periodic_timer.hpp"

namespace robocut::ft {

CanWrenchSource::CanWrenchSource(std::unique_ptr<CanTransport> t, int base, double rate_hz,
                                 int timeout_ms, const rt::RtThreadSpec* thread)
    : t_(std::move(t)), sensor_(*t_, base, timeout_ms), rate_hz_(rate_hz) {
  if (thread != nullptr) thread_spec_ = *thread;
}

CanWrenchSource::~CanWrenchSource() { stop(); }

void CanWrenchSource::start() {
  if (running_.load()) return;
  sensor_.initialise();  // throws naming what did not answer
  running_ = true;
  if (thread_spec_) {
    th_ = rt::start_rt_thread(*thread_spec_, [this] { run(); });
  } else {
    th_ = std::thread([this] { run(); });
  }
}

void CanWrenchSource::run() {
  {
    common::MonotonicClock clock;
    rt::PeriodicTimer timer(clock, static_cast<common::TimeNs>(1e9 / rate_hz_));
    timer.start();
    std::uint32_t seq = 0;
    Rotation r_bs;
    common::TimeNs rate_t0 = clock.now_ns();
    std::uint64_t rate_n = 0;
    bool have_rate = false;
    while (running_.load()) {
      common::Wrench w;
      std::uint16_t st = 0;
      if (sensor_.read(w, st)) {
        if (decode_can_oem_status(st).error) {
          rt::bump(status_faults_);
        } else {
          FtSample s;
          s.t_ns = clock.now_ns();
          s.sequence = ++seq;
          s.status = st;
          s.set_raw(w);
          // The same conditioning as the Net F/T source: checks, gravity, host-side tare.
          const bool oriented = orientation_ != nullptr && orientation_->version() > 0;
          if (oriented && cond_.has_gravity()) (void)orientation_->read(r_bs);
          const Eigen::Matrix3d r = r_bs.matrix();
          if (!cond_.rt_condition(s.raw, oriented ? &r : nullptr, s.comp)) {
            timer.rt_wait_next();
            continue;
          }
          slot_.write(s);
          ring_.try_push(s);
          rt::bump(received_);
          ++rate_n;
        }
      } else {
        rt::bump(timeouts_);
      }
      bus_off_.store(sensor_.bus_off(), std::memory_order_relaxed);
      bus_errors_.store(sensor_.bus_errors(), std::memory_order_relaxed);
      restarts_.store(sensor_.restarts(), std::memory_order_relaxed);
      stale_frames_.store(sensor_.stale_frames(), std::memory_order_relaxed);
      bad_.store(sensor_.bad_replies(), std::memory_order_relaxed);
      const common::TimeNs now = clock.now_ns();
      if (now - rate_t0 >= (have_rate ? common::kNsPerS : common::kNsPerS / 4)) {
        measured_hz_.store(static_cast<double>(rate_n) * 1e9 / static_cast<double>(now - rate_t0),
                           std::memory_order_relaxed);
        rate_estimates_.fetch_add(1, std::memory_order_release);
        rate_t0 = now;
        rate_n = 0;
        have_rate = true;
      }
      timer.rt_wait_next();
    }
  }
}

void CanWrenchSource::stop() {
  running_ = false;
  if (th_.joinable()) th_.join();
}

FtStats CanWrenchSource::stats() const {
  FtStats s;
  s.received = received_.load();
  s.status_faults = status_faults_.load();
  s.stale = timeouts_.load();
  s.malformed = bad_.load();
  s.out_of_window = stale_frames_.load();  // late replies of earlier requests, discarded
  s.rejected = cond_.rejected();
  s.unoriented = cond_.unoriented();
  s.tares = cond_.tares();
  s.bus_errors = bus_errors_.load();
  s.bus_restarts = restarts_.load();
  s.bus_off = bus_off_.load();
  s.rate_hz = measured_hz_.load();
  s.rate_estimates = rate_estimates_.load(std::memory_order_acquire);
  return s;
}

void CanWrenchSource::tare(int samples) { cond_.request_tare(samples); }

void CanWrenchSource::set_gravity(const GravityModel& g, const rt::LatestSlot<Rotation>* o) {
  cond_.set_gravity(g);
  orientation_ = o;
}

std::unique_ptr<WrenchSource> make_wrench_source(const common::SensorConfig& cfg,
                                                 const rt::RtThreadSpec* thread,
                                                 const rt::LatestSlot<Rotation>* orientation) {
  if (cfg.transport == "netft_udp") {
    NetFtOptions o;
    o.host = cfg.netft.host;
    o.port = cfg.netft.port;
    o.rate_hz = cfg.netft.rate_hz;
    o.buffered = cfg.netft.mode == "buffered";
    o.counts_per_force = cfg.netft.counts_per_force;
    o.counts_per_torque = cfg.netft.counts_per_torque;
    o.family = parse_family(cfg.netft.family);
    if (thread != nullptr) {
      o.realtime_thread = true;
      o.thread = *thread;
    }
    auto src = std::make_unique<NetFtUdpSource>(o);
    if (!cfg.gravity_file.empty())
      src->set_gravity(GravityModel::load(cfg.gravity_file), orientation);
    return src;
  }
  if (cfg.transport == "can") {
    if (cfg.can.protocol != "ati_oem") {
      throw UsageError(
          "sensor.can.protocol = \"" + cfg.can.protocol +
          "\": only \"ati_oem\" streams through a WrenchSource in this build (the Net F/T "
          "basic-CAN codec exists, its polling source does not yet)");
    }
    auto t = std::make_unique<SocketCanTransport>(cfg.can.interface);  // clear error without AF_CAN
    auto src =
        std::make_unique<CanWrenchSource>(std::move(t), cfg.can.base_id, cfg.can.rate_hz,
                                          static_cast<int>(cfg.can.receive_timeout_ms), thread);
    if (!cfg.gravity_file.empty())
      src->set_gravity(GravityModel::load(cfg.gravity_file), orientation);
    return src;
  }
  if (cfg.transport == "file") {
    auto src = std::make_unique<FilePlayerSource>(RecordedWrenches::load(cfg.file.path),
                                                  cfg.file.end == "loop", thread);
    if (!cfg.gravity_file.empty())
      src->set_gravity(GravityModel::load(cfg.gravity_file), orientation);
    return src;
  }
  throw UsageError("unknown sensor.transport '" + cfg.transport + "'");
}

}  // namespace robocut::ft
