#include "robocut/control/butterworth.hpp"

#include <gtest/gtest.h>

#include <cmath>

using robocut::control::Butterworth2;

TEST(Butterworth2, HasUnitDcGain) {
  Butterworth2 f(30, 1000);
  f.reset(0);
  double y = 0;
  for (int i = 0; i < 2000; ++i) y = f.rt_step(5.0);
  EXPECT_NEAR(y, 5.0, 1e-9);
  EXPECT_NEAR(f.gain_at(0, 1000), 1.0, 1e-12);
}

TEST(Butterworth2, IsThreeDecibelsDownExactlyAtTheCutoffThanksToPrewarping) {
  for (double fc : {10.0, 30.0, 200.0, 400.0}) {
    Butterworth2 f(fc, 1000);
    EXPECT_NEAR(20 * std::log10(f.gain_at(fc, 1000)), -3.0103, 1e-3) << fc;
  }
}

TEST(Butterworth2, MeasuredSineResponseMatchesTheDesign) {
  // Filter a 30 Hz sine at 1 kHz and measure the steady amplitude.
  Butterworth2 f(30, 1000);
  f.reset(0);
  double peak = 0;
  for (int i = 0; i < 5000; ++i) {
    const double y = f.rt_step(std::sin(2 * M_PI * 30 * i / 1000.0));
    if (i > 3000) peak = std::max(peak, std::abs(y));
  }
  EXPECT_NEAR(peak, std::sqrt(0.5), 0.01);
}

TEST(Butterworth2, RollsOffAtFortyDecibelsPerDecade) {
  Butterworth2 f(10, 1000);
  EXPECT_NEAR(20 * std::log10(f.gain_at(100, 1000)), -40, 1.5);
}

TEST(Butterworth2, ResetStartsInSteadyState) {
  Butterworth2 f(30, 1000);
  f.reset(-7.5);
  EXPECT_NEAR(f.rt_step(-7.5), -7.5, 1e-12);
  EXPECT_NEAR(f.rt_step(-7.5), -7.5, 1e-12);
}
