// The simulated sensor's own clock (sim/stream_timeline.hpp): records due per period from the
// start request, late records sent at once up to the catch-up, the rest a sequence gap, and a
// stream started after a stall owes nothing of the stall.
#include "robocut/sim/stream_timeline.hpp"

#include <gtest/gtest.h>

using robocut::sim::StreamTimeline;

namespace {
constexpr robocut::common::TimeNs kMs = 1'000'000;
}

TEST(StreamTimeline, AWakeUpOnEachDeadlineOwesOneRecordPerPeriod) {
  StreamTimeline t(0, kMs, 100);
  t.start(5 * kMs + 300'000);  // served 0.3 ms after the deadline at 5 ms
  EXPECT_EQ(t.due(5 * kMs + 310'000).send, 1U) << "the first record at once";
  for (int k = 6; k < 20; ++k) {
    const auto d = t.due(k * kMs + 50'000);  // woken 50 us late
    EXPECT_EQ(d.send, 1U) << k;
    EXPECT_EQ(d.skip, 0U) << k;
  }
  EXPECT_EQ(t.due(19 * kMs + 900'000).send, 0U) << "nothing twice in one period";
}

TEST(StreamTimeline, AnOversleepIsMadeUpToTheCatchUpAndTheRestIsAGap) {
  StreamTimeline t(0, kMs, 100);
  t.start(0);
  EXPECT_EQ(t.due(0).send, 1U);
  const auto late = t.due(40 * kMs);  // 40 periods later
  EXPECT_EQ(late.send, 40U);
  EXPECT_EQ(late.skip, 0U);
  const auto stall = t.due(190 * kMs);  // 150 more
  EXPECT_EQ(stall.send, 101U);
  EXPECT_EQ(stall.skip, 49U);
  EXPECT_EQ(t.due(191 * kMs).send, 1U) << "on time again";
}

TEST(StreamTimeline, AStreamStartedAfterAStallOwesNothingOfTheStall) {
  // The server woke 150 ms late (its timer reports that only at the next wait), served a new
  // start request, then waited: the new stream is one period old, not 151.
  StreamTimeline t(0, kMs, 100);
  t.start(0);
  (void)t.due(0);
  t.start(150 * kMs + 200'000);
  EXPECT_EQ(t.due(150 * kMs + 210'000).send, 1U);
  const auto next = t.due(151 * kMs + 20'000);
  EXPECT_EQ(next.send, 1U);
  EXPECT_EQ(next.skip, 0U);
}

TEST(StreamTimeline, NothingAccumulatesWhileTheSensorHoldsItsStream) {
  StreamTimeline t(0, kMs, 100);
  t.start(0);
  (void)t.due(0);
  for (int k = 1; k <= 500; ++k) t.hold(k * kMs);  // silenced for half a second
  const auto d = t.due(501 * kMs);
  EXPECT_EQ(d.send, 1U);
  EXPECT_EQ(d.skip, 0U);
}
