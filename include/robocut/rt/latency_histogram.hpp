// Fixed-size latency histogram: 1 us bins to 2 ms, 100 us bins to 102 ms, one overflow bin.
// Percentiles are bin upper edges (an upper bound, never an underestimate). Never allocates.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

namespace robocut::rt {

class LatencyHistogram {
 public:
  static constexpr int kFineBins = 2000;    // [0, 2000) us, 1 us wide
  static constexpr int kCoarseBins = 1000;  // [2, 102) ms, 100 us wide
  static constexpr int kBins = kFineBins + kCoarseBins + 1;

  void add(std::int64_t ns) noexcept {
    if (ns < 0) ns = 0;
    const std::int64_t us = ns / 1000;
    int bin;
    if (us < kFineBins) {
      bin = static_cast<int>(us);
    } else if (us < kFineBins + std::int64_t{kCoarseBins} * 100) {
      bin = kFineBins + static_cast<int>((us - kFineBins) / 100);
    } else {
      bin = kBins - 1;
    }
    ++bins_[static_cast<std::size_t>(bin)];
    ++count_;
    sum_ns_ += ns;
    if (ns < min_ns_) min_ns_ = ns;
    if (ns > max_ns_) max_ns_ = ns;
  }

  void reset() noexcept { *this = LatencyHistogram{}; }

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::int64_t min_ns() const noexcept { return count_ ? min_ns_ : 0; }
  [[nodiscard]] std::int64_t max_ns() const noexcept { return max_ns_; }
  [[nodiscard]] double mean_ns() const noexcept {
    return count_ ? static_cast<double>(sum_ns_) / static_cast<double>(count_) : 0.0;
  }
  /// Upper edge [ns] of the bin holding quantile q in [0, 1]; the true max for the overflow bin.
  [[nodiscard]] std::int64_t percentile_ns(double q) const noexcept {
    if (count_ == 0) return 0;
    const auto target = static_cast<std::uint64_t>(q * static_cast<double>(count_ - 1)) + 1;
    std::uint64_t acc = 0;
    for (int i = 0; i < kBins; ++i) {
      acc += bins_[static_cast<std::size_t>(i)];
      if (acc >= target) {
        std::int64_t edge_us;
        if (i < kFineBins) {
          edge_us = i + 1;
        } else if (i < kBins - 1) {
          edge_us = kFineBins + std::int64_t{i - kFineBins + 1} * 100;
        } else {
          return max_ns_;
        }
        const std::int64_t edge = edge_us * 1000;
        return edge < max_ns_ ? edge : max_ns_;
      }
    }
    return max_ns_;
  }

 private:
  std::array<std::uint32_t, kBins> bins_{};
  std::uint64_t count_ = 0;
  std::int64_t sum_ns_ = 0;
  std::int64_t min_ns_ = std::numeric_limits<std::int64_t>::max();
  std::int64_t max_ns_ = 0;
};

}  // namespace robocut::rt
