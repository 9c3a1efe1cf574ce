// The paper's low-level cutting controller, stepped at the control rate (100 Hz default):
//  z: PID on e = Fz_measured - Fz_target (task frame: pressing down reads negative), output the
//     commanded downward speed, with velocity and acceleration limits, anti-windup and the
//     derivative taken on the low-passed measurement;
//  x: position control tracking a triangle wave at the sawing speed Vs~, within +-amplitude.
// Pure and allocation-free: the same object runs in the daemon, in lockstep and in replay.
#pragma once

#include <cstdint>

#include "robocut/common/config.hpp"

namespace robocut::control {

/// The built-in [control] defaults: the one place ControllerParams' defaults come from (the
/// shipped robocut.toml is checked against the same structs,
/// Config.ShippedFileEqualsBuiltInDefaults).
inline constexpr common::ControlConfig kControlDefaults{};

struct ControllerParams {
  double kp = kControlDefaults.pid.kp;  ///< see ForcePidConfig
  double ki = kControlDefaults.pid.ki;
  double kd = kControlDefaults.pid.kd;
  double derivative_cutoff_hz = kControlDefaults.pid.derivative_cutoff_hz;
  double integral_limit_mps = kControlDefaults.pid.integral_limit_mps;
  double max_speed_z_mps = kControlDefaults.max_speed_z_mps;
  double max_accel_z_mps2 = kControlDefaults.max_accel_z_mps2;
  double max_speed_x_mps = kControlDefaults.max_speed_x_mps;
  double max_accel_x_mps2 = kControlDefaults.max_accel_x_mps2;
  double saw_amplitude_m = kControlDefaults.saw.amplitude_m;
  double saw_kp_per_s = kControlDefaults.saw.kp_per_s;
  double fz_min_n = kControlDefaults.target_force_min_n;  ///< Fz~ bounds
  double fz_max_n = kControlDefaults.target_force_max_n;
  double vs_max_mps = kControlDefaults.saw_speed_max_cm_s * 0.01;  ///< Vs~ bound

  static ControllerParams from_config(const common::ControlConfig& c);
  bool operator==(const ControllerParams&) const = default;
};

/// Set-points from the policy, operator or trial-cut spec.
struct SetPoints {
  double fz_target_n = 0;  ///< Fz~ [N], in [fz_min, fz_max]
  double vs_mps = 0;       ///< Vs~ [m/s], in [0, vs_max]
};

struct ControllerInput {
  double fz_n = 0;  ///< measured vertical force, task frame (pressing down < 0) [N]
  double x_m = 0;   ///< TCP x, base frame [m] (the sawing centre is set by reset())
};

struct ControllerOutput {
  double vz_mps = 0;       ///< commanded TCP velocity, base z (up positive) [m/s]
  double vx_mps = 0;       ///< commanded TCP velocity, base x [m/s]
  double fz_target_n = 0;  ///< set-point actually applied (after clamping)
  double vs_mps = 0;
  double x_ref_m = 0;           ///< sawing reference position
  std::uint32_t limits = 0;     ///< common::LimitFlag bits raised this tick
  std::uint32_t reversals = 0;  ///< sawing direction reversals since reset (2 = one stroke)
};

class CuttingController {
 public:
  explicit CuttingController(const ControllerParams& p) : p_(p) {}

  /// Start a cut: integrator and filters cleared, sawing reference at `x_m` moving +x, the
  /// commanded velocity assumed to be `vz_mps` / `vx_mps` (for a bumpless start).
  void reset(double x_m, double fz_measured_n, double vz_mps = 0, double vx_mps = 0) noexcept;
  /// One control tick of length `dt_s`. RT-safe.
  ControllerOutput rt_step(const SetPoints& sp, const ControllerInput& in, double dt_s) noexcept;

  [[nodiscard]] const ControllerParams& params() const noexcept { return p_; }
  [[nodiscard]] double integral_mps() const noexcept { return integ_; }

 private:
  ControllerParams p_;
  double integ_ = 0;
  double fz_filt_ = 0;
  // The derivative filter's smoothing factor for the last tick length (an exp per tick
  // otherwise; the tick length is constant in lockstep and nearly so on the arm).
  double filt_dt_ = -1, filt_a_ = 0;
  double vz_prev_ = 0, vx_prev_ = 0;
  double x_center_ = 0, x_ref_ = 0;
  int dir_ = 1;
  std::uint32_t reversals_ = 0;
};

}  // namespace robocut::control
