// The measurement path: task frame for all six axes, the filter at the source's own rate.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "robocut/control/measurement.hpp"

using namespace robocut;

TEST(Measurement, AllSixAxesRotateIntoTheTaskFrame) {
  control::Measurement m;
  m.design(30, 1000);
  // Sensor x along base -z (a knife mount turned by 90 degrees about base y).
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  m.rt_orient(r);
  const Eigen::Vector3d f_base(1.0, 2.0, 12.0), t_base(0.1, -0.2, 0.3);
  const Eigen::Vector3d fs = r.transpose() * f_base, ts = r.transpose() * t_base;
  const double w[6] = {fs.x(), fs.y(), fs.z(), ts.x(), ts.y(), ts.z()};
  for (int i = 0; i < 200; ++i) m.rt_push(w);
  // The tool's push on the food is minus what the food does to the sensor.
  EXPECT_NEAR(m.wrench()[0], -1.0, 1e-9);
  EXPECT_NEAR(m.wrench()[1], -2.0, 1e-9);
  EXPECT_NEAR(m.wrench()[2], -12.0, 1e-9);
  EXPECT_NEAR(m.wrench()[3], -0.1, 1e-9);
  EXPECT_NEAR(m.wrench()[4], 0.2, 1e-9);
  EXPECT_NEAR(m.wrench()[5], -0.3, 1e-9);
  EXPECT_EQ(m.samples(), 200U);
}

TEST(Measurement, TheCutoffHoldsAtTheSourcesRate) {
  // A 30 Hz cutoff must be 30 Hz whether the sensor streams at 1 kHz or 7 kHz.
  for (double fs : {1000.0, 7000.0}) {
    control::Measurement m;
    m.design(30, fs);
    double peak = 0;
    for (int i = 0; i < static_cast<int>(fs); ++i) {
      const double v = std::sin(2 * M_PI * 30.0 * i / fs);
      const double w[6] = {0, 0, v, 0, 0, 0};
      m.rt_push(w);
      if (i > fs / 2) peak = std::max(peak, std::abs(m.wrench()[2]));
    }
    EXPECT_NEAR(peak, std::sqrt(0.5), 0.02) << fs;  // -3 dB
  }
}
