// The shared metrics on the lockstep plant: a slice measured while it runs and its recorded log
// measured afterwards give the same numbers; the sweep marks the best cell among those that
// always cut and measures the fixed policy on the same seeds.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "../sim/sim_fixture.hpp"
#include "robocut/eval/sweep.hpp"
#include "robocut/learn/metrics.hpp"
#include "robocut/log/session_log.hpp"

using namespace robocut;

TEST(Metrics, ALockstepSliceAndItsRecordedLogMeasureTheSame) {
  const sim::Lockstep ls(test::foods(), test::knives(), test::config());
  const std::string path = ::testing::TempDir() + "/metrics_same.csv";
  sim::SliceResult r;
  {
    log::SessionLogWriter w(path, {});
    sim::SliceOptions opt;
    opt.log = &w;
    sim::SliceSpec s;
    s.food = "potato";
    s.knife = sim::KnifeId::kSerrated;
    s.fz_n = -30;
    s.vs_cm_s = 2.0;
    s.seed = 3;
    r = ls.run_slice(s, opt);
  }
  ASSERT_TRUE(r.cut);
  const auto from_log =
      learn::metrics_from_log(path, learn::RewardParams::from_config(test::config()), r.height_m);
  ASSERT_EQ(from_log.size(), 1U);
  const auto& a = r.metrics;
  const auto& b = from_log[0];
  // The log rounds forces to 1 uN, positions to 1 nm and the time to 1 ns: the sums agree to
  // that (with the rounding before 2026-12-25, 0.1 mN and 1 um, they agreed to 0.2 %).
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.episodes, b.episodes);
  EXPECT_NEAR(a.time_s, b.time_s, 1e-9);
  EXPECT_NEAR(a.energy_j, b.energy_j, 1e-5 * a.energy_j);
  EXPECT_NEAR(a.reward, b.reward, 1e-5 * std::abs(a.reward) + 1e-6);
  EXPECT_NEAR(a.cr_cm_s, b.cr_cm_s, 1e-6 * a.cr_cm_s);
  // And the sequencer's own energy (|E^x| + |E^z| over the slice) is the same quantity, summed
  // per step instead of once.
  EXPECT_NEAR(a.energy_j, r.energy_j, 0.05 * r.energy_j);
  EXPECT_GT(a.steps, 10);
}

TEST(Sweep, TheBestCellAlwaysCutsAndTheFixedPolicyIsMeasuredOnTheSameSeeds) {
  const sim::Lockstep ls(test::foods(), test::knives(), test::config());
  eval::SweepSpec sp;
  sp.food = "cucumber";
  sp.knife = sim::KnifeId::kFruit;
  sp.fz_n = {-30, -20, -2.5};
  sp.vs_cm_s = {0, 2};
  sp.seeds = 2;
  int last = 0, total = 0;
  const auto res = eval::run_sweep(ls, sp, [&](int done, int n) {
    EXPECT_EQ(done, last + 1);
    last = done;
    total = n;
  });
  EXPECT_EQ(total, (3 * 2 + 1) * 2);
  EXPECT_EQ(last, total);
  ASSERT_EQ(res.cells.size(), 6U);
  // -2.5 N does not cut cucumber; the best cell is one that always cuts.
  EXPECT_LT(res.cells[4].cuts, res.cells[4].runs);
  ASSERT_GE(res.best, 0);
  const auto& b = res.cells[static_cast<std::size_t>(res.best)];
  EXPECT_EQ(b.cuts, b.runs);
  for (const auto& c : res.cells) {
    if (c.cuts == c.runs) {
      EXPECT_LE(c.reward, b.reward);
    }
  }
  // The fixed policy (-30 N, chop) is the grid's first cell, on the same seeds: identical.
  EXPECT_EQ(res.fixed_policy.fz_n, -30.0);
  EXPECT_EQ(res.fixed_policy.vs_cm_s, 0.0);
  EXPECT_DOUBLE_EQ(res.fixed_policy.reward, res.cells[0].reward);
}
