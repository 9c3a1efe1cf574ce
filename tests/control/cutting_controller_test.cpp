#include "robocut/control/cutting_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "robocut/common/fault.hpp"

using namespace robocut::control;
using namespace robocut::common;

namespace {
ControllerParams params() {
  ControllerParams p;
  p.kp = 0.002;
  p.ki = 0.004;
  p.kd = 0;
  p.max_speed_z_mps = 0.02;
  p.max_accel_z_mps2 = 100;  // out of the way unless a test wants it
  p.max_accel_x_mps2 = 100;
  return p;
}
constexpr double kDt = 0.01;
}  // namespace

TEST(CuttingController, ItsDefaultParametersAreTheBuiltInControlConfigs) {
  // One source for the defaults: a controller built without a configuration behaves as one
  // built from an empty robocut.toml.
  EXPECT_EQ(ControllerParams{}, ControllerParams::from_config(ControlConfig{}));
  ControlConfig changed;
  changed.max_speed_z_mps = 0.02;
  EXPECT_NE(ControllerParams{}, ControllerParams::from_config(changed));
  EXPECT_DOUBLE_EQ(ControllerParams{}.vs_max_mps, ControlConfig{}.saw_speed_max_cm_s * 0.01);
}

TEST(CuttingController, PushesDownWhenTheMeasuredForceIsWeakerThanTheTarget) {
  CuttingController c(params());
  c.reset(0, 0);
  const auto out = c.rt_step({-10, 0}, {-2, 0}, kDt);  // e = -2 - (-10) = 8 N
  EXPECT_LT(out.vz_mps, 0.0);                          // down
  EXPECT_NEAR(out.vz_mps, -(0.002 * 8 + 0.004 * 8 * kDt), 1e-12);
}

TEST(CuttingController, BacksOffWhenPressingHarderThanTheTarget) {
  CuttingController c(params());
  c.reset(0, 0);
  const auto out = c.rt_step({-10, 0}, {-15, 0}, kDt);
  EXPECT_GT(out.vz_mps, 0.0);
}

TEST(CuttingController, ClampsSetPointsWithAFlagNeverSilently) {
  CuttingController c(params());
  c.reset(0, 0);
  auto out = c.rt_step({-45, 0.03}, {0, 0}, kDt);
  EXPECT_EQ(out.fz_target_n, -30.0);
  EXPECT_EQ(out.vs_mps, 0.02);
  EXPECT_NE(out.limits & kLimitTargetForce, 0U);
  EXPECT_NE(out.limits & kLimitSawSpeed, 0U);
  out = c.rt_step({-10, 0.01}, {-10, 0}, kDt);
  EXPECT_EQ(out.limits & (kLimitTargetForce | kLimitSawSpeed), 0U);
  out = c.rt_step({std::nan(""), -1}, {-10, 0}, kDt);  // NaN target is clamped and flagged
  EXPECT_EQ(out.fz_target_n, -30.0);
  EXPECT_EQ(out.vs_mps, 0.0);
  EXPECT_NE(out.limits & kLimitTargetForce, 0U);
}

TEST(CuttingController, VelocityAndAccelerationLimitsRaiseFlags) {
  auto p = params();
  p.max_accel_z_mps2 = 0.5;
  CuttingController c(p);
  c.reset(0, 0);
  auto out = c.rt_step({-30, 0}, {0, 0}, kDt);
  EXPECT_NEAR(out.vz_mps, -0.005, 1e-12);  // 0.5 m/s^2 * 10 ms
  EXPECT_NE(out.limits & kLimitAccelZ, 0U);
  for (int i = 0; i < 10; ++i) out = c.rt_step({-30, 0}, {0, 0}, kDt);
  EXPECT_NEAR(out.vz_mps, -0.02, 1e-12);
  EXPECT_NE(out.limits & kLimitVelocityZ, 0U);
}

TEST(CuttingController, AntiWindupFreezesTheIntegratorWhileSaturated) {
  CuttingController c(params());
  c.reset(0, 0);
  // Free fall towards the food: saturated at max speed for 5 s; the integrator must not grow.
  for (int i = 0; i < 500; ++i) c.rt_step({-30, 0}, {0, 0}, kDt);
  EXPECT_LT(std::abs(c.integral_mps()), 0.004 * 30 * kDt * 2);
  // Contact at exactly the target: the output returns to zero quickly (no wound-up integral).
  ControllerOutput out;
  for (int i = 0; i < 5; ++i) out = c.rt_step({-30, 0}, {-30, 0}, kDt);
  EXPECT_LT(std::abs(out.vz_mps), 0.002);
}

TEST(CuttingController, IntegratorRemovesSteadyStateError) {
  // Stuck on a hard food: the plant is a spring k = 20 kN/m; force follows the target.
  CuttingController c(params());
  c.reset(0, 0);
  double z = 0, f = 0;
  for (int i = 0; i < 2000; ++i) {
    const auto out = c.rt_step({-12, 0}, {f, 0}, kDt);
    z += out.vz_mps * kDt;
    f = z < 0 ? 20000 * z : 0;  // pressing down: negative force
  }
  EXPECT_NEAR(f, -12.0, 0.05);
}

TEST(CuttingController, SawsBackAndForthWithinTheAmplitudeAtTheCommandedSpeed) {
  CuttingController c(params());
  c.reset(0.1, 0);
  double x = 0.1, xmin = 1, xmax = -1;
  ControllerOutput out;
  for (int i = 0; i < 800; ++i) {  // 8 s at 2 cm/s: two full strokes of 4 s
    out = c.rt_step({-10, 0.02}, {-10, x}, kDt);
    x += out.vx_mps * kDt;
    xmin = std::min(xmin, out.x_ref_m);
    xmax = std::max(xmax, out.x_ref_m);
  }
  EXPECT_NEAR(xmax, 0.12, 1e-9);
  EXPECT_NEAR(xmin, 0.08, 1e-9);
  EXPECT_EQ(out.reversals, 4U);  // 2 per back-and-forth stroke
  EXPECT_NEAR(x, out.x_ref_m, 0.002);
}

TEST(CuttingController, ZeroSawSpeedHoldsPosition) {
  CuttingController c(params());
  c.reset(0.0, 0);
  double x = 0;
  for (int i = 0; i < 300; ++i) {
    const auto out = c.rt_step({-10, 0.0}, {-5, x}, kDt);
    x += out.vx_mps * kDt;
  }
  EXPECT_NEAR(x, 0.0, 1e-12);
}
