// Rounding of the simulated sensor's ADC path (sim/sensor.cpp): to the nearest count, halves away
// from zero, as trunc(x + 0.5 sgn x), without a libm call (the x86-64 baseline has no SSE4.1
// roundsd). RT-safe.
#pragma once

#include <cstdint>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace robocut::sim {

/// Nearest integer, halves away from zero. |x| >= 2^52 is an integer already and infinities are
/// their own rounding: both are returned as they are, as is a NaN (a conversion to int64 of a
/// value beyond its range, or of a NaN, would be undefined behaviour).
[[nodiscard]] inline double round_fast(double x) noexcept {
  constexpr double kIntegral = 4503599627370496.0;  // 2^52: from here on every double is whole
  if (!(x < kIntegral && x > -kIntegral)) return x;
  return static_cast<double>(static_cast<std::int64_t>(x + (x >= 0 ? 0.5 : -0.5)));
}

/// round_fast() of a pair, in registers. On SSE2 through the packed 32-bit conversions, which
/// give the same result as the 64-bit ones while |x +- 0.5| < 2^31 (a pair beyond that, or with
/// a NaN, takes the scalar path): half the conversions of the 1 kHz sensor step. Bit for bit
/// round_fast() of each.
inline void round_fast2(double a, double b, double& ra, double& rb) noexcept {
#if defined(__SSE2__)
  const __m128d x = _mm_set_pd(b, a);
  const __m128d ge = _mm_cmpge_pd(x, _mm_setzero_pd());  // false for NaN, as x >= 0 is
  const __m128d y = _mm_add_pd(
      x, _mm_or_pd(_mm_and_pd(ge, _mm_set1_pd(0.5)), _mm_andnot_pd(ge, _mm_set1_pd(-0.5))));
  const __m128d mag = _mm_and_pd(y, _mm_castsi128_pd(_mm_set1_epi64x(0x7FFFFFFFFFFFFFFFLL)));
  if (_mm_movemask_pd(_mm_cmplt_pd(mag, _mm_set1_pd(2147483648.0))) == 3) {
    const __m128d r = _mm_cvtepi32_pd(_mm_cvttpd_epi32(y));
    ra = _mm_cvtsd_f64(r);
    rb = _mm_cvtsd_f64(_mm_unpackhi_pd(r, r));
    return;
  }
#endif
  ra = round_fast(a);
  rb = round_fast(b);
}

}  // namespace robocut::sim
