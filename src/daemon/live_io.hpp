// The control step on the robot PC: its I/O over the wire (LiveIo: RTDE with the register map and
// the session token, the F/T source's full-rate ring) and the SCHED_FIFO thread that ticks it
// (ControlThread: the daemon's ControlLoop every control period, wake-up and sensor-to-command
// latency statistics).
//
// Thread contract: LiveIo's rt_ members on the control thread; pause()/resume() from the learner
// (a reconnect). ControlThread: start()/stop()/hold()/release()/stats() from the command thread;
// the body runs on "rc-control".
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>

#include "robocut/common/config.hpp"
#include "robocut/control/control_io.hpp"
#include "robocut/control/sensor_frame.hpp"
#include "robocut/daemon/control_loop.hpp"
#include "robocut/ft/gravity.hpp"
#include "robocut/ft/wrench_source.hpp"
#include "robocut/rt/latest_slot.hpp"
#include "robocut/rt/phase_lock.hpp"
#include "robocut/rt/rt_thread.hpp"
#include "robocut/ur/command_map.hpp"
#include "robocut/ur/rtde_client.hpp"

namespace robocut::daemon {

class LiveIo final : public control::ControlIo {
 public:
  /// `orientation` (optional) receives the sensor orientation from every robot state read, for
  /// the source's gravity compensation.
  LiveIo(ur::RtdeClient& r, ft::WrenchSource& s, rt::LatestSlot<ft::Rotation>* orientation,
         double stop_decel, const control::SensorMount& mount = {});
  bool rt_robot(common::RobotFeedback& f) noexcept override;
  [[nodiscard]] bool rt_robot_connected() const noexcept override;
  bool rt_command(const common::MotionCommand& c) noexcept override;
  bool rt_safe_stop(double decel) noexcept override;
  bool rt_next_ft(ft::FtSample& s) noexcept override { return src_.rt_next(s); }
  void rt_tare(int samples) noexcept override { src_.tare(samples); }
  [[nodiscard]] common::Fault rt_sensor_fault() const noexcept override {
    return src_.rt_bus_off() ? common::Fault::kSensorBusOff : common::Fault::kNone;
  }

  /// Keep the control thread away from the RTDE client (for a reconnect). Returns once the
  /// control thread has acknowledged (or `heartbeat` stood still: no control thread).
  void pause(const std::function<std::uint64_t()>& heartbeat);
  void resume() { pause_req_.store(false); }

 private:
  ur::RtdeClient& rtde_;
  ft::WrenchSource& src_;
  rt::LatestSlot<ft::Rotation>* orient_;
  control::SensorMount mount_;
  ur::RegisterCommand reg_;
  std::int32_t seq_ = 0;
  std::atomic<bool> pause_req_{false}, pause_ack_{false};
};

struct LoopStats {
  std::uint64_t ticks = 0, overruns = 0, missed = 0;
  double wake_p50_us = 0, wake_p99_us = 0, wake_max_us = 0;
  double tick_p50_us = 0, tick_p99_us = 0, tick_max_us = 0;  ///< rt_tick's own run time
  double ft_to_cmd_p50_us = 0, ft_to_cmd_p99_us = 0, ft_to_cmd_max_us = 0;
  std::uint64_t ft_to_cmd_count = 0;
  /// The data ages each tick saw [ms] (the margin to safety.*_max_age_ms; issue 16, item 9).
  double sensor_age_p50_ms = 0, sensor_age_p99_ms = 0, sensor_age_max_ms = 0;
  double robot_age_p50_ms = 0, robot_age_p99_ms = 0, robot_age_max_ms = 0;
  bool phase_lock = false;    ///< the tick is phase-locked to the sensor stream
  bool phase_locked = false;  ///< ... and wakes within the lock window of its offset
  double phase_error_us = 0;  ///< last wrapped error (age at wake-up minus the offset)
  std::uint64_t phase_adjustments = 0;
};

/// When the control thread ticks: every `period_ns`, and (phase_lock) `lock.offset_ns` after an
/// F/T sample of a stream with period `lock.stream_period_ns` (rt::PhaseLock).
struct ControlTiming {
  common::TimeNs period_ns = 10'000'000;
  bool phase_lock = false;
  rt::PhaseLockConfig lock;
};

class ControlThread {
 public:
  ControlThread() = default;
  ~ControlThread() { stop(); }
  ControlThread(const ControlThread&) = delete;
  ControlThread& operator=(const ControlThread&) = delete;

  /// Start ticking `loop` as `timing` says on a thread set up by `spec`. Throws RealtimeError
  /// under threads.rt_policy = "enforce" when the set-up fails.
  void start(ControlLoop& loop, const rt::RtThreadSpec& spec, const ControlTiming& timing);
  /// End the thread (its last act is a safe stop). Idempotent.
  void stop();
  [[nodiscard]] bool running() const noexcept { return run_.load(); }
  /// Fault injection (robocutd --sim, sim_fault control_stall): the thread stops ticking until
  /// release(); the heartbeat stands still, the systemd watchdog is withheld, the robot program's
  /// input watchdog stops the arm. The thread blocks on the flag, it does not poll.
  void hold() noexcept { hold_.store(true); }
  void release() noexcept {
    hold_.store(false);
    hold_.notify_all();
  }
  [[nodiscard]] LoopStats stats() const noexcept {
    LoopStats s;
    (void)stats_.read(s);
    return s;
  }
  [[nodiscard]] const rt::RtSetupReport& setup() const noexcept { return report_; }

 private:
  void body(ControlLoop& loop, const ControlTiming& timing) noexcept;
  std::thread th_;
  std::atomic<bool> run_{false};
  std::atomic<bool> hold_{false};
  rt::LatestSlot<LoopStats> stats_;
  rt::RtSetupReport report_;
};

}  // namespace robocut::daemon
