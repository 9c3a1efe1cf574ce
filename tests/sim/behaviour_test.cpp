// The five behaviours the simulator must reproduce (paper-spec.md; cutting-physics notes 4.8).
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "robocut/sim/experiments.hpp"
#include "sim_fixture.hpp"

using namespace robocut;
using robocut::sim::KnifeId;
using robocut::test::spec;

namespace {
const std::vector<std::string> kPaperSerrated{"baguette", "potato", "lemon", "carrot",
                                              "sweet_potato"};
const std::vector<std::string> kPaperFruit{"cucumber", "tofu", "butter", "cheese", "sausage"};
}  // namespace

// (1) The paper's labelling rule: fruit knife, Fz~ = -15 N, Vs~ = 1 cm/s, 10 s.
TEST(Behaviour1, FruitKnifeIsStuckOnThePapersHardFoodsAndCutsTheSoftOnes) {
  auto ls = test::lockstep();
  for (const auto& f : kPaperSerrated) {
    EXPECT_FALSE(ls.run_slice(spec(f, KnifeId::kFruit, -15, 1.0)).cut) << f;
  }
  for (const auto& f : kPaperFruit) {
    const auto r = ls.run_slice(spec(f, KnifeId::kFruit, -15, 1.0));
    EXPECT_TRUE(r.cut) << f;
    EXPECT_LT(r.time_s, 10.0) << f;
  }
}

TEST(Behaviour1, SerratedKnifeWithTheSerratedFixedPolicyCutsAllTenFoods) {
  auto ls = test::lockstep();
  for (const auto& list : {kPaperSerrated, kPaperFruit}) {
    for (const auto& f : list) {
      EXPECT_TRUE(ls.run_slice(spec(f, KnifeId::kSerrated, -30, 2.0)).cut) << f;
    }
  }
}

TEST(Behaviour1, LibraryLabelsOfEveryFoodFollowTheRule) {
  auto ls = test::lockstep();
  const auto& lib = test::foods();
  ASSERT_GE(lib.ids().size(), 14U);
  int serrated = 0;
  for (const auto& id : lib.ids()) {
    EXPECT_EQ(sim::rule_label(ls, id, 1, false), lib.get(id).label) << id;
    serrated += lib.get(id).label == "serrated" ? 1 : 0;
  }
  for (const auto& f : kPaperSerrated) EXPECT_EQ(lib.get(f).label, "serrated") << f;
  for (const auto& f : kPaperFruit) EXPECT_EQ(lib.get(f).label, "fruit") << f;
  // Both classes are well populated (the knife classifier needs both).
  EXPECT_GE(serrated, 5);
  EXPECT_GE(static_cast<int>(lib.ids().size()) - serrated, 5);
}

// (2) Randomised samples never change class.
TEST(Behaviour2, NoFoodChangesClassOverTwentyRandomisedSamples) {
  auto ls = test::lockstep();
  const auto& lib = test::foods();
  std::map<std::string, int> flips;
  for (const auto& id : lib.ids()) {
    for (std::uint64_t seed = 100; seed < 120; ++seed) {
      if (sim::rule_label(ls, id, seed, true) != lib.get(id).label) ++flips[id];
    }
  }
  for (const auto& [id, n] : flips) ADD_FAILURE() << id << " changed class in " << n << " of 20";
}

TEST(Behaviour2, SerratedSawCutsEveryFoodOverTwentyRandomisedSamples) {
  auto ls = test::lockstep();
  for (const auto& id : test::foods().ids()) {
    int stuck = 0;
    for (std::uint64_t seed = 200; seed < 220; ++seed) {
      auto s = spec(id, KnifeId::kSerrated, -30, 2.0, seed, true);
      const auto r = ls.run_slice(s);
      if (!r.cut) {
        ++stuck;
        // The only way it may fail: a lemon whose peel (the tail of its lognormal toughness)
        // needs more than 30 N to start, which the force loop, an admittance that approaches the
        // target without overshoot, never exceeds (docs/simulator.md, "Force loop").
        EXPECT_EQ(id, "lemon") << "seed " << seed;
        EXPECT_LT(r.crack_m, 1e-3) << id << " seed " << seed;
      }
    }
    EXPECT_LE(stuck, 1) << id;
  }
}

// (3) Chopping with the serrated knife fails on sweet potato, lemon and carrot.
TEST(Behaviour3, SerratedKnifeChoppingFailsOnSweetPotatoLemonAndCarrot) {
  auto ls = test::lockstep();
  for (const auto& f : {"sweet_potato", "lemon", "carrot"}) {
    EXPECT_FALSE(ls.run_slice(spec(f, KnifeId::kSerrated, -30, 0.0)).cut) << f;
  }
  // ... while it still chops the soft foods.
  for (const auto& f : kPaperFruit)
    EXPECT_TRUE(ls.run_slice(spec(f, KnifeId::kSerrated, -30, 0.0)).cut) << f;
}

// (4) Sawing lowers the force needed, by an amount that differs between foods.
TEST(Behaviour4, SawingLowersTheMinimalCuttingForceByDifferentAmounts) {
  auto ls = test::lockstep();
  std::set<int> reductions;
  int lowered = 0;
  for (const auto& id : test::foods().ids()) {
    const auto k = sim::parse_knife(test::foods().get(id).label);
    const int f0 = sim::min_cutting_force(ls, id, k, 0.0, 1);
    const int f2 = sim::min_cutting_force(ls, id, k, 2.0, 1);
    ASSERT_GT(f2, 0) << id << " does not cut even when sawing at 30 N";
    const int f0e = f0 == 0 ? 31 : f0;  // "more than 30 N"
    EXPECT_LE(f2, f0e) << id << ": sawing must never need more force";
    if (f2 < f0e) ++lowered;
    reductions.insert(f0e - f2);
  }
  EXPECT_GE(lowered, 8);             // most foods benefit
  EXPECT_GE(reductions.size(), 5U);  // and by different amounts
  // The hard foods cannot be chopped at all but can be sawn (the paper's reason to saw).
  for (const auto& f : kPaperSerrated) {
    if (f == "baguette") continue;  // foam: chopping works, sawing needs far less
    EXPECT_EQ(sim::min_cutting_force(ls, f, KnifeId::kSerrated, 0.0, 1), 0) << f;
  }
}

// (5) Force traces look like cutting.
namespace {
struct Trace {
  std::vector<double> t, f;  // |Fz|
  double done = -1;
};
Trace trace(const std::string& food, KnifeId k, double fz, double vs) {
  auto ls = test::lockstep();
  sim::SliceOptions o;
  o.keep_samples = true;
  auto s = spec(food, k, fz, vs);
  const auto r = ls.run_slice(s, o);
  Trace tr;
  for (const auto& x : r.samples) {
    tr.t.push_back(x.t_s);
    tr.f.push_back(-x.fz_n);
  }
  tr.done = r.cut ? r.time_s : -1;
  return tr;
}
}  // namespace

TEST(Behaviour5, IndentationRampsThenDropsAtCrackInitiation) {
  // Lemon peel with the serrated knife: the force climbs while the peel deflects, then falls
  // once the peel breaks and the crack runs into the soft flesh.
  const Trace tr = trace("lemon", KnifeId::kSerrated, -30, 2.0);
  ASSERT_GT(tr.done, 0);
  // The initiation is the first peak (the trace starts with the descent in free air; later
  // peaks are the sawing strokes and the far side of the peel).
  std::size_t ipk = 0;
  for (std::size_t i = 1; i + 1 < tr.f.size() && tr.t[i] < 0.5 * tr.done; ++i) {
    if (tr.f[i] > 8.0 && tr.f[i] >= tr.f[i - 1] && tr.f[i] > tr.f[i + 1]) {
      ipk = i;
      break;
    }
  }
  EXPECT_GT(tr.f[ipk], 8.0);
  // Ramp: the 100 ms before the peak rise by at least half the peak.
  const std::size_t i0 = ipk >= 10 ? ipk - 10 : 0;
  EXPECT_LT(tr.f[i0], 0.5 * tr.f[ipk]);
  // Drop: within 0.5 s after the peak the force falls below 70 % of it.
  double mn = tr.f[ipk];
  for (std::size_t i = ipk; i < tr.f.size() && tr.t[i] < tr.t[ipk] + 0.5; ++i)
    mn = std::min(mn, tr.f[i]);
  EXPECT_LT(mn, 0.7 * tr.f[ipk]);
}

TEST(Behaviour5, SteadyCuttingShowsASawtoothFromToughnessHeterogeneity) {
  const Trace tr = trace("potato", KnifeId::kSerrated, -30, 2.0);
  ASSERT_GT(tr.done, 0);
  // Count swings of at least 0.5 N between local extrema in the middle of the cut.
  int swings = 0;
  double last_ext = -1;
  int dir = 0;
  for (std::size_t i = 1; i < tr.f.size(); ++i) {
    if (tr.t[i] < 0.2 * tr.done || tr.t[i] > 0.8 * tr.done) continue;
    if (last_ext < 0) last_ext = tr.f[i];
    const double d = tr.f[i] - last_ext;
    if (dir >= 0 && d < -0.5) {
      ++swings;
      dir = -1;
      last_ext = tr.f[i];
    } else if (dir <= 0 && d > 0.5) {
      ++swings;
      dir = 1;
      last_ext = tr.f[i];
    } else if ((dir > 0 && tr.f[i] > last_ext) || (dir < 0 && tr.f[i] < last_ext)) {
      last_ext = tr.f[i];
    }
  }
  EXPECT_GE(swings, 10);
}

TEST(Behaviour5, BoardContactGivesAForceSpike) {
  // Cucumber, fruit knife chop: about 10 N while cutting, then the board stops the knife and the
  // controller's 30 N arrive at once.
  const Trace tr = trace("cucumber", KnifeId::kFruit, -30, 0.0);
  ASSERT_GT(tr.done, 0);
  std::vector<double> cutting;
  double after = 0;
  for (std::size_t i = 0; i < tr.f.size(); ++i) {
    if (tr.t[i] > 0.3 * tr.done && tr.t[i] < 0.9 * tr.done) cutting.push_back(tr.f[i]);
    if (tr.t[i] > tr.done) after = std::max(after, tr.f[i]);
  }
  ASSERT_FALSE(cutting.empty());
  std::nth_element(cutting.begin(), cutting.begin() + cutting.size() / 2, cutting.end());
  const double median = cutting[cutting.size() / 2];
  EXPECT_GT(after, 2.0 * median);
  EXPECT_GT(after, 20.0);
}

// Through the whole control step (x position loop, arm lag, sensor filter), the measured sawing
// force changes sign over at least 50 ms at every stroke reversal, never in one control tick.
TEST(Behaviour5, MeasuredSawingForceChangesSignOverAtLeastFiftyMilliseconds) {
  auto ls = test::lockstep();
  sim::SliceOptions o;
  o.keep_samples = true;
  const auto r = ls.run_slice(spec("potato", KnifeId::kSerrated, -30, 2.0), o);
  ASSERT_TRUE(r.cut);
  std::vector<sim::ForceSample> c;
  for (const auto& s : r.samples)
    if (s.t_s >= 0) c.push_back(s);
  int reversals = 0;
  for (std::size_t i = 40; i + 40 < c.size(); ++i) {
    if (!(c[i - 1].fx_n * c[i].fx_n < 0)) continue;
    double level = 0;  // the stroke's drag before the reversal
    for (std::size_t k = i - 40; k < i - 5; ++k) level = std::max(level, std::abs(c[k].fx_n));
    if (level < 2.0) continue;  // not a stroke reversal (noise around zero)
    std::size_t a = i - 1, b = i;
    while (a > 0 && std::abs(c[a].fx_n) < 0.8 * level) --a;
    while (b + 1 < c.size() && std::abs(c[b].fx_n) < 0.8 * level) ++b;
    EXPECT_GE(c[b].t_s - c[a].t_s, 0.05) << "reversal at t = " << c[i].t_s;
    ++reversals;
  }
  EXPECT_GE(reversals, 3);  // a 9 s saw at 2 cm/s over +-2 cm
}

// Both set-points matter (issue 11): on a soft food the target force sets the cutting speed (an
// admittance), and on a hard one the sawing speed trades progress against sawing work.
TEST(Behaviour6, TheRewardDependsOnTheTargetForceAndOnTheSawingSpeed) {
  auto ls = test::lockstep();
  auto R = [&](const char* food, KnifeId k, double fz, double vs) {
    double sum = 0;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const auto r = ls.run_slice(spec(food, k, fz, vs, seed, true));
      EXPECT_TRUE(r.cut) << food << " " << fz << " " << vs << " seed " << seed;
      sum += r.metrics.reward;
    }
    return sum / 3;
  };
  const double cuc_hard = R("cucumber", KnifeId::kFruit, -30, 0),
               cuc_soft = R("cucumber", KnifeId::kFruit, -20, 0);
  EXPECT_GT(cuc_hard - cuc_soft, 0.15 * std::abs(cuc_hard));
  const double pot_slow = R("potato", KnifeId::kSerrated, -30, 1.0),
               pot_fast = R("potato", KnifeId::kSerrated, -30, 2.0);
  EXPECT_GT(pot_slow - pot_fast, 0.15 * std::abs(pot_slow));
}

// Calibration against the paper's only real measurements: the fixed policy's cutting rate (its
// results table, cm/s). Eight of the ten foods are within +-30 %; baguette (a foam crossed at
// the speed limit that puts the soft foods within it) and sweet potato (the paper's 12.5 s tuber
// would cost more energy per metre than the reward pays) are not, for the reasons
// docs/metrics.md gives.
TEST(Calibration, TheFixedPolicysCutRateIsWithinThirtyPercentOfThePapersOnEightOfTheTenFoods) {
  auto ls = test::lockstep();
  const std::map<std::string, double> paper{
      {"cucumber", 1.5}, {"tofu", 1.0},   {"butter", 1.1}, {"cheese", 0.9}, {"sausage", 0.9},
      {"baguette", 0.7}, {"potato", 0.7}, {"lemon", 0.9},  {"carrot", 1.1}, {"sweet_potato", 0.4}};
  const std::set<std::string> outliers{"baguette", "sweet_potato"};
  int within = 0;
  for (const auto& [food, cr_paper] : paper) {
    const bool serrated =
        std::find(kPaperSerrated.begin(), kPaperSerrated.end(), food) != kPaperSerrated.end();
    const KnifeId k = serrated ? KnifeId::kSerrated : KnifeId::kFruit;
    double sum = 0;
    int cuts = 0;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const auto r = ls.run_slice(spec(food, k, -30, serrated ? 2.0 : 0.0, seed, true));
      if (!r.cut) continue;
      sum += r.metrics.cr_cm_s;
      ++cuts;
    }
    ASSERT_GT(cuts, 0) << food;
    const double ratio = sum / cuts / cr_paper;
    const bool ok = ratio > 0.7 && ratio < 1.3;
    within += ok ? 1 : 0;
    if (outliers.count(food) == 0) {
      EXPECT_TRUE(ok) << food << ": fixed-policy CR " << sum / cuts << " cm/s, " << ratio
                      << " of the paper's " << cr_paper;
    }
  }
  EXPECT_GE(within, 8);
}
