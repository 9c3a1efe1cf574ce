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
    // Butterworth2::reset: steady state at the first sample.
    const double t[6] = {f0, f1, f2, m0, m1, m2};
    for (int i = 0; i < 6; ++i) {
      z1_[i] = t[i] * (1.0 - c.b0);
      z2_[i] = t[i] * (c.b2 - c.a2);
    }
    primed_ = true;
  }
  // Butterworth2::rt_step per axis, on the values in registers (not through an array).
  const auto step = [this, &c](int i, double x) noexcept {
    const double y = c.b0 * x + z1_[i];
    z1_[i] = c.b1 * x - c.a1 * y + z2_[i];
    z2_[i] = c.b2 * x - c.a2 * y;
    w_[i] = y;
  };
  step(0, f0);
  step(1, f1);
  step(2, f2);
  step(3, m0);
  step(4, m1);
  step(5, m2);
  ++n_;
}

}  // namespace robocut::control
