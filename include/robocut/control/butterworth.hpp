// Second-order Butterworth low-pass, designed by the bilinear transform with pre-warping so the
// -3 dB point lands exactly on the requested cutoff. Direct form II transposed. RT-safe.
#pragma once

#include <cmath>

namespace robocut::control {

class Butterworth2 {
 public:
  Butterworth2() = default;
  /// `cutoff_hz` must be below `sample_hz / 2`; it is clamped to 0.45 * sample_hz otherwise.
  Butterworth2(double cutoff_hz, double sample_hz) { design(cutoff_hz, sample_hz); }

  void design(double cutoff_hz, double sample_hz) noexcept {
    if (cutoff_hz > 0.45 * sample_hz) cutoff_hz = 0.45 * sample_hz;
    // Pre-warp: analog prototype frequency whose bilinear image is cutoff_hz.
    const double k = std::tan(M_PI * cutoff_hz / sample_hz);
    const double k2 = k * k;
    const double sqrt2 = std::sqrt(2.0);
    const double norm = 1.0 / (1.0 + sqrt2 * k + k2);
    b0_ = k2 * norm;
    b1_ = 2.0 * b0_;
    b2_ = b0_;
    a1_ = 2.0 * (k2 - 1.0) * norm;
    a2_ = (1.0 - sqrt2 * k + k2) * norm;
  }

  /// The difference equation's coefficients, y = b0 x + b1 x' + b2 x'' - a1 y' - a2 y''.
  struct Coefficients {
    double b0, b1, b2, a1, a2;
  };
  [[nodiscard]] Coefficients coefficients() const noexcept { return {b0_, b1_, b2_, a1_, a2_}; }

  /// The state (z1, z2) of a filter with coefficients `c` in steady state at `x` (DF-II-T with
  /// unit DC gain: y = x). For filters that keep their state elsewhere (control::Measurement).
  static void steady_state(const Coefficients& c, double x, double& z1, double& z2) noexcept {
    z1 = x * (1.0 - c.b0);
    z2 = x * (c.b2 - c.a2);
  }
  /// One step of a filter with coefficients `c` and state (z1, z2).
  static double step(const Coefficients& c, double x, double& z1, double& z2) noexcept {
    const double y = c.b0 * x + z1;
    z1 = c.b1 * x - c.a1 * y + z2;
    z2 = c.b2 * x - c.a2 * y;
    return y;
  }

  /// Start from steady state at `x` (no start-up transient).
  void reset(double x = 0.0) noexcept { steady_state(coefficients(), x, z1_, z2_); }

  double rt_step(double x) noexcept { return step(coefficients(), x, z1_, z2_); }

  /// |H(e^{jw})| at `f_hz` for sample rate `fs_hz` (for tests and docs).
  [[nodiscard]] double gain_at(double f_hz, double fs_hz) const noexcept {
    const double w = 2.0 * M_PI * f_hz / fs_hz;
    const double cr = std::cos(w), ci = -std::sin(w), c2r = std::cos(2 * w), c2i = -std::sin(2 * w);
    const double nr = b0_ + b1_ * cr + b2_ * c2r, ni = b1_ * ci + b2_ * c2i;
    const double dr = 1.0 + a1_ * cr + a2_ * c2r, di = a1_ * ci + a2_ * c2i;
    return std::sqrt((nr * nr + ni * ni) / (dr * dr + di * di));
  }

 private:
  double b0_ = 1, b1_ = 0, b2_ = 0, a1_ = 0, a2_ = 0;
  double z1_ = 0, z2_ = 0;
};

}  // namespace robocut::control
