// Gravity compensation of the knife mount: a static load of mass m at centre of mass c (sensor
// frame) plus force and torque biases. Calibrated from N static poses by robust least squares
// (Ceres), applied online with the current sensor orientation from the robot state.
//
// Model (sensor reads the environment's wrench on the tool plus the load):
//   F = m g_s + F_b,   T = c x (m g_s) + T_b,   g_s = R_bs^T (0, 0, -9.80665)
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "robocut/common/types.hpp"

namespace robocut::ft {

struct GravityModel {
  double mass_kg = 0;
  common::Vec3 com_m = common::Vec3::Zero();
  common::Vec3 force_bias_n = common::Vec3::Zero();
  common::Vec3 torque_bias_nm = common::Vec3::Zero();

  /// Load wrench (gravity + bias) the sensor reads at orientation R_bs (sensor-to-base).
  [[nodiscard]] common::Wrench load(const Eigen::Matrix3d& r_bs) const noexcept;
  /// Contact wrench: the reading minus the load. RT-safe.
  [[nodiscard]] common::Wrench rt_compensate(const common::Wrench& reading,
                                             const Eigen::Matrix3d& r_bs) const noexcept;

  /// TOML text for robocut.toml's sensor.gravity_file.
  [[nodiscard]] std::string to_toml(double residual_force_rms, double residual_torque_rms,
                                    int poses) const;
  /// Load such a file; throws ConfigError / IoError naming the file and key.
  static GravityModel load(const std::string& path);
};

struct CalibrationPose {
  Eigen::Matrix3d r_bs = Eigen::Matrix3d::Identity();  ///< sensor orientation in the base frame
  common::Wrench reading;                              ///< mean static reading at that pose
};

struct CalibrationResult {
  GravityModel model;
  double force_rms_n = 0;  ///< residual RMS over all poses and axes
  double torque_rms_nm = 0;
  std::vector<double> pose_residual;  ///< per pose, |force residual| [N]
  int iterations = 0;
  bool converged = false;
};

/// Robust (Cauchy loss) least squares over the poses (library robocut_ft_calib: Ceres). Throws
/// UsageError if fewer than 3 poses or the gravity directions do not span 3-D (the mass and centre
/// of mass are then unobservable).
/// `max_iterations`: the solver's limit (converged is false when it ran out).
CalibrationResult calibrate_gravity(const std::vector<CalibrationPose>& poses,
                                    int max_iterations = 200);

/// Gravity (0, 0, -g) in the sensor frame at orientation R_bs.
Eigen::Vector3d gravity_in_sensor(const Eigen::Matrix3d& r_bs);

/// Rotation matrix of a UR rotation vector (axis * angle).
Eigen::Matrix3d rotvec_to_matrix(const common::Vec3& rv);

}  // namespace robocut::ft
