// The Net F/T receive thread's rate estimate (ft/rate_window.hpp), read by read: the backlog and
// held-up cases that a loopback test can only produce by racing the receive thread.
#include "robocut/ft/rate_window.hpp"

#include <gtest/gtest.h>

#include <vector>

using robocut::common::kNsPerMs;
using robocut::common::kNsPerS;
using robocut::common::TimeNs;
using robocut::ft::RateWindow;

namespace {
// One read of a one-record datagram; true when it made an estimate.
bool read(RateWindow& w, TimeNs t, bool caught_up) {
  return w.on_read(t, 1, 1, [&] { return caught_up; });
}
}  // namespace

TEST(RateWindow, ABacklogReadAtOnceIsNotCountedIntoTheStreamsRate) {
  RateWindow w;
  w.reset(0);
  // 200 records queued while the thread was not reading: all read at 1 s, the last with
  // nothing behind it. Then the stream at 1 kHz.
  for (int i = 0; i < 199; ++i) EXPECT_FALSE(read(w, kNsPerS, false));
  EXPECT_FALSE(read(w, kNsPerS, true));  // caught up: the window opens here
  int estimates = 0;
  for (int k = 1; k <= 250; ++k) estimates += read(w, kNsPerS + k * kNsPerMs, true) ? 1 : 0;
  EXPECT_EQ(estimates, 1);
  // Counted into the window, the backlog would give (199 + 250) records in 250 ms: 1796 Hz.
  EXPECT_DOUBLE_EQ(w.rate_hz(), 1000.0);
  EXPECT_TRUE(w.has_estimate());
}

TEST(RateWindow, AWindowEndsOnlyAtAReadWithNothingQueuedBehindIt) {
  RateWindow w;
  w.reset(0);
  EXPECT_FALSE(read(w, kNsPerS, true));  // opens
  for (int k = 1; k <= 240; ++k) EXPECT_FALSE(read(w, kNsPerS + k * kNsPerMs, true));
  // Held up for 60 ms: the 60 records of 1.241..1.300 s are all read at 1.300 s, the last
  // with nothing behind it. Closed at the first of them, the window would have 241 records in
  // 300 ms (803 Hz); closed at the last, all 300.
  const TimeNs late = kNsPerS + 300 * kNsPerMs;
  for (int i = 0; i < 59; ++i) EXPECT_FALSE(read(w, late, false));
  EXPECT_TRUE(read(w, late, true));
  EXPECT_DOUBLE_EQ(w.rate_hz(), 1000.0);
}

TEST(RateWindow, TheFirstEstimateComesAfterAQuarterSecondThenEverySecond) {
  RateWindow w;
  w.reset(0);
  read(w, 0, true);  // opens at t = 0
  std::vector<TimeNs> at;
  for (int k = 1; k <= 2500; ++k) {  // 2.5 s at 1 kHz
    const TimeNs t = k * kNsPerMs;
    if (read(w, t, true)) at.push_back(t);
  }
  ASSERT_EQ(at.size(), 3U);
  EXPECT_EQ(at[0], 250 * kNsPerMs);
  EXPECT_EQ(at[1], 1250 * kNsPerMs);
  EXPECT_EQ(at[2], 2250 * kNsPerMs);
  EXPECT_DOUBLE_EQ(w.rate_hz(), 1000.0);
}

TEST(RateWindow, ASilenceForgetsTheEstimateAndTheNewStreamOpensItsOwnWindow) {
  RateWindow w;
  w.reset(0);
  read(w, 0, true);
  for (int k = 1; k <= 250; ++k) read(w, k * kNsPerMs, true);
  ASSERT_TRUE(w.has_estimate());
  // Silence, a new start request at 2 s; the sensor answers 0.5 s later, at 500 Hz.
  w.reset(2 * kNsPerS);
  EXPECT_FALSE(w.has_estimate());
  EXPECT_EQ(w.rate_hz(), 0.0);
  const TimeNs first = 2 * kNsPerS + 500 * kNsPerMs;
  EXPECT_FALSE(read(w, first, true));  // opens here, not at the request
  bool made = false;
  for (int k = 1; k <= 125 && !made; ++k) made = read(w, first + k * 2 * kNsPerMs, true);
  EXPECT_TRUE(made);
  // From the request it would be 125 records in 750 ms: 167 Hz.
  EXPECT_DOUBLE_EQ(w.rate_hz(), 500.0);
}

TEST(RateWindow, OnlyTheNewValidRecordsOfADatagramCount) {
  RateWindow w;
  w.reset(0);
  EXPECT_FALSE(w.on_read(0, 4, 4, [] { return true; }));  // opens; its records are not counted
  // A quarter second of 4-record datagrams at 250 Hz, one record in each a duplicate.
  bool made = false;
  for (int k = 1; k <= 63 && !made; ++k) {
    made = w.on_read(k * 4 * kNsPerMs, 4, 3, [] { return true; });
  }
  ASSERT_TRUE(made);
  EXPECT_DOUBLE_EQ(w.rate_hz(), 750.0);  // 189 records in 252 ms
}
