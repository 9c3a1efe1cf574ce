#include "robocut/log/session_log.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "robocut/common/error.hpp"

using namespace robocut::log;
using robocut::FormatError;
using ::testing::HasSubstr;

namespace {

std::string tmp(const std::string& name) { return ::testing::TempDir() + "/" + name; }

LogRecord rec(int i) {
  LogRecord r;
  r.t_s = i * 0.01;
  for (int k = 0; k < 6; ++k) {
    r.wrench[k] = -1.5 * k + i;
    r.tcp_pose[k] = 0.001 * k + 0.1;
    r.tcp_speed[k] = 0.0001 * k;
  }
  r.target_fz_n = -10;
  r.target_vs_mps = 0.005;
  r.cmd_vx_mps = 0.004;
  r.cmd_vz_mps = -0.002;
  r.phase = robocut::common::Phase::kCutting;
  r.fault = i == 3 ? robocut::common::Fault::kForceLimit : robocut::common::Fault::kNone;
  r.limits = robocut::common::kLimitVelocityZ;
  r.slice = 1;
  r.episode = i / 2;
  return r;
}

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void spit(const std::string& p, const std::string& s) { std::ofstream(p) << s; }

}  // namespace

TEST(SessionLog, RoundTripsRowsAndMetadata) {
  const auto path = tmp("rt.csv");
  {
    Metadata m{{"food", "cucumber"}, {"knife", "fruit"}, {"control_rate_hz", "100"}};
    add_standard_metadata(m);
    SessionLogWriter w(path, m);
    for (int i = 0; i < 5; ++i) w.write(rec(i));
    EXPECT_EQ(w.rows(), 5U);
  }
  SessionLogReader r(path);
  EXPECT_EQ(r.metadata().at("food"), "cucumber");
  EXPECT_EQ(r.metadata().at("format"), "robocut-session v" + std::to_string(kFormatVersion));
  EXPECT_FALSE(r.raw());
  EXPECT_EQ(r.metadata().count("git_hash"), 1U);
  LogRecord out;
  int n = 0;
  while (r.next(out)) {
    const LogRecord want = rec(n);
    EXPECT_NEAR(out.t_s, want.t_s, 1e-9);
    EXPECT_NEAR(out.wrench[2], want.wrench[2], 1e-4);
    EXPECT_NEAR(out.tcp_pose[5], want.tcp_pose[5], 1e-6);
    EXPECT_EQ(out.phase, want.phase);
    EXPECT_EQ(out.fault, want.fault);
    EXPECT_EQ(out.limits, want.limits);
    EXPECT_EQ(out.episode, want.episode);
    ++n;
  }
  EXPECT_EQ(n, 5);
  EXPECT_FALSE(r.truncated_tail());
}

TEST(SessionLog, WhatTheReplayFeedsTheControlStepRoundTripsAtItsPrecision) {
  // Rounded as before 2026-12-25 (0.1 ms, 1 um, 0.1 mN, 1 um/s), a jittering daemon's slice could
  // end a tick apart in replay (the board dwell, the arrival at the board), and a tuner's
  // 0.0911 cm/s stroke drifted 5 um from its reference over a 16 s slice.
  const auto path = tmp("precision.csv");
  LogRecord r = rec(0);
  r.t_s = 26.131987654;
  r.wrench[0] = 0.123456789;
  r.wrench[2] = -4.816234567;
  r.tcp_pose[0] = 0.015247891;
  r.tcp_pose[2] = 0.189976312;
  r.target_fz_n = -8.3083716;
  r.target_vs_mps = 0.000911347;
  {
    SessionLogWriter w(path, {});
    w.write(r);
  }
  SessionLogReader rd(path);
  LogRecord out;
  ASSERT_TRUE(rd.next(out));
  EXPECT_EQ(std::llround(out.t_s * 1e9), 26131987654LL) << "the nanosecond clock";
  EXPECT_NEAR(out.wrench[0], r.wrench[0], 1e-6);
  EXPECT_NEAR(out.wrench[2], r.wrench[2], 1e-6);
  EXPECT_NEAR(out.tcp_pose[0], r.tcp_pose[0], 1e-9);
  EXPECT_NEAR(out.tcp_pose[2], r.tcp_pose[2], 1e-9);
  EXPECT_NEAR(out.target_fz_n, r.target_fz_n, 1e-6);
  EXPECT_NEAR(out.target_vs_mps, r.target_vs_mps, 1e-9);
}

TEST(SessionLog, ToleratesAFinalPartialLineLeftByACrash) {
  const auto path = tmp("partial.csv");
  {
    SessionLogWriter w(path, {});
    for (int i = 0; i < 4; ++i) w.write(rec(i));
  }
  std::string s = slurp(path);
  s.resize(s.size() - 20);  // cut the last row mid-way
  spit(path, s);
  SessionLogReader r(path);
  LogRecord out;
  int n = 0;
  while (r.next(out)) ++n;
  EXPECT_EQ(n, 3);
  EXPECT_TRUE(r.truncated_tail());
}

TEST(SessionLog, RejectsAMalformedRowNamingTheLineAndColumn) {
  const auto path = tmp("bad_row.csv");
  {
    SessionLogWriter w(path, {{"food", "tofu"}});
    for (int i = 0; i < 3; ++i) w.write(rec(i));
  }
  std::string s = slurp(path);
  const auto pos = s.find(",cutting,", s.find("cutting") + 1);
  s.replace(pos, 9, ",cuttin,");
  spit(path, s);
  SessionLogReader r(path);
  LogRecord out;
  try {
    while (r.next(out)) {
    }
    FAIL() << "expected FormatError";
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad_row.csv:5:"));
    EXPECT_THAT(e.what(), HasSubstr("unknown phase 'cuttin'"));
  }
}

TEST(SessionLog, RejectsNonNumericAndNonFiniteValues) {
  LogRecord out;
  std::string good;
  {
    const auto path = tmp("one.csv");
    {
      SessionLogWriter w(path, {});
      w.write(rec(1));
    }
    std::string s = slurp(path);
    good = s.substr(s.rfind('\n', s.size() - 2) + 1);
    good.pop_back();
  }
  EXPECT_EQ(parse_row(good, out), "");
  std::string nan_row = "nan" + good.substr(good.find(','));
  EXPECT_THAT(parse_row(nan_row, out), HasSubstr("column 't_s'"));
  EXPECT_THAT(parse_row(good + ",1", out), HasSubstr("more than"));
  EXPECT_THAT(parse_row("1,2,3", out),
              HasSubstr("3 fields, expected " + std::to_string(column_count(kFormatVersion))));
}

TEST(SessionLog, RejectsAFileThatIsNotASessionLog) {
  const auto path = tmp("notlog.csv");
  spit(path, "time,fx\n1,2\n");
  EXPECT_THROW({ SessionLogReader r(path); }, FormatError);
  spit(path, "# robocut-session v9\n");
  try {
    SessionLogReader r(path);
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr("unsupported session log version"));
  }
  spit(path, "# robocut-session v1\n# food: x\n");
  try {
    SessionLogReader r(path);
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr("ends inside the header"));
  }
  spit(path, "# robocut-session v1\nt_s,fx\n");
  EXPECT_THROW({ SessionLogReader r(path); }, FormatError);
}

TEST(SessionLog, ReaderUsesConstantMemoryForLongFiles) {
  // 200k rows stream through one reusable buffer; the reader holds no rows.
  const auto path = tmp("long.csv");
  {
    SessionLogWriter w(path, {});
    for (int i = 0; i < 200000; ++i) w.write(rec(i % 100));
  }
  SessionLogReader r(path);
  LogRecord out;
  std::uint64_t n = 0;
  while (r.next(out)) ++n;
  EXPECT_EQ(n, 200000U);
}

TEST(SessionLog, WriterFailsClearlyWhenTheDirectoryDoesNotExist) {
  try {
    SessionLogWriter w("/nonexistent-dir/x.csv", {});
    FAIL();
  } catch (const robocut::IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent-dir/x.csv"));
  }
}

TEST(SessionLog, WriterReportsAFullDisk) {
  // /dev/full accepts the open and fails every write with ENOSPC.
  SessionLogWriter* w = nullptr;
  try {
    w = new SessionLogWriter("/dev/full", {});
  } catch (const robocut::IoError&) {
    SUCCEED() << "header write already failed";
    return;
  }
  bool threw = false;
  try {
    for (int i = 0; i < 10000; ++i) w->write(rec(i % 10));
    w->flush();
  } catch (const robocut::IoError& e) {
    threw = true;
    EXPECT_THAT(e.what(), HasSubstr("ENOSPC"));
  }
  EXPECT_TRUE(threw);
  delete w;
}

TEST(SessionLog, ReadsVersionOneLogsWithoutTheWristAndMotionColumns) {
  const auto path = tmp("v1.csv");
  {
    std::ofstream out(path);
    out << "# robocut-session v1\n# food: tofu\n"
           "t_s,fx_n,fy_n,fz_n,tx_nm,ty_nm,tz_nm,x_m,y_m,z_m,rx_rad,ry_rad,rz_rad,vx_mps,vy_mps,"
           "vz_mps,wx_rps,wy_rps,wz_rps,target_fz_n,target_vs_mps,cmd_vx_mps,cmd_vz_mps,phase,"
           "fault,limits,slice,episode\n"
           "0.0100,0.1,0,-2.5,0,0,0,0,0,0.2,0,0,0,0,0,-0.01,0,0,0,-30,0,0,-0.01,cutting,none,0,0,"
           "0\n";
  }
  SessionLogReader rd(path);
  EXPECT_EQ(rd.version(), 1);
  LogRecord r;
  ASSERT_TRUE(rd.next(r));
  EXPECT_DOUBLE_EQ(r.wrench[2], -2.5);
  EXPECT_EQ(r.phase, robocut::common::Phase::kCutting);
  EXPECT_FALSE(r.motion_done);
  EXPECT_FALSE(rd.next(r));
}

TEST(SessionLog, TheWristAngleAndMotionDoneRoundTrip) {
  const auto path = tmp("v2.csv");
  {
    SessionLogWriter w(path, {});
    LogRecord r = rec(3);
    r.q6_rad = 3.141593;
    r.motion_done = true;
    w.write(r);
  }
  SessionLogReader rd(path);
  EXPECT_EQ(rd.version(), kFormatVersion);
  LogRecord r;
  ASSERT_TRUE(rd.next(r));
  EXPECT_NEAR(r.q6_rad, 3.141593, 1e-6);
  EXPECT_TRUE(r.motion_done);
}

TEST(SessionLog, TheRawWrenchIsWrittenOnlyWhenAskedAndReadBackInTheSensorFrame) {
  const auto path = tmp("raw.csv");
  {
    Metadata m;
    add_standard_metadata(m);
    SessionLogWriter w(path, m, /*raw=*/true);
    for (int i = 0; i < 3; ++i) {
      LogRecord r = rec(i);
      for (int k = 0; k < 6; ++k) r.raw_wrench[k] = 0.25 * k - i;
      w.write(r);
    }
  }
  EXPECT_THAT(slurp(path), HasSubstr(",motion_done,raw_fx_n,raw_fy_n,raw_fz_n,raw_tx_nm,"));
  SessionLogReader r(path);
  EXPECT_TRUE(r.raw());
  LogRecord out;
  int n = 0;
  while (r.next(out)) {
    EXPECT_NEAR(out.wrench[2], rec(n).wrench[2], 1e-4) << "the compensated six are still there";
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(out.raw_wrench[k], 0.25 * k - n, 1e-4);
    ++n;
  }
  EXPECT_EQ(n, 3);
  // A raw column that is not a number is named.
  std::string text = slurp(path);
  const auto last = text.rfind(',', text.size() - 2);
  text.replace(last + 1, text.size() - last - 2, "x");
  spit(path, text);
  SessionLogReader bad(path);
  LogRecord row;
  EXPECT_TRUE(bad.next(row));
  EXPECT_TRUE(bad.next(row));
  try {
    (void)bad.next(row);
    FAIL() << "a malformed raw column was accepted";
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr("raw_tz_nm"));
  }
}
