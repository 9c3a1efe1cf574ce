// Where the sensor is: the frames between the robot's base and the F/T sensor (docs/protocols.md,
// "Frames").
//
//   base --(actual_TCP_pose)--> TCP --(tcp_offset^-1)--> flange --(sensor.mount_*)--> sensor
//
// The controller reports the TCP in the base frame and the TCP in the flange frame (its
// configured tool offset); the adapter between flange and sensor is configured here
// (sensor.mount_rpy_deg, sensor.mount_offset_m). One function gives the sensor's orientation and
// the lever from the TCP to the sensor origin, for the control step's task frame and for the
// source's gravity compensation alike. RT-safe.
#pragma once

#include <Eigen/Core>

#include "robocut/common/config.hpp"
#include "robocut/common/robot_feedback.hpp"

namespace robocut::control {

struct SensorMount {
  Eigen::Matrix3d r_fs = Eigen::Matrix3d::Identity();  ///< sensor axes in the flange frame
  Eigen::Vector3d p_fs = Eigen::Vector3d::Zero();      ///< sensor origin in the flange frame [m]
  static SensorMount from_config(const common::SensorConfig& s);
};

/// R = Rz(yaw) Ry(pitch) Rx(roll), angles in degrees.
Eigen::Matrix3d rpy_deg_matrix(double roll, double pitch, double yaw) noexcept;
/// Rotation matrix of a UR rotation vector (axis * angle).
Eigen::Matrix3d rotvec_matrix(const double rv[3]) noexcept;

struct SensorPose {
  Eigen::Matrix3d r_bs = Eigen::Matrix3d::Identity();  ///< sensor to base
  Eigen::Vector3d lever_b = Eigen::Vector3d::Zero();   ///< TCP to sensor origin, base frame [m]
};

/// The sensor's pose from one robot state.
SensorPose sensor_pose(const common::RobotFeedback& f, const SensorMount& m) noexcept;

/// sensor_pose() for a stream of robot states: recomputed only when the TCP orientation or the
/// tool offset changes (while cutting the arm translates; the wrist turns for a knife switch).
/// The result is the one sensor_pose() gives for the same state; one cache serves one mount
/// (the mount is not part of the key). RT-safe.
class SensorPoseCache {
 public:
  const SensorPose& rt_update(const common::RobotFeedback& f, const SensorMount& m) noexcept;

 private:
  double key_[9] = {};
  bool valid_ = false;
  SensorPose pose_;
};

}  // namespace robocut::control
