// The few-trial tuner: it finds the optimum of a known surface in few evaluations, it is
// deterministic for a seed, its safe mode keeps proposals under the peak bound, bad options and
// values are refused by name, and the tuned source hands points over at slice starts only.
#include <gtest/gtest.h>

#include <cmath>

#include "robocut/common/error.hpp"
#include "robocut/learn/tuned_source.hpp"
#include "robocut/learn/tuner.hpp"

using namespace robocut;

namespace {

// A smooth reward surface with its maximum at (-12 N, 1.4 cm/s), R = 1 there.
double surface(double fz, double vs) {
  const double a = (fz + 12) / 10, b = (vs - 1.4) / 0.8;
  return 1.0 - 0.5 * (a * a + b * b);
}

learn::TunerOptions box() {
  learn::TunerOptions o;
  o.fz_min_n = -30;
  o.fz_max_n = -2;
  o.vs_min_cm_s = 0;
  o.vs_max_cm_s = 2;
  o.start_fz_n = -30;
  o.start_vs_cm_s = 0;
  return o;
}

}  // namespace

TEST(SetPointTuner, FindsTheOptimumOfASmoothSurfaceWithinFifteenSlices) {
  for (std::uint64_t seed : {1, 2, 3}) {
    auto o = box();
    o.seed = seed;
    learn::SetPointTuner t(o);
    double best_r = -1e9;
    for (int i = 0; i < 15; ++i) {
      const auto p = t.next();
      EXPECT_GE(p.fz_n, o.fz_min_n);
      EXPECT_LE(p.fz_n, o.fz_max_n);
      EXPECT_GE(p.vs_cm_s, o.vs_min_cm_s);
      EXPECT_LE(p.vs_cm_s, o.vs_max_cm_s);
      const double r = surface(p.fz_n, p.vs_cm_s);
      best_r = std::max(best_r, r);
      t.tell({p.fz_n, p.vs_cm_s, r, std::abs(p.fz_n), true});
    }
    EXPECT_GT(best_r, 0.97) << "seed " << seed;
    const auto b = t.best();
    EXPECT_NEAR(b.fz_n, -12, 3.0) << "seed " << seed;
    EXPECT_NEAR(b.vs_cm_s, 1.4, 0.3) << "seed " << seed;
  }
}

TEST(SetPointTuner, StartsAtTheStartPointAndIsDeterministicForASeed) {
  auto o = box();
  o.start_fz_n = -20;
  o.start_vs_cm_s = 1;
  learn::SetPointTuner a(o), b(o);
  EXPECT_DOUBLE_EQ(a.next().fz_n, -20);
  EXPECT_DOUBLE_EQ(a.next().vs_cm_s, 1);
  EXPECT_TRUE(a.next().design);
  for (int i = 0; i < 8; ++i) {
    const auto pa = a.next(), pb = b.next();
    ASSERT_DOUBLE_EQ(pa.fz_n, pb.fz_n);
    ASSERT_DOUBLE_EQ(pa.vs_cm_s, pb.vs_cm_s);
    a.tell({pa.fz_n, pa.vs_cm_s, surface(pa.fz_n, pa.vs_cm_s), 0, true});
    b.tell({pb.fz_n, pb.vs_cm_s, surface(pb.fz_n, pb.vs_cm_s), 0, true});
  }
  o.seed = 99;
  learn::SetPointTuner c(o);
  c.tell({-20, 1, 0.5, 0, true});
  learn::SetPointTuner d(box());
  d.tell({-30, 0, 0.5, 0, true});
  EXPECT_NE(c.next().fz_n + c.next().vs_cm_s, d.next().fz_n + d.next().vs_cm_s);
}

TEST(SetPointTuner, SafeModeProposesOnlyPointsWhosePredictedPeakKeepsTheBound) {
  auto o = box();
  o.peak_bound_n = 20;
  o.start_fz_n = -16;
  o.start_vs_cm_s = 1;
  learn::SetPointTuner t(o);
  // The optimum lies beyond the bound (-30 N): the tuner must stop short of it.
  for (int i = 0; i < 15; ++i) {
    const auto p = t.next();
    const double peak = std::abs(p.fz_n) + 1.0;  // a force loop overshoots its target by 1 N
    EXPECT_LE(peak, 21.5) << "proposal " << i << " at " << p.fz_n << " N";
    t.tell({p.fz_n, p.vs_cm_s, -p.fz_n / 30.0, peak, true});
  }
  EXPECT_GE(t.best().fz_n, -20.5);
  EXPECT_LE(t.best().fz_n, -15.0);  // and it pushed toward the bound
}

TEST(SetPointTuner, RefusesBadOptionsAndNonFiniteResultsByName) {
  auto o = box();
  o.fz_min_n = -2;
  o.fz_max_n = -30;
  try {
    learn::SetPointTuner t(o);
    FAIL() << "an inverted range was accepted";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("fz range"), std::string::npos) << e.what();
  }
  o = box();
  o.start_vs_cm_s = 3;
  EXPECT_THROW(learn::SetPointTuner{o}, UsageError);
  o = box();
  o.grid = 2;
  EXPECT_THROW(learn::SetPointTuner{o}, UsageError);
  o = box();
  o.peak_bound_n = 1;  // below every force in -30..-2 N
  EXPECT_THROW(learn::SetPointTuner{o}, UsageError);
  learn::SetPointTuner t(box());
  EXPECT_THROW(t.tell({-10, 1, std::nan(""), 10, true}), UsageError);
  EXPECT_TRUE(t.trials().empty());  // nothing half-recorded
}

TEST(TunedSource, TakesTheNewestPointAtASliceStartAndHoldsItForTheSlice) {
  learn::TunedSource src;
  src.publish({-5, 2, 40});  // published for an earlier cut: not this cut's
  const auto s = src.source({-30, 0, 1});
  EXPECT_DOUBLE_EQ(s.fixed.fz_target_n, -30);
  control::PolicyObservation ob;
  control::SetPoints sp = s.fixed;
  ob.slice_start = true;
  s.policy(s.ctx, ob, sp);
  EXPECT_DOUBLE_EQ(sp.fz_target_n, -30);
  EXPECT_EQ(src.last_taken(), 1U);
  src.publish({-12, 1.5, 2});  // mid-slice: the running slice keeps its point
  ob.slice_start = false;
  s.policy(s.ctx, ob, sp);
  EXPECT_DOUBLE_EQ(sp.fz_target_n, -30);
  EXPECT_EQ(src.last_taken(), 1U);
  ob.slice_start = true;  // the next slice takes it
  s.policy(s.ctx, ob, sp);
  EXPECT_DOUBLE_EQ(sp.fz_target_n, -12);
  EXPECT_DOUBLE_EQ(sp.vs_mps, 0.015);
  EXPECT_EQ(src.last_taken(), 2U);
}
