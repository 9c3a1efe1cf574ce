#include "robocut/log/session_recorder.hpp"

#include <gtest/gtest.h>

#include "robocut/common/error.hpp"

using namespace robocut::log;

TEST(SessionRecorder, WritesEveryRowPushedWhileRecording) {
  SessionRecorder rec(256);
  const auto path = ::testing::TempDir() + "/recorder.csv";
  Metadata m{{"food", "butter"}};
  add_standard_metadata(m);
  rec.start(path, m);
  EXPECT_TRUE(rec.recording());
  int pushed = 0;
  for (int i = 0; i < 5000; ++i) {
    LogRecord r;
    r.t_s = i * 0.01;
    r.slice = i;
    // The drain thread may be behind: retry on full, as a test may (the RT side would not).
    while (!rec.rt_push(r)) {
    }
    ++pushed;
  }
  const auto st = rec.stop();
  EXPECT_FALSE(rec.recording());
  EXPECT_EQ(st.rows_written, 5000U);
  EXPECT_FALSE(st.failed);
  EXPECT_GE(st.flushes, 1U);
  SessionLogReader rd(path);
  LogRecord r;
  int n = 0;
  while (rd.next(r)) {
    EXPECT_EQ(r.slice, n);
    ++n;
  }
  EXPECT_EQ(n, pushed);
  EXPECT_EQ(rd.metadata().at("food"), "butter");
}

TEST(SessionRecorder, RefusesRowsWhenNotRecordingAndCountsDropsWhenFull) {
  SessionRecorder rec(4, robocut::common::kNsPerS, 1000 * robocut::common::kNsPerMs);
  LogRecord r;
  EXPECT_FALSE(rec.rt_push(r));
  rec.start(::testing::TempDir() + "/recorder_full.csv", {});
  // The drain thread polls once a second here, so a burst of 100 overflows a 4-slot ring.
  int accepted = 0;
  for (int i = 0; i < 100; ++i) accepted += rec.rt_push(r) ? 1 : 0;
  const auto st = rec.stop();
  EXPECT_EQ(st.rows_written + st.rows_dropped, 100U);
  EXPECT_EQ(st.rows_written, static_cast<std::uint64_t>(accepted));
  EXPECT_GT(st.rows_dropped, 0U);
}

TEST(SessionRecorder, StartingTwiceIsAUsageError) {
  SessionRecorder rec(8);
  rec.start(::testing::TempDir() + "/recorder_twice.csv", {});
  EXPECT_THROW(rec.start(::testing::TempDir() + "/recorder_twice2.csv", {}), robocut::UsageError);
  rec.stop();
}

TEST(SessionRecorder, ReportsWriteFailureInsteadOfLosingItSilently) {
  SessionRecorder rec(64);
  try {
    rec.start("/dev/full", {});
  } catch (const robocut::IoError&) {
    return;  // header already failed: also a clear error
  }
  LogRecord r;
  for (int i = 0; i < 2000; ++i) rec.rt_push(r);
  const auto st = rec.stop();
  EXPECT_TRUE(st.failed);
  EXPECT_NE(rec.error().find("ENOSPC"), std::string::npos) << rec.error();
}
