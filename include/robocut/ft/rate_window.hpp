// The stream-rate estimate of a receive thread: the records that came over a window whose two
// ends are reads with nothing queued behind them. A read out of a backlog (the thread started
// late or was held up) carries the time it was read, not the time its datagram came, so a
// window opened or closed there would count the backlog into too short a time (1106 and
// 1399 Hz for a 1 kHz stream were seen on a loaded machine). The first estimate comes a
// quarter of a second after the window opens, then one every second.
//
// Pure and allocation-free: the Net F/T receive thread runs it on every read.
#pragma once

#include <cstdint>

#include "robocut/common/clock.hpp"

namespace robocut::ft {

class RateWindow {
 public:
  /// A new stream (start, or a silence that asked again): no estimate, and the window opens
  /// at the next caught-up read, not at the request (a sensor that answers late would look
  /// slow).
  void reset(common::TimeNs now) noexcept {
    open_ = false;
    have_ = false;
    t0_ = now;
    n_ = 0;
    rate_hz_ = 0;
  }

  /// One read at `now` of a datagram with `records` records, `counted` of them new and valid;
  /// `caught_up()` says nothing is queued behind it (asked only where a window could end, as
  /// it costs a system call). The read that opens a window is its start, not a part of it.
  /// True when it closed a window with an estimate (rate_hz()).
  template <class CaughtUp>
  bool on_read(common::TimeNs now, int records, std::uint64_t counted,
               CaughtUp&& caught_up) noexcept {
    if (!open_) {
      if (records > 0 && caught_up()) {
        open_ = true;
        t0_ = now;
        n_ = 0;
      }
      return false;
    }
    n_ += counted;
    const common::TimeNs span = have_ ? common::kNsPerS : common::kNsPerS / 4;
    if (now - t0_ < span || !caught_up()) return false;
    rate_hz_ = static_cast<double>(n_) * 1e9 / static_cast<double>(now - t0_);
    t0_ = now;
    n_ = 0;
    have_ = true;
    return true;
  }

  [[nodiscard]] double rate_hz() const noexcept { return rate_hz_; }
  [[nodiscard]] bool has_estimate() const noexcept { return have_; }

 private:
  bool open_ = false, have_ = false;
  common::TimeNs t0_ = 0;
  std::uint64_t n_ = 0;
  double rate_hz_ = 0;
};

}  // namespace robocut::ft
