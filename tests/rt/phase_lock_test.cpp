#include "robocut/rt/phase_lock.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "robocut/rt/periodic_timer.hpp"

using robocut::common::TimeNs;
using robocut::common::VirtualClock;
using robocut::rt::PeriodicTimer;
using robocut::rt::PhaseLock;
using robocut::rt::PhaseLockConfig;

namespace {

constexpr TimeNs kUs = 1000;
constexpr TimeNs kMs = 1'000'000;

/// A free-running sensor stream: sample k is stamped (received) at phase + k * period + jitter_k.
struct Stream {
  TimeNs phase = 0;
  double period_ns = 1e6;
  TimeNs jitter_ns = 0;  // uniform in [0, jitter] (a datagram is never early)

  /// The receive stamp of the newest sample at `now`, or -1 before the first.
  TimeNs newest(TimeNs now) {
    const double k = std::floor(static_cast<double>(now - phase) / period_ns);
    for (double i = k; i >= 0 && i > k - 3; --i) {
      const auto stamp = phase + static_cast<TimeNs>(i * period_ns) + jitter(i);
      if (stamp <= now) return stamp;
    }
    return -1;
  }
  /// The same jitter for the same sample, whatever tick asks.
  TimeNs jitter(double i) {
    if (jitter_ns == 0) return 0;
    std::mt19937 r(static_cast<std::uint32_t>(i) ^ 0x9e3779b9U);
    return std::uniform_int_distribution<TimeNs>(0, jitter_ns)(r);
  }
};

/// The daemon's control thread in miniature: wait, read the newest sample's age, shift.
struct Rig {
  VirtualClock clock{0};
  PeriodicTimer timer{clock, 10 * kMs};
  PhaseLock lock;
  Stream stream;
  std::vector<TimeNs> ages, steps;

  explicit Rig(const PhaseLockConfig& c) : lock(c) { timer.start(); }
  void run(int ticks) {
    for (int i = 0; i < ticks; ++i) {
      timer.rt_wait_next();
      const TimeNs now = clock.now_ns();
      const TimeNs s = stream.newest(now);
      const TimeNs age = s < 0 ? -1 : now - s;
      ages.push_back(age);
      const TimeNs step = lock.rt_update(age);
      steps.push_back(step);
      timer.rt_shift(step);
    }
  }
};

PhaseLockConfig paper_cell() {
  PhaseLockConfig c;
  c.stream_period_ns = 1 * kMs;
  c.offset_ns = 200 * kUs;
  c.max_step_ns = 200 * kUs;
  c.lock_window_ns = 125 * kUs;
  return c;
}

}  // namespace

TEST(PhaseLock, FromAnyStartingPhaseTheTickEndsUpTheOffsetAfterASample) {
  for (TimeNs phase = 0; phase < 1 * kMs; phase += 37 * kUs) {
    Rig rig(paper_cell());
    rig.stream.phase = phase;
    rig.run(60);
    EXPECT_TRUE(rig.lock.locked()) << "stream phase " << phase;
    for (std::size_t i = 40; i < rig.ages.size(); ++i) {
      EXPECT_NEAR(static_cast<double>(rig.ages[i]), 200e3, 2e3)
          << "phase " << phase << " tick " << i;
    }
    for (const TimeNs s : rig.steps) EXPECT_LE(std::abs(s), 200 * kUs);
  }
}

TEST(PhaseLock, WithoutTheLockATickOnTheSensorsGridUsesASampleAlmostAPeriodOld) {
  // The case of issue 16, item 11: the tick wakes just before each sample.
  Rig rig(paper_cell());
  rig.stream.phase = 10 * kUs;  // samples 10 us after each tick deadline
  for (int i = 0; i < 20; ++i) {
    rig.timer.rt_wait_next();
    const TimeNs now = rig.clock.now_ns();
    EXPECT_EQ(now - rig.stream.newest(now), 990 * kUs);
  }
  rig.run(40);
  EXPECT_NEAR(static_cast<double>(rig.ages.back()), 200e3, 2e3);
}

TEST(PhaseLock, ASampleThatHadNotLandedReadsAsTheSamePhaseAndDoesNotMoveTheTick) {
  PhaseLock lock(paper_cell());
  EXPECT_EQ(lock.rt_update(200 * kUs), 0);
  // One period older: the datagram of this period was late; the phase is the same.
  EXPECT_EQ(lock.rt_update(1200 * kUs), 0);
  EXPECT_EQ(lock.error_ns(), 0);
  // 100 us late: half of it corrected, earlier.
  EXPECT_EQ(lock.rt_update(300 * kUs), -50 * kUs);
  // 100 us early, one period older: the same error, the other way.
  EXPECT_EQ(lock.rt_update(1100 * kUs), 50 * kUs);
}

TEST(PhaseLock, TheErrorWrapsToTheShorterWayRound) {
  PhaseLock lock(paper_cell());
  // 650 us after the offset is 350 us before the next one: move later, not 650 us earlier.
  EXPECT_EQ(lock.rt_update(850 * kUs), 175 * kUs);
  EXPECT_EQ(lock.error_ns(), -350 * kUs);
  // The step is bounded.
  auto c = paper_cell();
  c.max_step_ns = 40 * kUs;
  PhaseLock slow(c);
  EXPECT_EQ(slow.rt_update(600 * kUs), -40 * kUs);
  EXPECT_EQ(slow.rt_update(850 * kUs), 40 * kUs);
}

TEST(PhaseLock, AStaleOrMissingStreamLeavesTheTimerFree) {
  PhaseLock lock(paper_cell());
  EXPECT_EQ(lock.rt_update(-1), 0);          // no sample yet
  EXPECT_EQ(lock.rt_update(3500 * kUs), 0);  // silent for 3.5 periods
  EXPECT_EQ(lock.ignored(), 2U);
  EXPECT_EQ(lock.adjustments(), 0U);
  EXPECT_FALSE(lock.locked());
  EXPECT_EQ(lock.median_abs_error_ns(), -1);
}

TEST(PhaseLock, ASensorClock100PpmFastStaysLockedOverAnHour) {
  Rig rig(paper_cell());
  rig.stream.period_ns = 1e6 * (1.0 - 100e-6);
  rig.stream.phase = 640 * kUs;
  rig.run(360'000);  // an hour at 100 Hz
  EXPECT_TRUE(rig.lock.locked());
  TimeNs worst = 0;
  for (std::size_t i = 100; i < rig.ages.size(); ++i)
    worst = std::max(worst, std::abs(rig.ages[i] - 200 * kUs));
  // 100 ppm of 10 ms is 1 us of drift per tick: half of it remains as the steady error.
  EXPECT_LT(worst, 5 * kUs);
}

TEST(PhaseLock, ReceiveJitterIsAveragedAndTheMedianAgeSitsNearTheOffset) {
  Rig rig(paper_cell());
  rig.stream.phase = 300 * kUs;
  rig.stream.jitter_ns = 80 * kUs;
  rig.run(2000);
  std::vector<TimeNs> tail(rig.ages.begin() + 200, rig.ages.end());
  std::nth_element(tail.begin(), tail.begin() + static_cast<long>(tail.size() / 2), tail.end());
  const TimeNs median = tail[tail.size() / 2];
  EXPECT_NEAR(static_cast<double>(median), 200e3, 40e3);
  EXPECT_TRUE(rig.lock.locked());
  // Never a sample more than a period old: the lock keeps the tick after the jittered arrival.
  for (std::size_t i = 200; i < rig.ages.size(); ++i) EXPECT_LT(rig.ages[i], 1 * kMs);
}

TEST(PeriodicTimer, AShiftMovesTheTimeLineFromTheNextDeadlineOn) {
  VirtualClock clock(0);
  PeriodicTimer t(clock, 10 * kMs);
  t.start();
  EXPECT_EQ(t.rt_wait_next().deadline_ns, 10 * kMs);
  t.rt_shift(-300 * kUs);
  EXPECT_EQ(t.rt_wait_next().deadline_ns, 20 * kMs - 300 * kUs);
  EXPECT_EQ(t.rt_wait_next().deadline_ns, 30 * kMs - 300 * kUs);
  EXPECT_EQ(t.stats().overruns, 0U);
}
