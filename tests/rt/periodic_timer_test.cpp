#include "robocut/rt/periodic_timer.hpp"

#include <gtest/gtest.h>

using robocut::common::VirtualClock;
using robocut::rt::LatencyHistogram;
using robocut::rt::PeriodicTimer;

constexpr std::int64_t kMs = 1'000'000;

TEST(PeriodicTimer, WakesAtAbsoluteDeadlinesOnTheVirtualClock) {
  VirtualClock clock(5 * kMs);
  PeriodicTimer t(clock, 10 * kMs);
  t.start();
  for (int i = 1; i <= 5; ++i) {
    const auto info = t.rt_wait_next();
    EXPECT_EQ(info.deadline_ns, 5 * kMs + i * 10 * kMs);
    EXPECT_EQ(info.latency_ns, 0);
    EXPECT_EQ(info.missed, 0U);
    clock.advance(3 * kMs);  // work inside the cycle does not shift the time line
  }
  EXPECT_EQ(t.stats().overruns, 0U);
  EXPECT_EQ(t.stats().ticks, 5U);
}

TEST(PeriodicTimer, CountsAnOverrunAndSkipsAheadInsteadOfBursting) {
  VirtualClock clock;
  PeriodicTimer t(clock, 10 * kMs);
  t.start();
  t.rt_wait_next();         // t = 10 ms
  clock.advance(25 * kMs);  // the work took 25 ms: deadlines 20 and 30 passed
  const auto info = t.rt_wait_next();
  EXPECT_EQ(info.missed, 2U);
  EXPECT_EQ(info.deadline_ns, 40 * kMs);
  EXPECT_EQ(clock.now_ns(), 40 * kMs);
  EXPECT_EQ(info.tick, 4U);
  const auto next = t.rt_wait_next();  // back on the grid, no burst of catch-up ticks
  EXPECT_EQ(next.deadline_ns, 50 * kMs);
  EXPECT_EQ(next.missed, 0U);
  EXPECT_EQ(t.stats().overruns, 1U);
  EXPECT_EQ(t.stats().missed, 2U);
}

TEST(PeriodicTimer, WorkEndingExactlyOnTheDeadlineIsNotAnOverrun) {
  VirtualClock clock;
  PeriodicTimer t(clock, 10 * kMs);
  t.start();
  t.rt_wait_next();
  clock.advance(10 * kMs);
  EXPECT_EQ(t.rt_wait_next().missed, 0U);
  EXPECT_EQ(t.stats().overruns, 0U);
}

TEST(PeriodicTimer, LatencyStatisticsFollowInjectedWakeDelay) {
  VirtualClock clock;
  clock.set_wake_delay_ns(150'000);  // 150 us late every time
  PeriodicTimer t(clock, 10 * kMs);
  t.start();
  for (int i = 0; i < 100; ++i) t.rt_wait_next();
  const auto& h = t.stats().latency;
  EXPECT_EQ(h.count(), 100U);
  EXPECT_EQ(h.min_ns(), 150'000);
  EXPECT_EQ(h.max_ns(), 150'000);
  EXPECT_EQ(h.percentile_ns(0.99), 150'000);
}

TEST(LatencyHistogram, PercentilesAreUpperBoundsFromBins) {
  LatencyHistogram h;
  for (int i = 0; i < 990; ++i) h.add(10'500);   // 10.5 us
  for (int i = 0; i < 9; ++i) h.add(3'050'000);  // 3.05 ms
  h.add(500'000'000);                            // 0.5 s: overflow bin
  EXPECT_EQ(h.percentile_ns(0.5), 11'000);
  EXPECT_EQ(h.percentile_ns(0.99), 11'000);      // the 990th of 1000 is still 10.5 us
  EXPECT_EQ(h.percentile_ns(0.995), 3'100'000);  // 100 us coarse bin above 2 ms
  EXPECT_EQ(h.percentile_ns(1.0), 500'000'000);
  EXPECT_EQ(h.max_ns(), 500'000'000);
  EXPECT_EQ(h.min_ns(), 10'500);
  EXPECT_NEAR(h.mean_ns(), (990 * 10'500.0 + 9 * 3'050'000.0 + 5e8) / 1000.0, 1.0);
}
