// The knife experiments on the simulated plant, with two-sided thresholds: a big silent change in
// either direction fails, so someone looks. Thresholds bracket the values measured when the
// simulator was calibrated (docs/results.md, seed 1), with room for noise between seeds. The
// trial cuts are made through the control step (approach, contact detection, 200 ticks), as the
// daemon makes them.
#include <gtest/gtest.h>

#include "../sim/sim_fixture.hpp"
#include "robocut/eval/knife_experiment.hpp"
#include "robocut/knife/classifier.hpp"
#include "robocut/knife/selection.hpp"
#include "robocut/sim/cell_knife_motion.hpp"

#include <cmath>
#include <utility>

using namespace robocut;

namespace {
const std::vector<knife::TrialRow>& data() {
  static const auto kRows = [] {
    auto ls = test::lockstep();
    return eval::collect(ls, test::foods(), test::foods().ids(), eval::paper_parameter_sets(), 5, 1,
                         knife::FeatureSpec{});
  }();
  return kRows;
}
}  // namespace

TEST(KnifeExperiment, CollectsTheFullDesignWithLibraryLabels) {
  ASSERT_EQ(data().size(), 14U * 6U * 5U);  // 420 trial cuts, as the paper
  for (const auto& r : data()) EXPECT_EQ(r.label, test::foods().get(r.food).label);
}

TEST(KnifeExperiment, HardFoodsStallAtTheTrialTargetAndSoftOnesDoNot) {
  // The mechanism behind the classifier (cutting-physics 4.8 c): at (-10 N, 0.5 cm/s) the fruit
  // knife stalls at the target on hard foods; soft foods keep cutting well below it.
  for (const auto& r : data()) {
    if (r.fz_n != -10 || r.vs_cm_s != 0.5) continue;
    if (r.food == "potato" || r.food == "carrot" || r.food == "sweet_potato") {
      EXPECT_LT(r.fz_mean_n, -9.0) << r.food;
    }
    if (r.food == "tofu" || r.food == "butter" || r.food == "cheese") {
      EXPECT_GT(r.fz_mean_n, -6.0) << r.food;
    }
  }
}

TEST(KnifeExperiment, ReproducesThePapersAccuraciesWithinMeasuredBands) {
  eval::ExperimentOptions o;
  const auto r = eval::run_experiment(data(), o);
  ASSERT_EQ(r.single_set.size(), 6U);
  for (const auto& s : r.single_set) {
    EXPECT_GE(s.accuracy, 0.55) << s.set.fz_n << " " << s.set.vs_cm_s;  // measured 0.60-0.96
    EXPECT_GT(s.paper, 0.0);
  }
  // (-5 N, 0) is the weakest set in the paper (0.76) and here (measured 0.60).
  EXPECT_LE(r.single_set[0].accuracy, 0.9);
  EXPECT_GE(r.pair_accuracy, 0.9);          // measured 0.98; paper 1.00
  EXPECT_GE(r.unseen_split_accuracy, 0.7);  // measured 1.00; paper 1.00
  EXPECT_LE(r.unseen_split_accuracy, 1.0);
  // With the knife's descent as a third feature per trial (issue 11): the pair reaches the
  // paper's 1.00; the hold-outs stay where they are (tofu's problem is its force, not its
  // compliance).
  ASSERT_TRUE(r.descent);
  EXPECT_GE(r.pair_descent_accuracy, r.pair_accuracy);  // measured 1.00 against 0.98
  EXPECT_GE(r.unseen_split_descent_accuracy, 0.7);      // measured 1.00
  EXPECT_EQ(r.holdout_descent.splits, 1001);
  EXPECT_GE(r.holdout_descent.mean, 0.8);  // measured 0.88
  EXPECT_EQ(r.holdout.splits, 1001);
  EXPECT_GE(r.holdout.mean, 0.8);   // measured 0.88
  EXPECT_LE(r.holdout.mean, 0.98);  // perfection here would mean the simulator became trivial
  EXPECT_LT(r.holdout.worst, r.holdout.mean);
  ASSERT_EQ(r.holdout.foods.size(), 14U);
  // The foods between the classes are the hard ones to recognise from a trial cut: the softest
  // (tofu: under the admittance force loop it yields about as little force as a bread crumb
  // that is still compressing), the deformable breads, and the soft foods with a skin. Measured
  // on the admittance loop: tofu 78 % error when unseen, bread 25 %, baguette 23 %, cucumber 20 %.
  const std::string hardest = r.holdout.foods.front().food;
  EXPECT_TRUE(hardest == "tofu" || hardest == "zucchini" || hardest == "tomato" ||
              hardest == "baguette" || hardest == "bread")
      << hardest;
}

TEST(KnifeExperiment, AModelWithTheDescentFeatureSelectsTheKnifeThroughTheControlStep) {
  // The option beside the paper's four features, end to end: trained on the collected trial
  // cuts with the descent, it makes the model's trial cuts on a lockstep cell (as robocutd's
  // select-knife does) and classifies on six features.
  knife::Dataset d;
  d.rows = data();
  knife::FeatureSpec spec;
  spec.descent = true;
  const auto model = knife::train_model(d.samples(spec), spec, knife::GridOptions{});
  EXPECT_EQ(knife::FeatureSpec::parse(model.spec.to_string()), spec);
  for (const auto& [food, want] :
       {std::pair{"potato", common::Knife::kSerrated}, std::pair{"tofu", common::Knife::kFruit}}) {
    sim::LockstepCell cell(test::foods(), test::knives(), test::config(), food, 7,
                           sim::KnifeId::kFruit);
    sim::CellKnifeMotion motion(cell);
    ASSERT_TRUE(cell.sequencer().request_home());
    motion.run(30);
    const auto sel = knife::select_knife(motion, model);
    ASSERT_EQ(sel.features.size(), 6U) << food;
    EXPECT_TRUE(std::isfinite(sel.features[2]) && std::isfinite(sel.features[5])) << food;
    EXPECT_EQ(sel.knife, want) << food;
  }
}
