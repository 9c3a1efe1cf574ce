// Periodic timer on any Clock: absolute deadlines (next += period), overrun counting with
// skip-ahead instead of bursting, and wake-up latency statistics. Never allocates.
//
// Thread contract: used by the one thread it paces. stats() is a copy for that thread; publish it
// through a LatestSlot to show it elsewhere.
#pragma once

#include <cstdint>

#include "robocut/common/clock.hpp"
#include "robocut/rt/latency_histogram.hpp"

namespace robocut::rt {

struct TickInfo {
  common::TimeNs deadline_ns = 0;  ///< the deadline this wake-up was for
  common::TimeNs woke_ns = 0;      ///< when the thread actually woke
  common::TimeNs latency_ns = 0;   ///< woke - deadline (>= 0 on a real clock)
  std::uint32_t missed = 0;        ///< periods skipped before this one (0 normally)
  std::uint64_t tick = 0;          ///< index of this tick, counting skipped ones
};

struct TimerStats {
  std::uint64_t ticks = 0;     ///< wake-ups
  std::uint64_t overruns = 0;  ///< events where at least one deadline had already passed
  std::uint64_t missed = 0;    ///< periods skipped in total
  LatencyHistogram latency;    ///< wake-up latency
};

class PeriodicTimer {
 public:
  PeriodicTimer(common::Clock& clock, common::TimeNs period_ns)
      : clock_(clock), period_ns_(period_ns) {}

  /// Set the time line: the first wait_next() returns at `start_ns + period`.
  void start(common::TimeNs start_ns) noexcept {
    next_ns_ = start_ns;
    tick_ = 0;
  }
  void start() noexcept { start(clock_.now_ns()); }

  /// Sleep until the next deadline. If the caller's work ran past one or more deadlines they are
  /// skipped (counted in missed/overruns) and the timer sleeps to the first future deadline.
  TickInfo rt_wait_next() noexcept {
    next_ns_ += period_ns_;
    ++tick_;
    TickInfo info;
    const common::TimeNs now = clock_.now_ns();
    if (now > next_ns_) {
      const auto missed = static_cast<std::uint32_t>((now - next_ns_) / period_ns_ + 1);
      next_ns_ += static_cast<common::TimeNs>(missed) * period_ns_;
      tick_ += missed;
      stats_.missed += missed;
      ++stats_.overruns;
      info.missed = missed;
    }
    clock_.sleep_until(next_ns_);
    info.deadline_ns = next_ns_;
    info.woke_ns = clock_.now_ns();
    info.latency_ns = info.woke_ns - next_ns_;
    info.tick = tick_;
    ++stats_.ticks;
    stats_.latency.add(info.latency_ns);
    return info;
  }

  /// Move the time line by `delta_ns` (negative = earlier) from the next deadline on: a phase
  /// correction (PhaseLock). The caller bounds it; a shift into the past is an overrun as usual.
  void rt_shift(common::TimeNs delta_ns) noexcept { next_ns_ += delta_ns; }

  [[nodiscard]] const TimerStats& stats() const noexcept { return stats_; }
  void reset_stats() noexcept { stats_ = TimerStats{}; }
  [[nodiscard]] common::TimeNs period_ns() const noexcept { return period_ns_; }
  [[nodiscard]] common::TimeNs next_deadline_ns() const noexcept { return next_ns_; }

 private:
  common::Clock& clock_;
  common::TimeNs period_ns_;
  common::TimeNs next_ns_ = 0;
  std::uint64_t tick_ = 0;
  TimerStats stats_;
};

}  // namespace robocut::rt
