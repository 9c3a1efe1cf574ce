#include "robocut/common/clock.hpp"

#include <gtest/gtest.h>

using namespace robocut::common;

TEST(VirtualClock, SleepUntilJumpsForwardAndNeverBack) {
  VirtualClock c(100);
  c.sleep_until(1000);
  EXPECT_EQ(c.now_ns(), 1000);
  c.sleep_until(500);
  EXPECT_EQ(c.now_ns(), 1000);
  c.advance(25);
  EXPECT_EQ(c.now_ns(), 1025);
  c.advance(-5);
  EXPECT_EQ(c.now_ns(), 1025);
}

TEST(VirtualClock, InjectedWakeDelayIsAddedToEverySleep) {
  VirtualClock c;
  c.set_wake_delay_ns(7);
  c.sleep_until(100);
  EXPECT_EQ(c.now_ns(), 107);
}

TEST(MonotonicClock, IsMonotonicAndSleepsToAnAbsoluteDeadline) {
  MonotonicClock c;
  const TimeNs a = c.now_ns();
  c.sleep_until(a + 1'000'000);
  const TimeNs b = c.now_ns();
  EXPECT_GE(b, a + 1'000'000);  // never early (an absolute deadline), lateness is unbounded
}
