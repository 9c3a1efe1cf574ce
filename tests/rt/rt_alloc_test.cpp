// The RT primitives allocate, lock and block nowhere on their hot paths: checked by RTSan.
#include <gtest/gtest.h>

#include <cstdlib>
#include <vector>

#include "../support/rtsan.hpp"
#include "robocut/common/clock.hpp"
#include "robocut/log/session_recorder.hpp"
#include "robocut/rt/latest_slot.hpp"
#include "robocut/rt/periodic_timer.hpp"
#include "robocut/rt/phase_lock.hpp"
#include "robocut/rt/spsc_ring.hpp"

using robocut::test::RtSection;

TEST(RtSanDeathTest, DetectsAnAllocationInsideARealTimeSection) {
  // Proves the checker is live: without it every test below would pass vacuously.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        RtSection rt;
        std::vector<int> v(100);
        v[3] = 1;
      },
      "Real-time violation");
}

TEST(RtAlloc, RingPushPopSlotAndTimerTickDoNotAllocate) {
  robocut::rt::SpscRing<double> ring(16, robocut::rt::OnFull::kOverwriteOldest);
  robocut::rt::SpscRing<int> ring2(4, robocut::rt::OnFull::kRejectNew);
  robocut::rt::LatestSlot<robocut::log::LogRecord> slot;
  robocut::common::VirtualClock clock;
  robocut::rt::PeriodicTimer timer(clock, 10'000'000);
  timer.start();
  double sum = 0;
  {
    RtSection rt;
    for (int i = 0; i < 1000; ++i) {
      ring.try_push(i * 0.5);
      ring2.try_push(i);  // also the full (rejecting) path
      robocut::log::LogRecord r{};
      r.t_s = i;
      slot.write(r);
      robocut::log::LogRecord out{};
      slot.read(out);
      double d;
      if (ring.try_pop(d)) sum += d + out.t_s;
      timer.rt_wait_next();
    }
  }
  EXPECT_GT(sum, 0.0);
  EXPECT_EQ(timer.stats().ticks, 1000U);
  EXPECT_GT(ring2.dropped(), 0U);
}

TEST(RtAlloc, RecorderPushDoesNotAllocate) {
  robocut::log::SessionRecorder rec(64);
  const std::string path = ::testing::TempDir() + "/rt_alloc_rec.csv";
  robocut::log::Metadata meta;
  robocut::log::add_standard_metadata(meta);
  rec.start(path, meta);
  int ok = 0;
  {
    RtSection rt;
    for (int i = 0; i < 32; ++i) {
      robocut::log::LogRecord r{};
      r.t_s = i * 0.01;
      ok += rec.rt_push(r) ? 1 : 0;
    }
  }
  const auto st = rec.stop();
  EXPECT_EQ(ok, 32);
  EXPECT_EQ(st.rows_written, 32U);
}

TEST(RtAlloc, ThePhaseLockAndATimerShiftDoNotAllocate) {
  robocut::common::VirtualClock clock;
  robocut::rt::PeriodicTimer timer(clock, 10'000'000);
  robocut::rt::PhaseLock lock;
  timer.start();
  std::uint64_t locked = 0;
  {
    RtSection rt;
    for (int i = 0; i < 1000; ++i) {
      timer.rt_wait_next();
      // Ages cycling through the sample period, a stale one and none: every branch.
      const std::int64_t age = i % 50 == 0 ? -1 : i % 37 == 0 ? 9'000'000 : (i * 7919) % 1'000'000;
      timer.rt_shift(lock.rt_update(age));
      locked += lock.locked() ? 1 : 0;
      (void)lock.median_abs_error_ns();
    }
  }
  EXPECT_GT(lock.adjustments(), 0U);
  EXPECT_GT(lock.ignored(), 0U);
  EXPECT_LE(locked, 1000U);
}
