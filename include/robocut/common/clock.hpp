// Clocks. Control code never reads the time by itself: it is handed a Clock or a timestamp.
#pragma once

#include <atomic>
#include <cstdint>

namespace robocut::common {

/// Nanoseconds on a monotonic time line. Signed so that differences are plain subtraction.
using TimeNs = std::int64_t;

constexpr TimeNs kNsPerMs = 1'000'000;
constexpr TimeNs kNsPerS = 1'000'000'000;

constexpr double ns_to_s(TimeNs t) { return static_cast<double>(t) * 1e-9; }
constexpr TimeNs s_to_ns(double s) { return static_cast<TimeNs>(s * 1e9); }

/// A source of time plus the one blocking primitive periodic code may use.
/// Thread contract: now_ns() may be called from any thread; sleep_until() by the thread it paces.
class Clock {
 public:
  virtual ~Clock() = default;
  /// Current time [ns]. RT-safe.
  [[nodiscard]] virtual TimeNs now_ns() const = 0;
  /// Block until `deadline_ns` (absolute). RT-safe: no allocation, one syscall at most.
  virtual void sleep_until(TimeNs deadline_ns) = 0;
};

/// CLOCK_MONOTONIC, sleeping with clock_nanosleep(TIMER_ABSTIME) so a preemption between reading
/// the time and sleeping cannot stretch the period.
class MonotonicClock final : public Clock {
 public:
  [[nodiscard]] TimeNs now_ns() const override;
  void sleep_until(TimeNs deadline_ns) override;
};

/// A clock advanced explicitly, for lockstep simulation and replay. sleep_until() jumps forward
/// instead of waiting, plus an optional injected wake-up delay (to exercise jitter statistics).
/// Thread contract: one thread advances it; now_ns() is safe from any thread.
class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(TimeNs start_ns = 0) : now_(start_ns) {}
  [[nodiscard]] TimeNs now_ns() const override { return now_.load(std::memory_order_acquire); }
  void sleep_until(TimeNs deadline_ns) override;
  /// Move time forward by `dt_ns` (>= 0), e.g. to stand for work done inside a cycle.
  void advance(TimeNs dt_ns);
  /// Set time to `t_ns` if it is later than now.
  void advance_to(TimeNs t_ns);
  /// Every following sleep_until() wakes this much late (>= 0).
  void set_wake_delay_ns(TimeNs delay_ns) { wake_delay_ns_ = delay_ns; }

 private:
  std::atomic<TimeNs> now_;
  TimeNs wake_delay_ns_ = 0;
};

}  // namespace robocut::common
