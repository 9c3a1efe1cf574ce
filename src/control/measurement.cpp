#include "robocut/control/measurement.hpp"

namespace robocut::control {

void Measurement::design(double cutoff_hz, double sample_hz) noexcept {
  fs_ = sample_hz;
  fc_ = cutoff_hz;
  for (auto& f : f_) f.design(cutoff_hz, sample_hz);
  primed_ = false;
}

void Measurement::rt_push(const double w[6]) noexcept {
  // Written out: 18 multiplies, no temporaries (the 1 kHz path of lockstep training).
  const auto& r = r_bs_;
  double t[6];
  for (int i = 0; i < 3; ++i) {
    t[i] = -(r(i, 0) * w[0] + r(i, 1) * w[1] + r(i, 2) * w[2]);
    t[i + 3] = -(r(i, 0) * w[3] + r(i, 1) * w[4] + r(i, 2) * w[5]);
  }
  // Torques about the TCP: tau_tcp = tau_s + (p_s - p_tcp) x F (both negated already).
  const auto& l = lever_;
  t[3] += l[1] * t[2] - l[2] * t[1];
  t[4] += l[2] * t[0] - l[0] * t[2];
  t[5] += l[0] * t[1] - l[1] * t[0];
  if (!primed_) {
    for (int i = 0; i < 6; ++i) f_[i].reset(t[i]);
    primed_ = true;
  }
  for (int i = 0; i < 6; ++i) w_[i] = f_[i].rt_step(t[i]);
  ++n_;
}

}  // namespace robocut::control
