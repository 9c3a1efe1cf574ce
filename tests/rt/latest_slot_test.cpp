#include "robocut/rt/latest_slot.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

using robocut::rt::LatestSlot;

namespace {
struct Big {
  std::uint64_t seq;
  double v[20];
  std::uint64_t check;
};
Big make(std::uint64_t s) {
  Big b{};
  b.seq = s;
  for (int i = 0; i < 20; ++i) b.v[i] = static_cast<double>(s) * (i + 1);
  b.check = s ^ 0xABCDEF;
  return b;
}
bool intact(const Big& b) {
  for (int i = 0; i < 20; ++i) {
    if (b.v[i] != static_cast<double>(b.seq) * (i + 1)) return false;
  }
  return b.check == (b.seq ^ 0xABCDEF);
}
}  // namespace

TEST(LatestSlot, ReportsNothingBeforeTheFirstWrite) {
  LatestSlot<int> s;
  int v = 7;
  EXPECT_EQ(s.read(v), 0);
  EXPECT_EQ(v, 7);
}

TEST(LatestSlot, ReturnsTheNewestValueAndItsVersion) {
  LatestSlot<int> s;
  s.write(1);
  s.write(2);
  int v = 0;
  EXPECT_EQ(s.read(v), 2);
  EXPECT_EQ(v, 2);
  EXPECT_EQ(s.version(), 2U);
}

TEST(LatestSlot, AWriterStoppedHalfWayLeavesReadersTheLastCompleteValue) {
  // A single-buffer seqlock makes every reader fail while its writer is preempted mid-write; the
  // control thread then saw no robot state at all and latched robot_stale (CI, stop 8).
  LatestSlot<Big> s;
  s.write(make(1));
  s.write(make(2));
  Big b{};
  int reads_during = 0;
  s.write_observed(make(3), [&] {
    for (int i = 0; i < 100; ++i) {
      Big r{};
      ASSERT_EQ(s.read(r, 1), 2);  // one try: no retry is needed
      ASSERT_TRUE(intact(r));
      ASSERT_EQ(r.seq, 2U);
      ++reads_during;
    }
  });
  EXPECT_EQ(reads_during, 100);
  ASSERT_EQ(s.read(b, 1), 3);
  EXPECT_EQ(b.seq, 3U);
  EXPECT_TRUE(intact(b));
}

TEST(LatestSlotStress, ReadersNeverSeeATornValueAndVersionsNeverGoBack) {
  LatestSlot<Big> s;
  std::atomic<bool> stop{false};
  constexpr std::uint64_t kWrites = 200000;
  std::thread w([&] {
    for (std::uint64_t i = 1; i <= kWrites; ++i) s.write(make(i));
    stop = true;
  });
  std::uint64_t torn = 0, reads = 0, last = 0, mismatched = 0;
  Big b{};
  while (!stop.load()) {
    const auto ver = s.read(b, 1000);
    if (ver <= 0) continue;
    ++reads;
    if (!intact(b)) ++torn;
    if (b.seq != static_cast<std::uint64_t>(ver)) ++mismatched;  // version == number of writes
    EXPECT_GE(b.seq, last);
    last = b.seq;
  }
  w.join();
  EXPECT_EQ(torn, 0U);
  EXPECT_EQ(mismatched, 0U);
  ASSERT_GT(s.read(b), 0);
  EXPECT_EQ(b.seq, kWrites);
  (void)reads;
}
