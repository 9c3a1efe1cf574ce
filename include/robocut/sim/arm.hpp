// Kinematic UR5e TCP: tracks a commanded tool velocity (speedl) through a first-order lag with an
// acceleration limit, performs linear point-to-point moves with a trapezoidal profile, and turns
// wrist 3. Joints 1-5 are held at a nominal cutting configuration (no inverse kinematics: the
// cutting motions are small translations); wrist 3 is simulated for the knife switch.
#pragma once

#include "robocut/common/types.hpp"

namespace robocut::sim {

struct ArmParams {
  double lag_s = 0.025;           ///< velocity lag tau [s] (UR speedl response)
  double max_accel_mps2 = 2.5;    ///< hard acceleration cap of the arm
  double wrist_speed_rps = 1.0;   ///< wrist 3 speed for the knife switch [rad/s]
  double wrist_min_rad = -6.283;  ///< wrist 3 joint range (UR5e: +-360 deg)
  double wrist_max_rad = 6.283;
};

enum class ArmMode { kIdle, kVelocity, kLinearMove, kWristMove };

class KinematicArm {
 public:
  explicit KinematicArm(ArmParams p = {}) : p_(p) { orient(); }

  /// Place the TCP (no motion); velocity zero.
  void set_position(const common::Vec3& pos_m) noexcept;
  void set_wrist(double q6_rad) noexcept {
    q6_ = q6_target_ = q6_rad;
    orient();
  }

  /// speedl: track `v_mps` with acceleration up to `accel_mps2`.
  void command_velocity(const common::Vec3& v_mps, double accel_mps2) noexcept;
  /// Linear move to `target_m` at `speed_mps` with `accel_mps2`.
  void command_move(const common::Vec3& target_m, double speed_mps, double accel_mps2) noexcept;
  /// Turn wrist 3 to `q6_rad` (false if outside the joint range: nothing happens).
  bool command_wrist(double q6_rad) noexcept;
  /// Decelerate to rest (stopl).
  void command_stop(double accel_mps2) noexcept {
    command_velocity(common::Vec3::Zero(), accel_mps2);
  }

  void step(double dt) noexcept;

  [[nodiscard]] const common::Vec3& position() const noexcept { return pos_; }
  [[nodiscard]] const common::Vec3& velocity() const noexcept { return vel_; }
  [[nodiscard]] double wrist() const noexcept { return q6_; }
  [[nodiscard]] double wrist_speed() const noexcept { return q6_speed_; }
  [[nodiscard]] ArmMode mode() const noexcept { return mode_; }
  /// A move or wrist turn has finished (or none was commanded).
  [[nodiscard]] bool motion_done() const noexcept;
  /// Joint positions (rad): nominal for joints 1-5, wrist 3 simulated.
  [[nodiscard]] common::Vec6 joints() const noexcept;
  /// TCP pose: flange facing base +y (tool axis horizontal), turned by wrist 3.
  [[nodiscard]] common::Pose pose() const noexcept { return {pos_, rotvec_}; }
  [[nodiscard]] const ArmParams& params() const noexcept { return p_; }

 private:
  ArmParams p_;
  ArmMode mode_ = ArmMode::kIdle;
  common::Vec3 pos_ = common::Vec3::Zero();
  common::Vec3 vel_ = common::Vec3::Zero();
  common::Vec3 v_cmd_ = common::Vec3::Zero();
  double accel_ = 0.5;
  common::Vec3 move_target_ = common::Vec3::Zero();
  double move_speed_ = 0.05;
  double move_speed_now_ = 0;
  double q6_ = 0, q6_target_ = 0, q6_speed_ = 0;
  common::Vec3 rotvec_ = common::Vec3::Zero();  // the tool's rotation vector at q6_ (orient())
  void orient() noexcept;
  double lag_dt_ = -1, lag_gain_ = 0;  // min(dt / lag, 1) for the last dt
};

}  // namespace robocut::sim
