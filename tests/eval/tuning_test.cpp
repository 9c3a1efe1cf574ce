// The tuner and the fixed policy in lockstep, through the daemon's control step: every slice is
// cut at the point the tuner proposed for it (the first at the start point), the final slices at
// its recommendation, and on a food with something to learn it beats the fixed policy.
#include <gtest/gtest.h>

#include "../sim/sim_fixture.hpp"
#include "robocut/common/error.hpp"
#include "robocut/eval/tuning.hpp"

using namespace robocut;

namespace {

eval::TuneSpec spec(const std::string& food) {
  eval::TuneSpec s;
  s.food = food;
  s.knife = sim::KnifeId::kFruit;
  s.budget = 8;
  s.final_slices = 3;
  s.seed = 4;
  s.tuner.fz_min_n = -30;
  s.tuner.fz_max_n = -2;
  s.tuner.vs_max_cm_s = 2;
  s.tuner.start_fz_n = -30;
  s.tuner.start_vs_cm_s = 0;
  return s;
}

}  // namespace

TEST(RunTuned, CutsEverySliceAtTheProposedPointAndTheLastAtTheRecommendation) {
  const sim::Lockstep ls(test::foods(), test::knives(), test::config());
  const auto s = spec("cheese");
  std::vector<learn::TunerPoint> proposals;
  {
    // The same tuner, fed the same results, proposes the same points: replay it.
    learn::TunerOptions o = s.tuner;
    o.seed = s.seed;
    const auto r = eval::run_tuned(ls, s);
    ASSERT_EQ(r.fault, common::Fault::kNone);
    ASSERT_EQ(r.slices.size(), 11U);
    learn::SetPointTuner t(o);
    for (int i = 0; i < s.budget; ++i) {
      const auto p = t.next();
      const auto& sl = r.slices[static_cast<std::size_t>(i)];
      EXPECT_DOUBLE_EQ(sl.fz_n, p.fz_n) << "slice " << i + 1;
      EXPECT_DOUBLE_EQ(sl.vs_cm_s, p.vs_cm_s) << "slice " << i + 1;
      EXPECT_FALSE(sl.recommended);
      t.tell({sl.fz_n, sl.vs_cm_s, sl.told_reward, sl.peak_fz_n, sl.metrics.cut});
    }
    EXPECT_DOUBLE_EQ(r.slices[0].fz_n, -30);
    for (int i = s.budget; i < 11; ++i) {
      const auto& sl = r.slices[static_cast<std::size_t>(i)];
      EXPECT_TRUE(sl.recommended);
      EXPECT_DOUBLE_EQ(sl.fz_n, t.best().fz_n);
      EXPECT_DOUBLE_EQ(sl.vs_cm_s, t.best().vs_cm_s);
      EXPECT_TRUE(sl.metrics.cut);
    }
    EXPECT_EQ(r.last3.slices, 3);
    // The sequencer ran the slices at those set-points: the peak force follows the target.
    EXPECT_GT(r.slices[0].peak_fz_n, 5.0);
  }
}

TEST(RunTuned, BeatsTheFixedPolicyOnCheese) {
  const sim::Lockstep ls(test::foods(), test::knives(), test::config());
  const auto tuned = eval::run_tuned(ls, spec("cheese"));
  const auto fp = eval::run_constant(ls, "cheese", sim::KnifeId::kFruit, -30, 0, 3, 4);
  ASSERT_EQ(fp.slices.size(), 3U);
  EXPECT_GT(tuned.last3.r, fp.last3.r);
}

TEST(RunTuned, APeakWeightLowersTheToldRewardByThePeakSquared) {
  EXPECT_DOUBLE_EQ(eval::peak_aware_reward(1.0, 30, 0.5), 0.5);
  EXPECT_DOUBLE_EQ(eval::peak_aware_reward(1.0, -15, 0.4), 0.9);
  EXPECT_DOUBLE_EQ(eval::peak_aware_reward(1.0, 30, 0), 1.0);
}

TEST(SlicesToReach, CountsTheFirstSliceWithinTheToleranceOfTheTarget) {
  EXPECT_EQ(eval::slices_to_reach({0.1, 0.5, 0.96, 1.2}, 1.0), 3);
  EXPECT_EQ(eval::slices_to_reach({0.1, 0.5}, 1.0), -1);
  EXPECT_EQ(eval::slices_to_reach({-0.11, -0.104}, -0.1), 2);  // negative targets: 5 % of |R|
}

TEST(RunTuned, RefusesAnEmptyBudget) {
  const sim::Lockstep ls(test::foods(), test::knives(), test::config());
  auto s = spec("tofu");
  s.budget = 0;
  EXPECT_THROW(eval::run_tuned(ls, s), UsageError);
}
