#include "robocut/sim/plant.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <limits>

#include "robocut/common/random.hpp"
#include "robocut/sim/rounding.hpp"
#include "robocut/sim/sensor.hpp"
#include "sim_fixture.hpp"

using namespace robocut::sim;
using robocut::common::Vec3;

namespace {
Plant make_plant() {
  Plant p(robocut::test::foods(), robocut::test::knives(), PlantConfig{}, 3);
  p.load_food("cucumber", 3, false);
  return p;
}
}  // namespace

TEST(KinematicArm, TracksAVelocityCommandThroughALag) {
  KinematicArm arm;
  arm.command_velocity(Vec3(0.01, 0, 0), 10.0);
  for (int i = 0; i < 25; ++i) arm.step(0.001);  // one time constant
  EXPECT_NEAR(arm.velocity().x(), 0.01 * (1 - std::exp(-1.0)), 0.0007);
  for (int i = 0; i < 500; ++i) arm.step(0.001);
  EXPECT_NEAR(arm.velocity().x(), 0.01, 1e-6);
}

TEST(KinematicArm, RespectsTheAccelerationLimit) {
  KinematicArm arm;
  arm.command_velocity(Vec3(0, 0, -0.05), 0.5);
  arm.step(0.001);
  EXPECT_NEAR(arm.velocity().z(), -0.0005, 1e-9);
}

TEST(KinematicArm, LinearMoveArrivesAndStops) {
  KinematicArm arm;
  arm.set_position(Vec3(0, 0, 0.3));
  arm.command_move(Vec3(0.05, 0.02, 0.25), 0.1, 1.0);
  int steps = 0;
  while (!arm.motion_done() && steps < 10000) {
    arm.step(0.001);
    ++steps;
  }
  EXPECT_LT(steps, 10000);
  EXPECT_NEAR((arm.position() - Vec3(0.05, 0.02, 0.25)).norm(), 0.0, 1e-9);
  EXPECT_LE(arm.velocity().norm(), 1e-12);
}

TEST(KinematicArm, WristMoveOutsideTheJointRangeIsRefused) {
  KinematicArm arm;
  EXPECT_FALSE(arm.command_wrist(7.0));
  EXPECT_TRUE(arm.command_wrist(M_PI));
}

TEST(KinematicArm, ThePoseTurnsWithWristThreeThroughoutAKnifeSwitch) {
  // The rotation vector is kept per wrist angle: it must follow every step of a wrist move and
  // a set_wrist(), and equal the tool rotation tool_rotation() gives (sensor.hpp).
  KinematicArm arm;
  const auto rotvec_of = [](double q6) {
    const Eigen::AngleAxisd aa(tool_rotation(q6));
    return Vec3(aa.axis() * aa.angle());
  };
  EXPECT_EQ(arm.pose().rotvec_rad, rotvec_of(0.0));
  ASSERT_TRUE(arm.command_wrist(M_PI));
  int steps = 0;
  while (!arm.motion_done() && steps < 5000) {
    arm.step(0.002);
    ++steps;
    ASSERT_EQ(arm.pose().rotvec_rad, rotvec_of(arm.wrist())) << "step " << steps;
  }
  EXPECT_GT(steps, 100);  // a real turn, at 1 rad/s
  EXPECT_NEAR(arm.wrist(), M_PI, 1e-6);
  arm.set_wrist(0.5);
  EXPECT_EQ(arm.pose().rotvec_rad, rotvec_of(0.5));
}

TEST(SensorRounding, ThePairedRoundingIsTheScalarRoundingBitForBit) {
  // Halves, the largest double below a half (x + 0.5 rounds up to 1 in double), signed zeros,
  // the 32-bit edge of the packed path and beyond it (the scalar fallback).
  const double edge[] = {0.0,
                         -0.0,
                         0.5,
                         -0.5,
                         1.5,
                         -2.5,
                         0.49999999999999994,
                         -0.49999999999999994,
                         2147483647.0,
                         2147483647.4,
                         2147483647.5,
                         -2147483648.0,
                         -2147483648.5,
                         -2147483649.0,
                         3e9,
                         -1e12,
                         4503599627370495.5};
  const auto check = [](double a, double b) {
    double ra = 0, rb = 0;
    round_fast2(a, b, ra, rb);
    const double ea = round_fast(a), eb = round_fast(b);
    EXPECT_EQ(std::memcmp(&ra, &ea, sizeof ra), 0) << a << " -> " << ra << ", not " << ea;
    EXPECT_EQ(std::memcmp(&rb, &eb, sizeof rb), 0) << b << " -> " << rb << ", not " << eb;
  };
  for (double a : edge)
    for (double b : edge) check(a, b);
  robocut::common::Rng rng(11);
  for (int i = 0; i < 100000; ++i) check(rng.uniform(-1e5, 1e5), rng.uniform(-3e9, 3e9));
  EXPECT_EQ(round_fast(2.5), 3.0);
  EXPECT_EQ(round_fast(-2.5), -3.0);
  EXPECT_EQ(round_fast(0.49999999999999994), 1.0);  // trunc(x + 0.5), as the sensor always did
}

TEST(SensorRounding, WholeNumbersBeyondTwoToThe52InfinitiesAndNanComeBackAsTheyAre) {
  // Beyond the int64 range a conversion would be undefined behaviour: these take no conversion.
  const double inf = std::numeric_limits<double>::infinity();
  for (const double x :
       {4503599627370496.0, -4503599627370496.0, 9.3e18, -9.3e18, 1e300, -1e300, inf, -inf}) {
    EXPECT_EQ(round_fast(x), x);
    double ra = 0, rb = 0;
    round_fast2(x, 0.6, ra, rb);
    EXPECT_EQ(ra, x);
    EXPECT_EQ(rb, 1.0);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(std::isnan(round_fast(nan)));
  double ra = 0, rb = 0;
  round_fast2(-1.5, nan, ra, rb);
  EXPECT_EQ(ra, -2.0);
  EXPECT_TRUE(std::isnan(rb));
}

TEST(Plant, WristThreeChoosesTheKnifeThatIsDown) {
  Plant p = make_plant();
  p.arm().set_wrist(0.0);
  EXPECT_EQ(p.knife_down(), KnifeId::kFruit);
  p.arm().set_wrist(M_PI);
  EXPECT_EQ(p.knife_down(), KnifeId::kSerrated);
  p.arm().set_wrist(M_PI / 2);
  EXPECT_FALSE(p.knife_down().has_value());
  // The edge is below the TCP either way (both knives point radially, the down one at -z).
  p.arm().set_wrist(M_PI);
  EXPECT_LT(p.edge_position().z(), p.arm().position().z() - 0.1);
}

TEST(Plant, PressingDownReadsNegativeFzInTheTaskFrame) {
  Plant p = make_plant();
  p.arm().set_wrist(0.0);
  p.place_edge_above_food(0.0);
  // Tare in free air, then press 1 mm into the food.
  Vec3 tare = Vec3::Zero();
  for (int i = 0; i < 200; ++i) {
    p.step();
    tare += p.sensor_reading().force_n;
  }
  tare /= 200;
  p.arm().set_position(p.arm().position() - Vec3(0, 0, 0.0005));
  Vec3 meas = Vec3::Zero();
  for (int i = 0; i < 200; ++i) {
    p.step();
    meas += p.sensor_reading().force_n;
  }
  meas /= 200;
  const Vec3 task = -(tool_rotation(0.0) * (meas - tare));
  EXPECT_LT(task.z(), -1.0);
  EXPECT_GT(p.contact_force_base().z(), 1.0);  // the food pushes the knife up
}

TEST(SimSensor, GravityDependsOnTheWristAngleAndNoiseHasTheConfiguredSpread) {
  const auto& k = robocut::test::knives();
  SensorParams sp;
  SimSensor s(k, sp, 5);
  const auto g0 = s.gravity_wrench(0.0);
  const auto g1 = s.gravity_wrench(M_PI);
  const double m =
      k.mount_mass_kg + k.get(KnifeId::kFruit).mass_kg + k.get(KnifeId::kSerrated).mass_kg;
  EXPECT_NEAR(g0.force_n.norm(), m * 9.80665, 1e-9);
  EXPECT_GT((g0.torque_nm - g1.torque_nm).norm(), 1e-3);
  double sum = 0, sum2 = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double fx = s.rt_sample(0.0, 0.0, 0.0, 0.001).force_n.x();
    sum += fx;
    sum2 += fx * fx;
  }
  const double var = sum2 / n - (sum / n) * (sum / n);
  // Noise 0.4 N plus quantisation (1/16 N)^2/12 plus a little drift.
  EXPECT_NEAR(std::sqrt(var), 0.4, 0.06);
}

TEST(SimSensor, QuantisesToTheResolutionAndConvertsToCounts) {
  SensorParams sp;
  sp.noise_force_n = 0;
  sp.drift_force_n_sqrt_s = 0;
  SimSensor s(robocut::test::knives(), sp, 1);
  const auto w = s.rt_sample(1.03, 0.0, 0.0, 0.001);
  const double q = w.force_n.x() / sp.resolution_n;
  EXPECT_NEAR(q, std::round(q), 1e-9);
  std::int32_t c[6];
  bool sat = true;
  s.to_counts(w, c, sat);
  EXPECT_FALSE(sat);
  EXPECT_EQ(c[0], static_cast<std::int32_t>(std::lround(w.force_n.x() * 1e6)));
}
