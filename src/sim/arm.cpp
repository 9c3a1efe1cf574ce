#include "robocut/sim/arm.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "robocut/sim/sensor.hpp"  // tool_rotation

namespace robocut::sim {

using common::Vec3;

void KinematicArm::set_position(const Vec3& pos) noexcept {
  pos_ = pos;
  vel_.setZero();
  v_cmd_.setZero();
  mode_ = ArmMode::kIdle;
}

void KinematicArm::command_velocity(const Vec3& v, double accel) noexcept {
  v_cmd_ = v;
  accel_ = std::min(std::max(accel, 1e-3), p_.max_accel_mps2);
  mode_ = ArmMode::kVelocity;
}

void KinematicArm::command_move(const Vec3& target, double speed, double accel) noexcept {
  move_target_ = target;
  move_speed_ = std::max(speed, 1e-4);
  accel_ = std::min(std::max(accel, 1e-3), p_.max_accel_mps2);
  move_speed_now_ = vel_.norm();
  mode_ = ArmMode::kLinearMove;
}

bool KinematicArm::command_wrist(double q6) noexcept {
  if (q6 < p_.wrist_min_rad || q6 > p_.wrist_max_rad) return false;
  q6_target_ = q6;
  vel_.setZero();
  v_cmd_.setZero();
  mode_ = ArmMode::kWristMove;
  return true;
}

bool KinematicArm::motion_done() const noexcept {
  switch (mode_) {
    case ArmMode::kLinearMove:
      return (move_target_ - pos_).norm() < 1e-6 && vel_.norm() < 1e-6;
    case ArmMode::kWristMove:
      return std::abs(q6_ - q6_target_) < 1e-6;
    default:
      return true;
  }
}

void KinematicArm::step(double dt) noexcept {
  q6_speed_ = 0;
  switch (mode_) {
    case ArmMode::kIdle:
      vel_.setZero();
      break;
    case ArmMode::kVelocity: {
      // First-order lag toward the command, then the acceleration limit.
      if (dt != lag_dt_) {
        lag_dt_ = dt;
        lag_gain_ = std::min(dt / p_.lag_s, 1.0);
      }
      Vec3 dv = (v_cmd_ - vel_) * lag_gain_;
      const double dv_max = accel_ * dt;
      const double n2 = dv.squaredNorm();
      if (n2 > dv_max * dv_max) dv *= dv_max / std::sqrt(n2);
      vel_ += dv;
      pos_ += vel_ * dt;
      break;
    }
    case ArmMode::kLinearMove: {
      const Vec3 to = move_target_ - pos_;
      const double dist = to.norm();
      if (dist < 1e-7) {
        pos_ = move_target_;
        vel_.setZero();
        move_speed_now_ = 0;
        break;
      }
      // Trapezoid: accelerate to the cruise speed, brake so as to stop at the target.
      const double v_brake = std::sqrt(2.0 * accel_ * dist);
      double v = std::min({move_speed_, v_brake, move_speed_now_ + accel_ * dt});
      double stepd = v * dt;
      if (stepd >= dist) {
        pos_ = move_target_;
        vel_.setZero();
        move_speed_now_ = 0;
      } else {
        vel_ = to / dist * v;
        pos_ += vel_ * dt;
        move_speed_now_ = v;
      }
      break;
    }
    case ArmMode::kWristMove: {
      const double err = q6_target_ - q6_;
      const double dq = std::clamp(err, -p_.wrist_speed_rps * dt, p_.wrist_speed_rps * dt);
      q6_ += dq;
      q6_speed_ = dq / dt;
      if (dq != 0) orient();
      break;
    }
  }
}

common::Vec6 KinematicArm::joints() const noexcept {
  common::Vec6 q;
  // A typical table-top cutting configuration of a UR5e, wrist 3 from the simulation.
  q << 1.5708, -1.9, 1.9, -1.5708, -1.5708, q6_;
  return q;
}

void KinematicArm::orient() noexcept {
  // Tool axis z_t along base +y; at q6 = 0, x_t = base x and y_t = base -z. Wrist 3 turns the
  // tool about z_t. Computed when q6 changes (a knife switch), not for every pose read.
  const Eigen::AngleAxisd aa(tool_rotation(q6_));
  rotvec_ = aa.axis() * aa.angle();
}

}  // namespace robocut::sim
