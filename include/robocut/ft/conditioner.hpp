// The conditioning stage every F/T source shares (Net F/T, ATI CAN, recorded files, the
// simulator's lockstep I/O): raw sensor-frame samples are checked (finite, physically possible),
// gravity-compensated at the sensor's orientation when a calibration is configured, and tared
// (host side: the mean of the next N samples becomes the zero). What comes out is what the
// control step's measurement path (control/measurement.hpp) filters.
//
// Thread contract: the rt_ members on the source's thread; request_tare() from any thread.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <optional>

#include "robocut/ft/gravity.hpp"

namespace robocut::ft {

class Conditioner {
 public:
  explicit Conditioner(double max_force_n = 10000, double max_torque_nm = 1000)
      : max_f_(max_force_n), max_t_(max_torque_nm) {}
  void set_gravity(const GravityModel& g) { gravity_ = g; }
  [[nodiscard]] bool has_gravity() const noexcept { return gravity_.has_value(); }
  /// The mean of the next `samples` accepted samples becomes the zero.
  void request_tare(int samples) noexcept { tare_request_.store(samples > 0 ? samples : 1); }
  /// `raw` (Fx Fy Fz [N], Tx Ty Tz [N m], sensor frame) to `out`; false (nothing written) when
  /// the sample is not finite or beyond what the sensor can read, or when a gravity model is set
  /// and no orientation is known yet (`r_bs` null: nothing published yet). Such a sample is not
  /// compensated at a guessed orientation, and a tare waits for compensated samples.
  /// `r_bs`: sensor to base.
  bool rt_condition(const double raw[6], const Eigen::Matrix3d* r_bs, double out[6]) noexcept;
  /// Samples withheld because no orientation was known.
  [[nodiscard]] std::uint64_t unoriented() const noexcept {
    return unoriented_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t rejected() const noexcept {
    return rejected_.load(std::memory_order_relaxed);
  }
  /// Tares completed (any thread).
  [[nodiscard]] std::uint64_t tares() const noexcept {
    return tares_.load(std::memory_order_acquire);
  }
  /// A tare is in progress (samples being averaged).
  [[nodiscard]] bool taring() const noexcept { return tare_left_ > 0; }

 private:
  double max_f_, max_t_;
  std::optional<GravityModel> gravity_;
  std::atomic<int> tare_request_{0};
  int tare_left_ = 0, tare_n_ = 0;
  double tare_sum_[6] = {};
  double bias_[6] = {};
  std::atomic<std::uint64_t> rejected_{0};
  std::atomic<std::uint64_t> unoriented_{0};
  std::atomic<std::uint64_t> tares_{0};
};

}  // namespace robocut::ft
