// Simulated wrist F/T sensor. It reads the wrench the environment applies to the tool, in the
// sensor frame, plus gravity of the knives and the mount, a bias with slow drift, white noise and
// count quantisation.
//
// Frames (docs/simulator.md): sensor frame = tool frame; z_s along the tool axis (base +y),
// at wrist 3 = 0 x_s = base x and y_s = base -z. The fruit knife points along +y_s, the serrated
// knife along -y_s, so the knife pointing down is chosen by wrist 3 (0 or pi).
#pragma once

#include <array>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

#include "robocut/common/random.hpp"
#include "robocut/common/types.hpp"
#include "robocut/ft/gravity.hpp"
#include "robocut/sim/food.hpp"

namespace robocut::sim {

struct SensorParams {
  double noise_force_n = 0.4;     ///< white noise sigma per force axis [N]
  double noise_torque_nm = 0.01;  ///< [N m]
  double bias_force_n = 2.0;      ///< initial bias, uniform in +- this [N]
  double bias_torque_nm = 0.1;
  double drift_force_n_sqrt_s = 0.05;  ///< bias random walk [N / sqrt(s)]
  double drift_torque_nm_sqrt_s = 0.002;
  double resolution_n = 1.0 / 16.0;    ///< force quantum of the ADC path [N]
  double resolution_nm = 1.0 / 500.0;  ///< torque quantum [N m]
  double counts_per_force = 1e6;       ///< RDT counts per N
  double counts_per_torque = 1e6;      ///< RDT counts per N m
  double saturation_n = 600.0;         ///< |F| beyond this sets the saturation status
  /// The adapter between flange and sensor: roll, pitch, yaw [deg] (as sensor.mount_rpy_deg).
  /// Readings are in the sensor's own axes, so a clocked sensor reads the same forces on other
  /// channels; robocutd undoes it only when its configuration says the same.
  std::array<double, 3> mount_rpy_deg{0.0, 0.0, 0.0};
};

/// Tool-to-base rotation for a wrist-3 angle (flange facing base +y).
Eigen::Matrix3d tool_rotation(double q6_rad);

class SimSensor {
 public:
  SimSensor(const KnifeLibrary& knives, SensorParams p, std::uint64_t seed);

  /// One sample. (`contact_x_n`, 0, `contact_z_n`) is the contact force of the food on the knife
  /// in base axes, acting at the down knife's edge: it lies in the cutting plane (a lateral push
  /// on the blade is added by the simulated controller). Scalars, not a vector built in memory:
  /// the 1 kHz step passes them in registers. Returns the raw reading in the sensor frame.
  common::Wrench rt_sample(double contact_x_n, double contact_z_n, double q6_rad,
                           double dt) noexcept;
  /// The load the sensor carries (mount and both knives) and its current bias, in the sensor
  /// frame's model: what a perfect calibration (robocut-ft-calib) would find now.
  [[nodiscard]] ft::GravityModel true_gravity_model() const;
  /// The same reading as RDT counts, and whether a channel saturated.
  void to_counts(const common::Wrench& w, std::int32_t counts[6], bool& saturated) const noexcept;
  /// The noiseless, bias-free gravity wrench for a wrist angle (for calibration tests).
  [[nodiscard]] common::Wrench gravity_wrench(double q6_rad) const noexcept;
  /// The same for any tool-to-base rotation (the tool tilted in freedrive), in the tool frame.
  [[nodiscard]] common::Wrench gravity_wrench_at(const Eigen::Matrix3d& r_bt) const noexcept;
  /// A tool-frame wrench in the sensor's own axes (the adapter's rotation).
  [[nodiscard]] common::Wrench to_sensor_axes(const common::Wrench& tool) const noexcept;
  [[nodiscard]] const SensorParams& params() const noexcept { return p_; }
  [[nodiscard]] common::Vec6 bias() const noexcept { return bias_; }

 private:
  void update_pose_cache(double q6) noexcept;

  const KnifeLibrary& knives_;
  SensorParams p_;
  double inv_res_n_, inv_res_nm_;  // 1 / resolution, per force and torque quantum
  common::Rng rng_;
  common::Vec6 bias_;
  // Rotation and gravity only change with wrist 3: recomputed when it moves.
  double cached_q6_ = std::nan("");
  Eigen::Matrix3d r_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d mount_ = Eigen::Matrix3d::Identity();  ///< sensor axes in the tool frame
  bool mounted_ = false;                                 ///< mount_ is not the identity
  common::Wrench gravity_;
  common::Vec3 edge_ = common::Vec3::Zero();
  int drift_count_ = 0;
};

}  // namespace robocut::sim
