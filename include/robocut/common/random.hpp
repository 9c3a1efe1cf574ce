// Seeded, fast, deterministic random numbers for the simulator and the learner.
// xoshiro256** (Blackman & Vigna) seeded through splitmix64; the same seed gives the same stream
// on every platform (no std:: distributions, whose output is implementation-defined).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace robocut::common {

/// Inverse normal CDF at 4096 equiprobable points, scaled to unit variance: a 12-bit index into it
/// is a quantised standard normal (tails cut at about 3.5 sigma).
class NormalTable {
 public:
  static constexpr int kBits = 12;
  static constexpr int kSize = 1 << kBits;
  static const NormalTable& get() {
    static const NormalTable kTable;
    return kTable;
  }
  double operator[](std::uint64_t i) const noexcept { return v_[i & (kSize - 1)]; }

 private:
  NormalTable() {
    double var = 0;
    for (int i = 0; i < kSize; ++i) {
      const double p = (i + 0.5) / kSize;
      // Newton on Phi(x) = p, Phi(x) = erfc(-x / sqrt 2) / 2.
      double x = 0;
      for (int it = 0; it < 60; ++it) {
        const double f = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
        const double d = std::exp(-0.5 * x * x) / std::sqrt(2.0 * M_PI);
        const double step = f / d;
        x -= step;
        if (std::abs(step) < 1e-13) break;
      }
      v_[static_cast<std::size_t>(i)] = x;
      var += x * x;
    }
    const double scale = 1.0 / std::sqrt(var / kSize);
    for (auto& x : v_) x *= scale;
  }
  std::array<double, kSize> v_{};
};

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1) { reseed(seed); }

  void reseed(std::uint64_t seed) noexcept {
    std::uint64_t x = seed;
    for (auto& s : s_) s = splitmix(x);
  }

  std::uint64_t next_u64() noexcept {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  /// Uniform in [0, 1).
  double uniform() noexcept { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n).
  std::uint64_t below(std::uint64_t n) noexcept { return n == 0 ? 0 : next_u64() % n; }

  /// Standard normal (Box-Muller; exact, for set-up and learning).
  double normal() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(6.283185307179586 * u2);
    has_spare_ = true;
    return r * std::cos(6.283185307179586 * u2);
  }

  /// Approximately standard normal, cheap enough for per-sample sensor noise: the sum of four
  /// 16-bit uniforms from one draw (Irwin-Hall, n = 4), scaled to unit variance. Tails are cut
  /// at +-3.46 sigma, which is fine for measurement noise.
  double fast_normal() noexcept {
    const std::uint64_t r = next_u64();
    const double s =
        static_cast<double>((r & 0xFFFF) + ((r >> 16) & 0xFFFF) + ((r >> 32) & 0xFFFF) + (r >> 48));
    // mean 4 * 32767.5, variance 4 * (65536^2 - 1) / 12
    return (s - 131070.0) * (1.0 / 37837.23);
  }

  /// `n` quantised standard normals from the inverse-CDF table, five per 64-bit draw: the cheapest
  /// generator here, for per-sample sensor noise.
  /// They are stored two at a time: a reader that loads them in pairs (the simulated sensor's
  /// vectorised noise) then gets each pair forwarded from one store, not stalled on two.
  void table_normals(double* out, int n) noexcept {
    const NormalTable& t = NormalTable::get();
    std::uint64_t r = 0;
    int left = 0;  // values left in r; what is left at the end is discarded, as always
    const auto next = [&]() noexcept {
      if (left == 0) {
        r = next_u64();
        left = 5;
      }
      const double v = t[r];
      r >>= NormalTable::kBits;
      --left;
      return v;
    };
    int i = 0;
    for (; i + 1 < n; i += 2) {
      const double a = next();
      const double b = next();
#if defined(__SSE2__)
      _mm_storeu_pd(out + i, _mm_set_pd(b, a));
#else
      out[i] = a;
      out[i + 1] = b;
#endif
    }
    if (i < n) out[i] = next();
  }

  /// Lognormal factor with median 1 and log-standard deviation `sigma`.
  double lognormal_factor(double sigma) noexcept { return std::exp(sigma * normal()); }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }
  static std::uint64_t splitmix(std::uint64_t& x) noexcept {
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  std::uint64_t s_[4]{};
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace robocut::common
