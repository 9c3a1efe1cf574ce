#include "robocut/control/cutting_controller.hpp"

#include <algorithm>
#include <cmath>

#include "robocut/common/fault.hpp"

namespace robocut::control {

using common::kLimitAccelX;
using common::kLimitAccelZ;
using common::kLimitIntegrator;
using common::kLimitSawSpeed;
using common::kLimitTargetForce;
using common::kLimitVelocityX;
using common::kLimitVelocityZ;

ControllerParams ControllerParams::from_config(const common::ControlConfig& c) {
  ControllerParams p;
  p.kp = c.pid.kp;
  p.ki = c.pid.ki;
  p.kd = c.pid.kd;
  p.derivative_cutoff_hz = c.pid.derivative_cutoff_hz;
  p.integral_limit_mps = c.pid.integral_limit_mps;
  p.max_speed_z_mps = c.max_speed_z_mps;
  p.max_accel_z_mps2 = c.max_accel_z_mps2;
  p.max_speed_x_mps = c.max_speed_x_mps;
  p.max_accel_x_mps2 = c.max_accel_x_mps2;
  p.saw_amplitude_m = c.saw.amplitude_m;
  p.saw_kp_per_s = c.saw.kp_per_s;
  p.fz_min_n = c.target_force_min_n;
  p.fz_max_n = c.target_force_max_n;
  p.vs_max_mps = c.saw_speed_max_cm_s * 0.01;
  return p;
}

void CuttingController::reset(double x_m, double fz_measured_n, double vz, double vx) noexcept {
  integ_ = 0;
  fz_filt_ = fz_measured_n;
  vz_prev_ = vz;
  vx_prev_ = vx;
  x_center_ = x_m;
  x_ref_ = x_m;
  dir_ = 1;
  reversals_ = 0;
}

namespace {
/// Clamp `v` to [-vmax, vmax] and its change from `prev` to amax * dt; raise flags.
double limit(double v, double prev, double vmax, double amax, double dt, std::uint32_t& flags,
             std::uint32_t vflag, std::uint32_t aflag) noexcept {
  if (v > vmax) {
    v = vmax;
    flags |= vflag;
  } else if (v < -vmax) {
    v = -vmax;
    flags |= vflag;
  }
  const double dv = amax * dt;
  if (v > prev + dv) {
    v = prev + dv;
    flags |= aflag;
  } else if (v < prev - dv) {
    v = prev - dv;
    flags |= aflag;
  }
  return v;
}
}  // namespace

ControllerOutput CuttingController::rt_step(const SetPoints& sp, const ControllerInput& in,
                                            double dt) noexcept {
  ControllerOutput out;
  std::uint32_t flags = 0;

  // Set-points are clamped with a flag, never silently.
  double fz_t = sp.fz_target_n;
  if (!(fz_t >= p_.fz_min_n)) {
    fz_t = p_.fz_min_n;
    flags |= kLimitTargetForce;
  } else if (fz_t > p_.fz_max_n) {
    fz_t = p_.fz_max_n;
    flags |= kLimitTargetForce;
  }
  double vs = sp.vs_mps;
  if (!(vs >= 0.0)) {
    vs = 0.0;
    flags |= kLimitSawSpeed;
  } else if (vs > p_.vs_max_mps) {
    vs = p_.vs_max_mps;
    flags |= kLimitSawSpeed;
  }

  // ---- z: PID, output = downward speed u; base velocity is -u.
  const double e = in.fz_n - fz_t;
  // Derivative on the low-passed measurement (the set-point steps every 100 ms and must not kick).
  if (dt != filt_dt_) {
    filt_dt_ = dt;
    filt_a_ = 1.0 - std::exp(-2.0 * M_PI * p_.derivative_cutoff_hz * dt);
  }
  const double a = filt_a_;
  const double filt_prev = fz_filt_;
  fz_filt_ += a * (in.fz_n - fz_filt_);
  const double dmeas = (fz_filt_ - filt_prev) / dt;

  const double u_pd = p_.kp * e + p_.kd * dmeas;
  double integ = integ_ + p_.ki * e * dt;
  if (integ > p_.integral_limit_mps) {
    integ = p_.integral_limit_mps;
    flags |= kLimitIntegrator;
  } else if (integ < -p_.integral_limit_mps) {
    integ = -p_.integral_limit_mps;
    flags |= kLimitIntegrator;
  }
  const double u_raw = u_pd + integ;
  std::uint32_t zflags = 0;
  const double vz = limit(-u_raw, vz_prev_, p_.max_speed_z_mps, p_.max_accel_z_mps2, dt, zflags,
                          kLimitVelocityZ, kLimitAccelZ);
  // Anti-windup by conditional integration: keep the new integral only if the output is not
  // saturated in the direction the error pushes it.
  const bool saturated = zflags != 0 && std::abs(-vz - u_raw) > 1e-12 && (e * (u_raw - -vz) > 0);
  if (!saturated) integ_ = integ;
  flags |= zflags;
  vz_prev_ = vz;

  // ---- x: triangle reference at vs within +-amplitude around the centre, P tracking.
  double ff = 0;
  if (vs > 0) {
    x_ref_ += dir_ * vs * dt;
    const double hi = x_center_ + p_.saw_amplitude_m;
    const double lo = x_center_ - p_.saw_amplitude_m;
    if (x_ref_ >= hi) {
      x_ref_ = hi - (x_ref_ - hi);
      dir_ = -1;
      ++reversals_;
    } else if (x_ref_ <= lo) {
      x_ref_ = lo + (lo - x_ref_);
      dir_ = 1;
      ++reversals_;
    }
    ff = dir_ * vs;
  }
  const double vx_raw = ff + p_.saw_kp_per_s * (x_ref_ - in.x_m);
  const double vx = limit(vx_raw, vx_prev_, p_.max_speed_x_mps, p_.max_accel_x_mps2, dt, flags,
                          kLimitVelocityX, kLimitAccelX);
  vx_prev_ = vx;

  out.vz_mps = vz;
  out.vx_mps = vx;
  out.fz_target_n = fz_t;
  out.vs_mps = vs;
  out.x_ref_m = x_ref_;
  out.limits = flags;
  out.reversals = reversals_;
  return out;
}

}  // namespace robocut::control
