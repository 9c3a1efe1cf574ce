#include "robocut/control/sensor_frame.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>

namespace robocut::control {

Eigen::Matrix3d rpy_deg_matrix(double roll, double pitch, double yaw) noexcept {
  const double k = M_PI / 180.0;
  return (Eigen::AngleAxisd(yaw * k, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch * k, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll * k, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Matrix3d rotvec_matrix(const double rv[3]) noexcept {
  const Eigen::Vector3d r(rv[0], rv[1], rv[2]);
  const double angle = r.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
}

SensorMount SensorMount::from_config(const common::SensorConfig& s) {
  SensorMount m;
  m.r_fs = rpy_deg_matrix(s.mount_rpy_deg[0], s.mount_rpy_deg[1], s.mount_rpy_deg[2]);
  m.p_fs = Eigen::Vector3d(s.mount_offset_m[0], s.mount_offset_m[1], s.mount_offset_m[2]);
  return m;
}

SensorPose sensor_pose(const common::RobotFeedback& f, const SensorMount& m) noexcept {
  const Eigen::Matrix3d r_bt = rotvec_matrix(f.tcp_pose + 3);
  const Eigen::Matrix3d r_ft = rotvec_matrix(f.tcp_offset + 3);
  const Eigen::Vector3d p_ft(f.tcp_offset[0], f.tcp_offset[1], f.tcp_offset[2]);
  const Eigen::Matrix3d r_bf = r_bt * r_ft.transpose();
  SensorPose p;
  p.r_bs = r_bf * m.r_fs;
  p.lever_b = r_bf * (m.p_fs - p_ft);
  return p;
}

const SensorPose& SensorPoseCache::rt_update(const common::RobotFeedback& f,
                                             const SensorMount& m) noexcept {
  // What sensor_pose() reads: the TCP's rotation vector and the whole tool offset, compared bit
  // for bit (0.0 and -0.0 are different inputs; the same bits always give the same pose).
  const double key[9] = {f.tcp_pose[3],   f.tcp_pose[4],   f.tcp_pose[5],
                         f.tcp_offset[0], f.tcp_offset[1], f.tcp_offset[2],
                         f.tcp_offset[3], f.tcp_offset[4], f.tcp_offset[5]};
  if (!valid_ || std::memcmp(key, key_, sizeof key) != 0) {
    std::memcpy(key_, key, sizeof key);
    pose_ = sensor_pose(f, m);
    valid_ = true;
  }
  return pose_;
}

}  // namespace robocut::control
