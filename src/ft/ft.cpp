// The ft module's compiled part grows with the F/T issue; the Butterworth filter is header-only.
#include "robocut/ft/butterworth.hpp"

namespace robocut::ft {
// Keep one out-of-line symbol so the static library is never empty.
double butterworth_gain_at(double cutoff_hz, double sample_hz, double f_hz) {
  return Butterworth2(cutoff_hz, sample_hz).gain_at(f_hz, sample_hz);
}
}  // namespace robocut::ft
