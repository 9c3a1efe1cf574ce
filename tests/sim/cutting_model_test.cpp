#include "robocut/sim/cutting_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "sim_fixture.hpp"

using namespace robocut::sim;

namespace {
FoodSample nominal(const std::string& id) {
  return FoodSample::draw(robocut::test::foods().get(id), 1, false);
}
}  // namespace

TEST(CuttingModel, NoForceAboveTheFood) {
  const auto s = nominal("potato");
  CuttingModel m(s, robocut::test::knives().get(KnifeId::kFruit), 30000);
  const auto f = m.step({-0.001, 0.01, 0.0});
  EXPECT_DOUBLE_EQ(f.push_z_n, 0.0);
  EXPECT_DOUBLE_EQ(f.push_x_n, 0.0);
  EXPECT_FALSE(m.initiated());
}

TEST(CuttingModel, IndentationForceGrowsThenCrackInitiatesAndNeverHeals) {
  const auto s = nominal("cucumber");
  CuttingModel m(s, robocut::test::knives().get(KnifeId::kFruit), 30000);
  double last = 0, crack = 0;
  bool init_seen = false;
  for (int i = 1; i <= 3000; ++i) {
    const double depth = i * 1e-5;  // 10 um per step, 0.01 m/s at 1 kHz
    const auto f = m.step({depth, 0.01, 0.0});
    if (!m.initiated()) {
      EXPECT_GE(f.push_z_n, last - 1e-9) << "indentation ramp must be monotone";
    } else {
      init_seen = true;
    }
    EXPECT_GE(m.crack_m(), crack) << "the crack never heals";
    crack = m.crack_m();
    last = f.push_z_n;
  }
  EXPECT_TRUE(init_seen);
  EXPECT_GT(crack, 0.01);
}

TEST(CuttingModel, SlicingLowersThePropagationThresholdButWithAFloor) {
  const auto s = nominal("potato");
  CuttingModel m(s, robocut::test::knives().get(KnifeId::kSerrated), 30000);
  const double push = m.threshold_n(0.002, 0.0);
  const double slice = m.threshold_n(0.002, 0.02);
  const double extreme = m.threshold_n(0.0, 1.0);
  EXPECT_LT(slice, push);
  EXPECT_GT(extreme, 0.05 * push) << "the slice-push benefit must have a floor";
}

TEST(CuttingModel, PlainEdgeKeepsTheWedgeTermWhileSawing) {
  // The fruit knife's wedge term is not removed by sawing, so its relative benefit is smaller.
  const auto s = nominal("carrot");
  CuttingModel fk(s, robocut::test::knives().get(KnifeId::kFruit), 30000);
  CuttingModel sk(s, robocut::test::knives().get(KnifeId::kSerrated), 30000);
  const double rf = fk.threshold_n(0.002, 0.02) / fk.threshold_n(0.002, 0.0);
  const double rs = sk.threshold_n(0.002, 0.02) / sk.threshold_n(0.002, 0.0);
  EXPECT_LT(rs, rf);
}

TEST(CuttingModel, EnergyBalanceCoversTheFractureWork) {
  // F_z dz + F_x dx >= R L dz (cutting-physics 4.3): the knife pays at least for the new crack.
  const auto s = nominal("potato");
  const auto& k = robocut::test::knives().get(KnifeId::kSerrated);
  CuttingModel m(s, k, 30000);
  double work = 0, depth = 0, x = 0;
  const double vz = 0.004, vx = 0.02, dt = 1e-3;
  for (int i = 0; i < 6000 && !m.complete(); ++i) {
    depth += vz * dt;
    x += vx * dt;
    const auto f = m.step({depth, vz, vx});
    work += f.push_z_n * vz * dt + f.push_x_n * vx * dt;
  }
  // Lower bound of the fracture work: flesh toughness times the cross-section area (round food).
  const double area =
      M_PI * 0.25 * s.p.diameter_m * s.p.diameter_m * std::min(1.0, m.crack_m() / s.p.diameter_m);
  EXPECT_GT(work, 0.5 * s.p.r_j_m2 * area * 0.5);
}

TEST(CuttingModel, BoardStopsTheKnifeWithAStiffReaction) {
  const auto s = nominal("tofu");
  CuttingModel m(s, robocut::test::knives().get(KnifeId::kFruit), 30000);
  const double h = m.height_m();
  for (int i = 1; i <= 500; ++i) m.step({h * i / 500.0, 0.01, 0});
  const auto f1 = m.step({h + 0.0005, 0.0, 0});
  const auto f2 = m.step({h + 0.0010, 0.0, 0});
  EXPECT_TRUE(m.complete());
  EXPECT_GT(f1.board_n, 0.0);
  // Series stiffness of structure (30 kN/m) and board (200 kN/m): ~26 kN/m.
  EXPECT_NEAR((f2.push_z_n - f1.push_z_n) / 0.0005, 1.0 / (1.0 / 30000 + 1.0 / 2e5), 2000);
}

TEST(CuttingModel, CompressedBreadIsNotACut) {
  // Fruit knife in bread, pushed until the knife carries 30 N: the crumb densifies ahead of the
  // plain edge and the crack stays far from through; completion needs it within 1 cm of the board.
  const auto s = nominal("bread");
  CuttingModel m(s, robocut::test::knives().get(KnifeId::kFruit), 30000);
  const double h = m.height_m();
  double depth = 0;
  ContactForces f;
  while (depth < 2 * h) {
    depth += 1e-5;
    f = m.step({depth, 0.01, 0});
    if (f.push_z_n >= 30.0) break;
  }
  EXPECT_GE(f.push_z_n, 30.0);
  EXPECT_LT(m.crack_m(), h - 0.01);
  EXPECT_FALSE(m.complete());
  // The serrated knife, sawing, needs far less for the same crack.
  CuttingModel sk(s, robocut::test::knives().get(KnifeId::kSerrated), 30000);
  EXPECT_LT(sk.threshold_n(0.002, 0.02), 0.25 * m.threshold_n(0.002, 0.0));
}

TEST(FoodSample, SameSeedSameSampleOtherSeedOtherSample) {
  const auto& base = robocut::test::foods().get("potato");
  const auto a = FoodSample::draw(base, 7, true);
  const auto b = FoodSample::draw(base, 7, true);
  const auto c = FoodSample::draw(base, 8, true);
  EXPECT_EQ(a.p.e_pa, b.p.e_pa);
  EXPECT_EQ(a.h, b.h);
  EXPECT_NE(a.p.e_pa, c.p.e_pa);
  for (float v : a.h) {
    EXPECT_GE(v, 0.5F);
    EXPECT_LE(v, 1.6F);
  }
}

TEST(FoodSample, NominalDrawKeepsLibraryValues) {
  const auto& base = robocut::test::foods().get("carrot");
  const auto a = FoodSample::draw(base, 3, false);
  EXPECT_EQ(a.p.e_pa, base.e_pa);
  EXPECT_EQ(a.p.diameter_m, base.diameter_m);
}

// Sawing drag is tissue that sticks to the blade and shears before it slides (Dahl): reversing the
// stroke does not flip the drag in one step; it changes sign over about a millimetre of travel.
TEST(CuttingModel, SawingDragChangesSignOverTravelNotAtTheVelocityReversal) {
  const auto s = nominal("potato");
  CuttingModel m(s, robocut::test::knives().get(KnifeId::kSerrated), 30000);
  double depth = 0.0;
  ContactForces f{};
  for (int i = 0; i < 2000; ++i) {  // 2 s down at 2 mm/s, sawing +x at 2 cm/s
    depth += 2e-6;
    f = m.step({depth, 0.002, 0.02});
  }
  ASSERT_GT(f.push_x_n, 1.0);
  const double before = f.push_x_n;
  // An instant reversal to -2 cm/s (harsher than any arm): one step later the drag still points
  // the old way, and it takes more than 20 steps (0.4 mm of travel) to reach -80 %.
  depth += 2e-6;
  f = m.step({depth, 0.002, -0.02});
  EXPECT_GT(f.push_x_n, 0.5 * before);
  int steps = 1;
  while (f.push_x_n > -0.8 * before && steps < 1000) {
    depth += 2e-6;
    f = m.step({depth, 0.002, -0.02});
    ++steps;
  }
  EXPECT_GT(steps, 20);
  EXPECT_LT(steps, 200);  // but it does reverse: about 1.1 mm, 57 steps at 2 cm/s
}

// The pre-sliding state is tissue stuck to the blade: a blade that moved along x in the air and
// then chops straight down has none, so the chop meets no horizontal drag. Until 2026-12-25 the
// state followed the blade's travel in the air too: the first chop after a move to a new x (the
// first slice after the trial cuts, any slice after a sawing one) had the full edge drag, about
// 0.3 Fz, for its whole length (robocutd --sim, cucumber: peak |Fx| 8.6 N against 0.4-0.7 N).
TEST(CuttingModel, ABladeThatMovedInTheAirChopsWithoutHorizontalDrag) {
  const auto s = nominal("cucumber");
  CuttingModel m(s, robocut::test::knives().get(KnifeId::kFruit), 30000);
  for (int i = 0; i < 500; ++i) m.step({-0.005, 0.0, -0.02});  // 1 cm along -x, 5 mm above
  double depth = -0.005, peak_z = 0, peak_x = 0;
  for (int i = 0; i < 3000; ++i) {  // then straight down at 1 cm/s
    depth += 1e-5;
    const auto f = m.step({depth, 0.01, 0.0});
    peak_z = std::max(peak_z, f.push_z_n);
    peak_x = std::max(peak_x, std::abs(f.push_x_n));
  }
  ASSERT_GT(peak_z, 5.0);
  EXPECT_EQ(peak_x, 0.0) << "peak |Fx| " << peak_x << " N for a peak Fz of " << peak_z << " N";
}

// Flank friction grows with the contact area: at constant speed through a block (constant chord)
// the vertical resistance is larger deep in the cut than near the top.
TEST(CuttingModel, VerticalResistanceAtConstantSpeedGrowsWithDepthInABlock) {
  for (const char* id : {"cheese", "butter", "tofu"}) {
    const auto s = nominal(id);
    CuttingModel m(s, robocut::test::knives().get(KnifeId::kFruit), 30000);
    const double h = m.height_m();
    double depth = 0.0, f_quarter = 0, f_three_quarters = 0;
    for (int i = 0; i < 100000 && depth < 0.8 * h; ++i) {
      depth += 5e-6;  // 5 mm/s at 1 kHz
      const auto f = m.step({depth, 0.005, 0.0});
      if (f_quarter == 0 && m.crack_m() > 0.25 * h) f_quarter = f.push_z_n;
      if (m.crack_m() > 0.75 * h) f_three_quarters = f.push_z_n;
    }
    ASSERT_GT(f_quarter, 0) << id;
    EXPECT_GT(f_three_quarters, 1.1 * f_quarter) << id;
  }
}
