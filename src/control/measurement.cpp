#include "robocut/control/measurement.hpp"

namespace robocut::control {

void Measurement::design(double cutoff_hz, double sample_hz) noexcept {
  fs_ = sample_hz;
  fc_ = cutoff_hz;
  c_ = Butterworth2(cutoff_hz, sample_hz).coefficients();
  primed_ = false;
}

void Measurement::rt_push(const double w[6]) noexcept {
  // Written out in scalars: 18 multiplies, no temporaries in memory (the 1 kHz path of lockstep
  // training; an array written element by element and read back in pairs stalled store
  // forwarding).
  const auto& r = r_bs_;
  const double f0 = -(r(0, 0) * w[0] + r(0, 1) * w[1] + r(0, 2) * w[2]);
  const double f1 = -(r(1, 0) * w[0] + r(1, 1) * w[1] + r(1, 2) * w[2]);
  const double f2 = -(r(2, 0) * w[0] + r(2, 1) * w[1] + r(2, 2) * w[2]);
  // Torques about the TCP: tau_tcp = tau_s + (p_s - p_tcp) x F (both negated already).
  const double l0 = lever_[0], l1 = lever_[1], l2 = lever_[2];
  const double m0 = -(r(0, 0) * w[3] + r(0, 1) * w[4] + r(0, 2) * w[5]) + (l1 * f2 - l2 * f1);
  const double m1 = -(r(1, 0) * w[3] + r(1, 1) * w[4] + r(1, 2) * w[5]) + (l2 * f0 - l0 * f2);
  const double m2 = -(r(2, 0) * w[3] + r(2, 1) * w[4] + r(2, 2) * w[5]) + (l0 * f1 - l1 * f0);
  const Butterworth2::Coefficients c = c_;
  if (!primed_) {
    const double t[6] = {f0, f1, f2, m0, m1, m2};
    for (int i = 0; i < 6; ++i) Butterworth2::steady_state(c, t[i], z1_[i], z2_[i]);
    primed_ = true;
  }
  // Per axis, on the values in registers (not through an array).
  w_[0] = Butterworth2::step(c, f0, z1_[0], z2_[0]);
  w_[1] = Butterworth2::step(c, f1, z1_[1], z2_[1]);
  w_[2] = Butterworth2::step(c, f2, z1_[2], z2_[2]);
  w_[3] = Butterworth2::step(c, m0, z1_[3], z2_[3]);
  w_[4] = Butterworth2::step(c, m1, z1_[4], z2_[4]);
  w_[5] = Butterworth2::step(c, m2, z1_[5], z2_[5]);
  ++n_;
}

}  // namespace robocut::control
