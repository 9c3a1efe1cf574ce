#include "robocut/ft/conditioner.hpp"

#include <cmath>

namespace robocut::ft {

bool Conditioner::rt_condition(const double raw[6], const Eigen::Matrix3d* r_bs,
                               double out[6]) noexcept {
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(raw[k]) || !std::isfinite(raw[k + 3]) || std::abs(raw[k]) > max_f_ ||
        std::abs(raw[k + 3]) > max_t_) {
      rejected_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
  }
  if (gravity_ && r_bs == nullptr) {
    unoriented_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  // Without a gravity model the raw sample is used in place (a copy read back in pairs right
  // after the caller wrote it element by element stalled store forwarding).
  double compensated[6];
  const double* w = raw;
  if (gravity_) {
    const common::Wrench in{common::Vec3(raw[0], raw[1], raw[2]),
                            common::Vec3(raw[3], raw[4], raw[5])};
    const common::Wrench c = gravity_->rt_compensate(in, *r_bs);
    for (int k = 0; k < 3; ++k) {
      compensated[k] = c.force_n[k];
      compensated[k + 3] = c.torque_nm[k];
    }
    w = compensated;
  }
  // Read before it is taken: the exchange (a locked instruction) only when a tare was requested.
  if (tare_request_.load(std::memory_order_relaxed) != 0) {
    if (const int req = tare_request_.exchange(0, std::memory_order_acq_rel); req > 0) {
      tare_left_ = req;
      tare_n_ = 0;
      for (double& v : tare_sum_) v = 0;
    }
  }
  if (tare_left_ > 0) {
    for (int k = 0; k < 6; ++k) tare_sum_[k] += w[k];
    ++tare_n_;
    if (--tare_left_ == 0) {
      for (int k = 0; k < 6; ++k) bias_[k] = tare_sum_[k] / tare_n_;
      tares_.fetch_add(1, std::memory_order_release);
    }
  }
  for (int k = 0; k < 6; ++k) out[k] = w[k] - bias_[k];
  return true;
}

}  // namespace robocut::ft
