// The control step's measurement path, one object for every driver (daemon, lockstep, the
// learner's training): conditioned samples from the F/T source (sensor frame; rejected, tared and
// gravity-compensated by the source's conditioning stage, ft/conditioner.hpp) rotated into the
// task frame, low-passed per axis, decimated to the control tick.
//
// Task frame: base axes, the wrench the tool applies to the food (f_task = -R_bs f_sensor;
// torques moved to the TCP): pressing down reads negative Fz. R_bs from control/sensor_frame.hpp.
// Filter: a 2nd-order Butterworth per axis, designed at the source's sample rate (its measured rate
// when known), so the cutoff is what the configuration says at any sensor rate. Decimation: the
// control tick reads the newest filter output. The six filters share one design: their states sit
// side by side and one loop steps them (the arithmetic of Butterworth2::rt_step, per axis).
// RT-safe, allocation-free.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "robocut/control/butterworth.hpp"

namespace robocut::control {

class Measurement {
 public:
  /// Filter `cutoff_hz` at `sample_hz` (clamped below Nyquist). Clears the filter state.
  void design(double cutoff_hz, double sample_hz) noexcept;
  /// The sensor's orientation (sensor to base) and the lever from the TCP to the sensor origin
  /// (base frame; torques are reported about the TCP) for the samples that follow.
  void rt_orient(const Eigen::Matrix3d& r_bs,
                 const Eigen::Vector3d& lever_b = Eigen::Vector3d::Zero()) noexcept {
    r_bs_ = r_bs;
    lever_ = lever_b;
  }
  /// One conditioned sample (Fx Fy Fz [N], Tx Ty Tz [N m], sensor frame).
  void rt_push(const double w_sensor[6]) noexcept;
  /// Newest filtered task-frame wrench (Fx Fy Fz Tx Ty Tz).
  [[nodiscard]] const double* wrench() const noexcept { return w_; }
  [[nodiscard]] double fx() const noexcept { return w_[0]; }
  [[nodiscard]] double fz() const noexcept { return w_[2]; }
  [[nodiscard]] std::uint64_t samples() const noexcept { return n_; }
  [[nodiscard]] double sample_hz() const noexcept { return fs_; }
  [[nodiscard]] double cutoff_hz() const noexcept { return fc_; }
  /// Forget the filter state: the next sample starts it in steady state.
  void reset() noexcept { primed_ = false; }

 private:
  Butterworth2::Coefficients c_ = Butterworth2().coefficients();
  double z1_[6] = {}, z2_[6] = {};  // direct form II transposed state, per axis
  Eigen::Matrix3d r_bs_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d lever_ = Eigen::Vector3d::Zero();
  double w_[6] = {};
  double fs_ = 1000, fc_ = 30;
  bool primed_ = false;
  std::uint64_t n_ = 0;
};

}  // namespace robocut::control
