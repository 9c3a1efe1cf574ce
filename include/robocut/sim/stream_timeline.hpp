// The records a streaming sensor owes on its own clock. A real Net F/T produces record k of a
// stream one period after record k-1, from the moment it serves the start request, whatever the
// receiving host does; the simulated sensor is a thread on that host, woken by a periodic timer,
// and can oversleep. This time line says, at each wake-up, how many records the sensor has
// produced since the last one: they go out now (late, as a host that stalled would receive
// them), up to `catch_up` beyond the one of the current period; older ones are skipped (a
// sequence gap, as a stall of that length gives).
//
// Counted from the stream's start, not from the timer's overslept periods: a thread that woke
// late, then served a new start request, used to hand the new stream the periods of the stall
// (its next wait reported them), a burst at the start of the stream that no sensor sends. A
// receiver measuring the rate over its first quarter second saw 1,400 Hz for a 1 kHz stream
// (robocutd refused to start; ctest -j2 beside two busy loops, 2026-12-24).
//
// Pure and allocation-free; the times are those of the server thread's clock, on the grid of its
// periodic timer (`grid0` + k * period).
#pragma once

#include <cstdint>

#include "robocut/common/clock.hpp"

namespace robocut::sim {

class StreamTimeline {
 public:
  StreamTimeline(common::TimeNs grid0_ns, common::TimeNs period_ns, std::uint32_t catch_up) noexcept
      : grid0_(grid0_ns), period_(period_ns), catch_up_(catch_up) {}

  struct Due {
    std::uint32_t send = 0;  ///< records to produce and send now, oldest first
    std::uint32_t skip = 0;  ///< records produced before those and never sent (a sequence gap)
  };

  /// A start request served at `now`: the stream's first record is due at once.
  void start(common::TimeNs now) noexcept { next_ = floor_to_grid(now); }

  /// Nothing is produced at `now` (no stream, no client, silenced): the next record, once the
  /// stream resumes, is due at the next period.
  void hold(common::TimeNs now) noexcept { next_ = floor_to_grid(now) + period_; }

  /// The records due by `now` since the last call.
  [[nodiscard]] Due due(common::TimeNs now) noexcept {
    Due d;
    if (now < next_) return d;
    const auto n = static_cast<std::uint64_t>((now - next_) / period_) + 1;
    next_ += static_cast<common::TimeNs>(n) * period_;
    const std::uint64_t limit = static_cast<std::uint64_t>(catch_up_) + 1;
    d.send = static_cast<std::uint32_t>(n < limit ? n : limit);
    d.skip = static_cast<std::uint32_t>(n - d.send);
    return d;
  }

 private:
  [[nodiscard]] common::TimeNs floor_to_grid(common::TimeNs t) const noexcept {
    if (t <= grid0_) return grid0_;
    return grid0_ + (t - grid0_) / period_ * period_;
  }

  common::TimeNs grid0_, period_;
  std::uint32_t catch_up_;
  common::TimeNs next_ = 0;
};

}  // namespace robocut::sim
