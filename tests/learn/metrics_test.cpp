// The reward and metrics on a hand-computed log: every number below is worked out in the
// comments from the rows the test writes.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "robocut/common/fault.hpp"
#include "robocut/learn/metrics.hpp"
#include "robocut/log/session_log.hpp"

using namespace robocut;
using common::Phase;

namespace {

std::string tmp(const std::string& n) { return ::testing::TempDir() + "/" + n; }

log::LogRecord row(double t, Phase ph, double x, double z, double fx, double fz, int ep) {
  log::LogRecord r;
  r.t_s = t;
  r.phase = ph;
  r.tcp_pose[0] = x;
  r.tcp_pose[2] = z;
  r.wrench[0] = fx;
  r.wrench[2] = fz;
  r.episode = ep;
  r.slice = ph == Phase::kCutting ? 0 : -1;
  return r;
}

/// 3 approach rows, 25 cutting rows (episode 0 for the first 15, 1 after), one retract row.
/// Every cutting tick moves +0.5 mm on x and -1 mm on z with Fx = 2 N, Fz = -5 N (pressing).
std::vector<log::LogRecord> hand_log() {
  std::vector<log::LogRecord> v;
  double t = 0, x = 0.1, z = 0.05;
  for (int i = 0; i < 3; ++i, t += 0.01) v.push_back(row(t, Phase::kApproach, x, z, 0, -0.5, 0));
  for (int i = 0; i < 25; ++i) {
    x += 0.0005;
    z -= 0.001;
    v.push_back(row(t, Phase::kCutting, x, z, 2.0, -5.0, i < 15 ? 0 : 1));
    t += 0.01;
  }
  v.push_back(row(t, Phase::kRetract, x, z + 0.001, 0, 0, 1));
  return v;
}

learn::RewardParams params() {
  learn::RewardParams p;
  p.k_energy_per_j = 5.0;  // small constants keep the hand arithmetic readable
  p.k_progress_per_m = 50.0;
  p.timeout_penalty = 2.0;
  p.gamma = 0.9;
  p.ticks_per_step = 10;
  p.timeout_s = 10.0;
  return p;
}

}  // namespace

TEST(Metrics, AHandComputedLogGivesTheRewardEnergyAndRatesWorkedOutByHand) {
  const std::string path = tmp("hand.csv");
  {
    log::SessionLogWriter w(path, {});
    for (const auto& r : hand_log()) w.write(r);
  }
  const auto s = learn::metrics_from_log(path, params(), 0.025);
  ASSERT_EQ(s.size(), 1U);
  const auto& m = s[0];
  // Per tick: E^x = 2 N x 0.5 mm = 1 mJ, E^z = -5 N x -1 mm = 5 mJ, dz = 1 mm.
  // Steps: ticks 0-9 (episode 0), 10-14 (the episode ends), 15-24 (episode 1).
  //   10 ticks: -5 x 0.060 J + 50 x 0.010 m = -0.30 + 0.50 = 0.20
  //    5 ticks: -5 x 0.030 J + 50 x 0.005 m = -0.15 + 0.25 = 0.10
  EXPECT_EQ(m.steps, 3);
  EXPECT_EQ(m.episodes, 2);
  EXPECT_NEAR(m.return_sum, 0.20 + 0.10 + 0.20, 1e-6);
  EXPECT_NEAR(m.reward, 0.50 / 3, 1e-6) << "R is the mean step reward";
  EXPECT_NEAR(m.energy_j, 25 * 0.006, 1e-6);
  EXPECT_NEAR(m.work_x_j, 0.025, 1e-6);
  EXPECT_NEAR(m.work_z_j, 0.125, 1e-6);
  // Episode 0: 0.20 + 0.9 x 0.10 = 0.29; episode 1: 0.20; mean 0.245.
  EXPECT_NEAR(m.discounted_return, 0.245, 1e-6);
  // 25 ticks of 10 ms; 25 mm down: 10 cm/s; CE = 10 / 0.15 J; CR = 2.5 cm / 0.25 s.
  EXPECT_NEAR(m.time_s, 0.25, 1e-6);
  EXPECT_NEAR(m.depth_m, 0.025, 1e-6);
  EXPECT_NEAR(m.mean_vz_cm_s, 10.0, 1e-4);
  EXPECT_NEAR(m.ce, 10.0 / 0.15, 1e-3);
  EXPECT_NEAR(m.cr_cm_s, 10.0, 1e-4);
  EXPECT_TRUE(m.cut);
  EXPECT_FALSE(m.faulted);
}

TEST(Metrics, ASliceThatRunsIntoTheTimeOutCarriesThePenaltyOnItsLastStep) {
  auto rows = hand_log();
  rows.back().limits = common::kLimitSliceTimeout;  // the sequencer's flag on the ending row
  learn::SliceMeter meter(params(), 0.025);
  int ended = 0;
  for (const auto& r : rows) ended += meter.rt_add(r) ? 1 : 0;
  ASSERT_EQ(ended, 1);
  const auto& m = meter.last();
  EXPECT_FALSE(m.cut);
  EXPECT_TRUE(m.timed_out);
  EXPECT_STREQ(learn::outcome_name(m), "stuck");
  EXPECT_NEAR(m.return_sum, 0.50 - 2.0, 1e-6);
  EXPECT_NEAR(m.reward, (0.50 - 2.0) / 3, 1e-6);
  // Episode 1 has one step: its return 0.20 - 2.0; episode 0 unchanged at 0.29.
  EXPECT_NEAR(m.discounted_return, (0.29 + (0.20 - 2.0)) / 2, 1e-6);
}

TEST(Metrics, AStuckSliceIsCreditedTheDepthItCutNotTheWholeDiameter) {
  // The hand log cuts 25 mm in 0.25 s. Of a 50 mm food a slice that reaches the board is a whole
  // slice (5 cm / 0.25 s = 20 cm/s); stuck half-way it cut 2.5 cm in that time: 10 cm/s.
  auto rows = hand_log();
  learn::SliceMeter cut(params(), 0.05);
  for (const auto& r : rows) cut.rt_add(r);
  ASSERT_TRUE(cut.last().cut);
  EXPECT_NEAR(cut.last().cr_cm_s, 20.0, 1e-4);

  rows.back().limits = common::kLimitSliceTimeout;
  learn::SliceMeter stuck(params(), 0.05);
  for (const auto& r : rows) stuck.rt_add(r);
  ASSERT_TRUE(stuck.last().timed_out);
  EXPECT_NEAR(stuck.last().cr_cm_s, 10.0, 1e-4);
  // Never more than the diameter, even when the TCP went deeper than the food is tall (it cuts
  // the food and the board's give), and never below zero when the knife rose.
  learn::SliceMeter shallow_food(params(), 0.02);
  for (const auto& r : rows) shallow_food.rt_add(r);
  EXPECT_NEAR(shallow_food.last().cr_cm_s, 8.0, 1e-4);
  for (auto& r : rows) r.tcp_pose[2] = 0.1 - r.tcp_pose[2];  // rising instead of descending
  learn::SliceMeter rising(params(), 0.05);
  for (const auto& r : rows) rising.rt_add(r);
  EXPECT_EQ(rising.last().cr_cm_s, 0.0);
}

TEST(Metrics, TheTimeOutIsTheSequencersFlagNotTheDurationTheRowsMeasure) {
  // A live session's tick times jitter: the sequencer's 20 s can be 19.99 s of row times, and a
  // cut that reaches the board just before the time-out presses on past it. With the hand log's
  // 0.25 s slice and a 0.25 s (or shorter) time-out, the rows alone would call it stuck.
  auto p = params();
  p.timeout_s = 0.2;
  learn::SliceMeter meter(p, 0.025);
  for (const auto& r : hand_log()) (void)meter.rt_add(r);
  EXPECT_TRUE(meter.last().cut) << "no flag: it reached the board";
  EXPECT_FALSE(meter.last().timed_out);
  EXPECT_NEAR(meter.last().return_sum, 0.50, 1e-6) << "and no penalty";
  // The same rows with the flag, and a time-out the rows never reach: stuck, penalised.
  auto rows = hand_log();
  rows.back().limits = common::kLimitSliceTimeout | common::kLimitVelocityZ;
  p.timeout_s = 100;
  learn::SliceMeter flagged(p, 0.025);
  for (const auto& r : rows) (void)flagged.rt_add(r);
  EXPECT_TRUE(flagged.last().timed_out);
  EXPECT_NEAR(flagged.last().return_sum, 0.50 - 2.0, 1e-6);
}

TEST(Metrics, ALogWrittenBeforeVersion4JudgesTheTimeOutByTheDurationItsRowsMeasure) {
  // v1-v3 rows carry no time-out flag: metrics_from_log falls back to the duration.
  const std::string v4 = tmp("timeout_v4.csv"), v3 = tmp("timeout_v3.csv");
  {
    log::SessionLogWriter w(v4, {});
    for (const auto& r : hand_log()) w.write(r);
  }
  {
    std::ifstream in(v4);
    std::ofstream out(v3);
    std::string line;
    std::getline(in, line);
    ASSERT_EQ(line, "# robocut-session v4");
    out << "# robocut-session v3\n";
    while (std::getline(in, line)) out << line << '\n';
  }
  auto p = params();
  p.timeout_s = 0.25;  // the hand log's slice lasts exactly this long
  const auto new_log = learn::metrics_from_log(v4, p, 0.025);
  const auto old_log = learn::metrics_from_log(v3, p, 0.025);
  ASSERT_EQ(new_log.size(), 1U);
  ASSERT_EQ(old_log.size(), 1U);
  EXPECT_TRUE(new_log[0].cut);
  EXPECT_TRUE(old_log[0].timed_out);
  EXPECT_NEAR(old_log[0].return_sum, new_log[0].return_sum - 2.0, 1e-6);
}

TEST(Metrics, ALogThatEndsWhileCuttingGivesAnUnfinishedSliceWithoutOutcomeOrPenalty) {
  auto rows = hand_log();
  rows.pop_back();  // no retract row: the log was cut short
  auto p = params();
  p.timeout_s = 0.1;
  learn::SliceMeter meter(p, 0.025);
  for (const auto& r : rows) EXPECT_FALSE(meter.rt_add(r));
  ASSERT_TRUE(meter.rt_finish());
  const auto& m = meter.last();
  EXPECT_TRUE(m.unfinished);
  EXPECT_FALSE(m.cut);
  EXPECT_FALSE(m.timed_out);
  EXPECT_STREQ(learn::outcome_name(m), "unfinished");
  EXPECT_NEAR(m.return_sum, 0.50, 1e-6);
}

TEST(Metrics, AFaultEndsTheSliceWithoutPenaltyAndMarksIt) {
  auto rows = hand_log();
  rows.back().phase = Phase::kFault;
  learn::SliceMeter meter(params());
  bool ended = false;
  for (const auto& r : rows) ended = meter.rt_add(r) || ended;
  ASSERT_TRUE(ended);
  EXPECT_TRUE(meter.last().faulted);
  EXPECT_FALSE(meter.last().cut);
  EXPECT_NEAR(meter.last().return_sum, 0.5, 1e-6);
  // Without a diameter, CR uses the measured depth.
  EXPECT_NEAR(meter.last().cr_cm_s, 10.0, 1e-4);
}

TEST(Metrics, TheSummaryAveragesTheLastThreeSlicesAndDividesMeanSpeedByMeanEnergy) {
  std::vector<learn::SliceMetrics> s(5);
  for (int i = 0; i < 5; ++i) {
    s[static_cast<std::size_t>(i)].reward = i;
    s[static_cast<std::size_t>(i)].cr_cm_s = 1.0 + i;
    s[static_cast<std::size_t>(i)].mean_vz_cm_s = 2.0 * i;
    s[static_cast<std::size_t>(i)].energy_j = 1.0;
  }
  const auto m = learn::summarise(s);
  EXPECT_EQ(m.slices, 3);
  EXPECT_NEAR(m.r, 3.0, 1e-12);         // slices 2, 3, 4
  EXPECT_NEAR(m.cr, 4.0, 1e-12);        // 3, 4, 5
  EXPECT_NEAR(m.ce, 6.0 / 1.0, 1e-12);  // mean speed 6 over mean energy 1
  EXPECT_NEAR(m.r_std, std::sqrt(2.0 / 3.0), 1e-12);
}
