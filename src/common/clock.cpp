#include "robocut/common/clock.hpp"

#include <cerrno>
#include <ctime>

namespace robocut::common {

TimeNs MonotonicClock::now_ns() const {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<TimeNs>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

void MonotonicClock::sleep_until(TimeNs deadline_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerS);
  // EINTR: a signal arrived; the deadline is absolute, so sleeping again is exact.
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

void VirtualClock::sleep_until(TimeNs deadline_ns) { advance_to(deadline_ns + wake_delay_ns_); }

void VirtualClock::advance(TimeNs dt_ns) {
  if (dt_ns > 0) now_.fetch_add(dt_ns, std::memory_order_acq_rel);
}

void VirtualClock::advance_to(TimeNs t_ns) {
  TimeNs cur = now_.load(std::memory_order_acquire);
  while (t_ns > cur && !now_.compare_exchange_weak(cur, t_ns, std::memory_order_acq_rel)) {
  }
}

}  // namespace robocut::common
