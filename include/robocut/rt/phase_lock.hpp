// Phase lock of a periodic timer to a free-running sample stream (issue 16, item 11).
//
// The F/T sensor streams on its own clock (1 kHz RDT datagrams, CAN polls); the control tick runs
// on the host's. Left alone the tick falls anywhere in the sample period, and on a machine where
// both happen to sit on the same grid it can wake just before every sample and always use one
// almost a period old. PhaseLock watches the age of the newest sample at each wake-up and moves
// the timer's next deadline, a bounded step per tick, until the tick wakes `offset` after a
// sample: the sensor-to-command latency becomes the offset plus the tick's own processing.
//
// The age error is taken modulo the stream period (a sample that had not landed yet reads one
// period older: the same phase), so a late datagram or a wake-up delay never makes the lock jump
// a whole period. Ages beyond `stale_periods` periods (a silent stream) are ignored: the timer
// runs free until the stream is back; the data-age fault is the safety layer's, not this one's.
//
// Pure and allocation-free; rt_update is called on the control thread once per tick.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdlib>

#include "robocut/common/clock.hpp"

namespace robocut::rt {

struct PhaseLockConfig {
  common::TimeNs stream_period_ns = 1'000'000;  ///< the sensor's sample period
  common::TimeNs offset_ns = 100'000;           ///< wake this long after a sample
  common::TimeNs max_step_ns = 100'000;         ///< largest deadline shift per tick
  double gain = 0.5;                            ///< fraction of the error corrected per tick
  double stale_periods = 3.0;                   ///< ages beyond this many periods are ignored
  common::TimeNs lock_window_ns = 150'000;      ///< median |error| below this is "locked"
};

class PhaseLock {
 public:
  static constexpr std::size_t kWindow = 16;  ///< ticks the lock state is judged over

  PhaseLock() = default;
  explicit PhaseLock(const PhaseLockConfig& c) noexcept : cfg_(c) {}

  /// `age_ns`: how old the newest sample was when this tick woke (< 0: no sample yet). Returns
  /// the shift to apply to the next deadline (negative = wake earlier), 0 when nothing is known.
  [[nodiscard]] common::TimeNs rt_update(common::TimeNs age_ns) noexcept {
    const common::TimeNs p = cfg_.stream_period_ns;
    if (p <= 0 || age_ns < 0 ||
        static_cast<double>(age_ns) > cfg_.stale_periods * static_cast<double>(p)) {
      ++ignored_;
      return 0;
    }
    // Error in [-p/2, p/2): where this wake-up fell relative to "offset after a sample".
    common::TimeNs e = (age_ns - cfg_.offset_ns) % p;
    if (e < 0) e += p;
    if (e >= p / 2) e -= p;
    error_ns_ = e;
    errors_[n_ % kWindow] = e < 0 ? -e : e;
    ++n_;
    auto step = static_cast<common::TimeNs>(-cfg_.gain * static_cast<double>(e));
    step = std::clamp(step, -cfg_.max_step_ns, cfg_.max_step_ns);
    if (step != 0) ++adjustments_;
    return step;
  }

  /// The last wrapped error [ns] (age at wake-up minus the offset, modulo the stream period).
  [[nodiscard]] common::TimeNs error_ns() const noexcept { return error_ns_; }
  /// Median |error| over the last kWindow ticks with a sample, or -1 before there are kWindow.
  [[nodiscard]] common::TimeNs median_abs_error_ns() const noexcept {
    if (n_ < kWindow) return -1;
    std::array<common::TimeNs, kWindow> a = errors_;
    std::nth_element(a.begin(), a.begin() + kWindow / 2, a.end());
    return a[kWindow / 2];
  }
  /// The tick wakes within lock_window of the offset (median over the last kWindow ticks).
  [[nodiscard]] bool locked() const noexcept {
    const auto m = median_abs_error_ns();
    return m >= 0 && m < cfg_.lock_window_ns;
  }
  [[nodiscard]] std::uint64_t adjustments() const noexcept { return adjustments_; }
  [[nodiscard]] std::uint64_t ignored() const noexcept { return ignored_; }
  [[nodiscard]] const PhaseLockConfig& config() const noexcept { return cfg_; }

 private:
  PhaseLockConfig cfg_;
  common::TimeNs error_ns_ = 0;
  std::array<common::TimeNs, kWindow> errors_{};
  std::size_t n_ = 0;
  std::uint64_t adjustments_ = 0, ignored_ = 0;
};

}  // namespace robocut::rt
