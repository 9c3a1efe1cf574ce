#include "live_io.hpp"

#include <chrono>

#include "robocut/rt/latency_histogram.hpp"
#include "robocut/rt/periodic_timer.hpp"

namespace robocut::daemon {

LiveIo::LiveIo(ur::RtdeClient& r, ft::WrenchSource& s, rt::LatestSlot<ft::Rotation>* orientation,
               double stop_decel, const control::SensorMount& mount)
    : rtde_(r), src_(s), orient_(orientation), mount_(mount) {
  // The first package of a session is an explicit stop (with the token): the registers may hold
  // what a dead session left there.
  reg_ = ur::stop_registers(stop_decel);
  seq_ = ur::regs::own_stop_seq(0);
}

bool LiveIo::rt_robot(common::RobotFeedback& f) noexcept {
  if (pause_req_.load()) {
    pause_ack_.store(true);
    return false;
  }
  ur::RobotState s;
  if (!rtde_.rt_latest(s)) return false;
  f = ur::feedback_of(s, rtde_.session_token(), seq_);
  // The sensor's orientation for gravity compensation: the same frames as the step's task
  // frame (TCP pose, tool offset, adapter).
  if (orient_ != nullptr) orient_->write(ft::Rotation::of(control::sensor_pose(f, mount_).r_bs));
  return true;
}

bool LiveIo::rt_robot_connected() const noexcept { return !pause_req_.load() && rtde_.connected(); }

bool LiveIo::rt_command(const common::MotionCommand& c) noexcept {
  // A new command replaces the registers; kNone repeats the last one (a discrete command is not
  // re-executed: same sequence number; a speedl outside cutting has been superseded by a stop or
  // a move already).
  if (c.kind != common::MotionCommand::kNone) {
    reg_ = ur::to_registers(c);
    if (c.kind != common::MotionCommand::kSpeedL) seq_ = c.seq;
  }
  if (pause_req_.load()) return false;
  return rtde_.rt_send_command(reg_.cmd, seq_, reg_.p);
}

bool LiveIo::rt_safe_stop(double decel) noexcept {
  reg_ = ur::stop_registers(decel);
  seq_ = ur::regs::own_stop_seq(seq_);  // a new number: the program takes it as new
  return rtde_.rt_send_command(reg_.cmd, seq_, reg_.p);
}

void LiveIo::pause(const std::function<std::uint64_t()>& heartbeat) {
  pause_ack_.store(false);
  pause_req_.store(true);
  const auto hb0 = heartbeat();
  for (int i = 0; i < 2000 && !pause_ack_.load(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (i > 500 && heartbeat() == hb0) break;  // the control loop is not running
  }
}

void ControlThread::start(ControlLoop& loop, const rt::RtThreadSpec& spec,
                          const ControlTiming& timing) {
  run_ = true;
  th_ = rt::start_rt_thread(
      spec, [this, &loop, timing] { body(loop, timing); }, &report_);
}

void ControlThread::stop() {
  run_ = false;
  release();
  if (th_.joinable()) th_.join();
}

void ControlThread::body(ControlLoop& loop, const ControlTiming& timing) noexcept {
  common::MonotonicClock c;
  rt::PeriodicTimer timer(c, timing.period_ns);
  rt::PhaseLock lock(timing.lock);
  rt::LatencyHistogram ft_lat, tick_lat, sensor_age, robot_age;
  timer.start();
  // Every exit path commands a safe stop first (also when the loop is asked to end).
  struct Guard {
    ControlLoop& l;
    ~Guard() { l.rt_safe_stop(); }
  } guard{loop};
  std::uint64_t n = 0;
  while (run_.load(std::memory_order_acquire)) {
    if (hold_.load(std::memory_order_relaxed)) hold_.wait(true);  // fault injection only
    timer.rt_wait_next();
    const common::TimeNs now = c.now_ns();
    loop.rt_tick(now);
    tick_lat.add(c.now_ns() - now);
    const Status st = loop.status();
    const auto age_ns = static_cast<common::TimeNs>(st.sensor_age_ms * 1e6);
    if (st.sensor_age_ms >= 0) {
      ft_lat.add(c.now_ns() - (now - age_ns));
      sensor_age.add(age_ns);
    }
    if (st.robot_age_ms >= 0) robot_age.add(static_cast<common::TimeNs>(st.robot_age_ms * 1e6));
    // Phase-lock the next wake-up to the sensor stream: `offset` after a sample.
    if (timing.phase_lock) timer.rt_shift(lock.rt_update(st.sensor_age_ms >= 0 ? age_ns : -1));
    // The figures are published after the first tick (so status has some from the start) and
    // then every 50.
    if (++n % 50 == 0 || n == 1) {
      const auto& ts = timer.stats();
      LoopStats ls;
      ls.ticks = ts.ticks;
      ls.overruns = ts.overruns;
      ls.missed = ts.missed;
      ls.wake_p50_us = static_cast<double>(ts.latency.percentile_ns(0.5)) * 1e-3;
      ls.wake_p99_us = static_cast<double>(ts.latency.percentile_ns(0.99)) * 1e-3;
      ls.wake_max_us = static_cast<double>(ts.latency.max_ns()) * 1e-3;
      ls.tick_p50_us = static_cast<double>(tick_lat.percentile_ns(0.5)) * 1e-3;
      ls.tick_p99_us = static_cast<double>(tick_lat.percentile_ns(0.99)) * 1e-3;
      ls.tick_max_us = static_cast<double>(tick_lat.max_ns()) * 1e-3;
      ls.ft_to_cmd_p50_us = static_cast<double>(ft_lat.percentile_ns(0.5)) * 1e-3;
      ls.ft_to_cmd_p99_us = static_cast<double>(ft_lat.percentile_ns(0.99)) * 1e-3;
      ls.ft_to_cmd_max_us = static_cast<double>(ft_lat.max_ns()) * 1e-3;
      ls.ft_to_cmd_count = ft_lat.count();
      const auto ms = [](common::TimeNs ns) { return static_cast<double>(ns) * 1e-6; };
      ls.sensor_age_p50_ms = ms(sensor_age.percentile_ns(0.5));
      ls.sensor_age_p99_ms = ms(sensor_age.percentile_ns(0.99));
      ls.sensor_age_max_ms = ms(sensor_age.max_ns());
      ls.robot_age_p50_ms = ms(robot_age.percentile_ns(0.5));
      ls.robot_age_p99_ms = ms(robot_age.percentile_ns(0.99));
      ls.robot_age_max_ms = ms(robot_age.max_ns());
      ls.phase_lock = timing.phase_lock;
      ls.phase_locked = timing.phase_lock && lock.locked();
      ls.phase_error_us = static_cast<double>(lock.error_ns()) * 1e-3;
      ls.phase_adjustments = lock.adjustments();
      stats_.write(ls);
    }
  }
}

}  // namespace robocut::daemon
