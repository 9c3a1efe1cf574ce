// Waiting in integration tests: poll a condition every millisecond up to a generous deadline.
// The assertion is on what the condition checks (counts, states), never on how long it took.
#pragma once

#include <ctime>
#include <functional>

namespace robocut::test {

inline bool wait_until(const std::function<bool()>& done, double seconds = 60) {
  timespec ts{0, 1'000'000};
  for (int i = 0; i < static_cast<int>(seconds * 1000); ++i) {
    if (done()) return true;
    nanosleep(&ts, nullptr);
  }
  return done();
}

}  // namespace robocut::test
