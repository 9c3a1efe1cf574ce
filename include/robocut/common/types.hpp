// Physical types shared by every module. SI units throughout.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace robocut::common {

using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;

/// Force [N] and torque [N m], in the frame named by whoever holds it (sensor or base).
struct Wrench {
  Vec3 force_n = Vec3::Zero();    ///< [N]
  Vec3 torque_nm = Vec3::Zero();  ///< [N m]

  [[nodiscard]] Vec6 as_vector() const {
    Vec6 v;
    v << force_n, torque_nm;
    return v;
  }
  static Wrench from_vector(const Vec6& v) { return {v.head<3>(), v.tail<3>()}; }
  [[nodiscard]] bool all_finite() const { return force_n.allFinite() && torque_nm.allFinite(); }
};

/// Linear [m/s] and angular [rad/s] velocity of the TCP in the base frame.
struct Twist {
  Vec3 linear_mps = Vec3::Zero();   ///< [m/s]
  Vec3 angular_rps = Vec3::Zero();  ///< [rad/s]

  [[nodiscard]] Vec6 as_vector() const {
    Vec6 v;
    v << linear_mps, angular_rps;
    return v;
  }
  static Twist from_vector(const Vec6& v) { return {v.head<3>(), v.tail<3>()}; }
};

/// TCP pose as UR reports it: position [m] and a rotation vector (axis * angle) [rad].
struct Pose {
  Vec3 position_m = Vec3::Zero();  ///< [m]
  Vec3 rotvec_rad = Vec3::Zero();  ///< axis-angle [rad]

  [[nodiscard]] Vec6 as_vector() const {
    Vec6 v;
    v << position_m, rotvec_rad;
    return v;
  }
  static Pose from_vector(const Vec6& v) { return {v.head<3>(), v.tail<3>()}; }
};

}  // namespace robocut::common
