#include "robocut/learn/metrics.hpp"

#include <algorithm>
#include <cmath>

#include "robocut/common/fault.hpp"

namespace robocut::learn {

RewardParams RewardParams::from_config(const common::Config& cfg) {
  RewardParams p;
  p.k_energy_per_j = cfg.reward.k_energy_per_j;
  p.k_progress_per_m = cfg.reward.k_progress_per_m;
  p.timeout_penalty = cfg.reward.timeout_penalty;
  p.gamma = cfg.reward.gamma;
  p.ticks_per_step = cfg.control.policy_decimation;
  p.timeout_s = cfg.safety.slice_timeout_s;
  return p;
}

double StepSums::energy_j() const noexcept { return std::abs(work_x_j) + std::abs(work_z_j); }

double StepSums::reward(const RewardParams& p) const noexcept {
  return -p.k_energy_per_j * energy_j() + p.k_progress_per_m * progress_m;
}

const char* outcome_name(const SliceMetrics& m) noexcept {
  if (m.faulted) return "fault";
  if (m.unfinished) return "unfinished";
  return m.timed_out ? "stuck" : "cut";
}

SliceMeter::SliceMeter(const RewardParams& p, double diameter_m, TimeoutFrom from) noexcept
    : p_(p), diameter_m_(diameter_m), from_(from) {}

void SliceMeter::close_step() noexcept {
  if (step_.ticks == 0) return;
  const double r = step_.reward(p_);
  cur_.return_sum += r;
  cur_.energy_j += step_.energy_j();
  ++cur_.steps;
  ep_return_ += ep_discount_ * r;
  last_discount_ = ep_discount_;
  ep_discount_ *= p_.gamma;
  ++ep_steps_;
  step_ = {};
  ++steps_closed_;
  rewards_total_ += r;
}

void SliceMeter::close_episode() noexcept {
  if (ep_steps_ == 0) return;
  disc_sum_ += ep_return_;
  ++cur_.episodes;
  ep_return_ = 0;
  ep_discount_ = 1;
  ep_steps_ = 0;
}

void SliceMeter::close_slice(End how) noexcept {
  close_step();
  cur_.faulted = how == End::kFault;
  cur_.unfinished = how == End::kUnfinished;
  if (from_ == TimeoutFrom::kRowFlag) {
    cur_.timed_out = how == End::kTimeoutFlag;
  } else {
    cur_.timed_out =
        (how == End::kRow || how == End::kTimeoutFlag) && cur_.time_s + 1e-9 >= p_.timeout_s;
  }
  cur_.cut = how != End::kFault && how != End::kUnfinished && !cur_.timed_out;
  if (cur_.timed_out) {
    // The time-out ends the episode with a penalty, on its last step.
    cur_.return_sum -= p_.timeout_penalty;
    rewards_total_ -= p_.timeout_penalty;
    if (ep_steps_ > 0) ep_return_ -= last_discount_ * p_.timeout_penalty;
  }
  close_episode();
  cur_.discounted_return = cur_.episodes > 0 ? disc_sum_ / cur_.episodes : 0.0;
  cur_.reward = cur_.steps > 0 ? cur_.return_sum / cur_.steps : 0.0;
  if (cur_.time_s > 0) {
    cur_.mean_vz_cm_s = cur_.depth_m * 100.0 / cur_.time_s;
    // A slice that cut went through the whole diameter; one that did not (stuck, faulted,
    // unfinished) is credited only what it cut, so a slice stuck half-way does not count as
    // a whole one cut slowly.
    const double d = diameter_m_ > 0 ? diameter_m_ : cur_.depth_m;
    const double through = cur_.cut ? d : std::max(0.0, std::min(cur_.depth_m, d));
    cur_.cr_cm_s = through * 100.0 / cur_.time_s;
  }
  cur_.ce = cur_.energy_j > 0 ? cur_.mean_vz_cm_s / cur_.energy_j : 0.0;
  last_ = cur_;
  cutting_ = false;
}

bool SliceMeter::rt_add(const log::LogRecord& r) noexcept {
  const double x = r.tcp_pose[0], z = r.tcp_pose[2];
  const bool cutting = r.phase == common::Phase::kCutting;
  bool ended = false;
  if (cutting_ && !cutting) {
    close_slice(r.phase == common::Phase::kFault                ? End::kFault
                : (r.limits & common::kLimitSliceTimeout) != 0U ? End::kTimeoutFlag
                                                                : End::kRow);
    ended = true;
  }
  if (cutting) {
    if (!cutting_) {
      cutting_ = true;
      cur_ = {};
      cur_.slice = r.slice;
      step_ = {};
      episode_ = r.episode;
      ep_return_ = 0;
      ep_discount_ = 1;
      ep_steps_ = 0;
      disc_sum_ = 0;
    }
    if (r.episode != episode_) {
      close_step();
      close_episode();
      episode_ = r.episode;
    }
    if (have_prev_) {
      // This tick's force over the displacement since the previous tick (the contact point for
      // the first cutting tick).
      const double dx = x - prev_x_, dz = z - prev_z_;
      step_.work_x_j += r.wrench[0] * dx;
      step_.work_z_j += r.wrench[2] * dz;
      step_.progress_m -= dz;
      cur_.work_x_j += r.wrench[0] * dx;
      cur_.work_z_j += r.wrench[2] * dz;
      cur_.depth_m -= dz;
      cur_.time_s += r.t_s - prev_t_;
    }
    if (++step_.ticks >= p_.ticks_per_step) close_step();
  }
  have_prev_ = true;
  prev_t_ = r.t_s;
  prev_x_ = x;
  prev_z_ = z;
  return ended;
}

bool SliceMeter::rt_finish() noexcept {
  if (!cutting_) return false;
  close_slice(End::kUnfinished);
  return true;
}

std::vector<SliceMetrics> metrics_from_log(const std::string& path, const RewardParams& p,
                                           double diameter_m) {
  log::SessionLogReader in(path);
  SliceMeter m(
      p, diameter_m,
      in.version() >= 4 ? SliceMeter::TimeoutFrom::kRowFlag : SliceMeter::TimeoutFrom::kDuration);
  std::vector<SliceMetrics> out;
  log::LogRecord r;
  while (in.next(r)) {
    if (m.rt_add(r)) out.push_back(m.last());
  }
  if (m.rt_finish()) out.push_back(m.last());
  return out;
}

MetricsSummary summarise(const std::vector<SliceMetrics>& slices, int last_n) {
  MetricsSummary s;
  const auto n =
      std::min<std::size_t>(slices.size(), static_cast<std::size_t>(std::max(last_n, 0)));
  if (n == 0) return s;
  s.slices = static_cast<int>(n);
  const auto first = slices.end() - static_cast<std::ptrdiff_t>(n);
  double v = 0, e = 0;
  for (auto it = first; it != slices.end(); ++it) {
    s.r += it->reward / static_cast<double>(n);
    s.cr += it->cr_cm_s / static_cast<double>(n);
    s.discounted_return += it->discounted_return / static_cast<double>(n);
    v += it->mean_vz_cm_s / static_cast<double>(n);
    e += it->energy_j / static_cast<double>(n);
  }
  s.ce = e > 0 ? v / e : 0.0;
  for (auto it = first; it != slices.end(); ++it) {
    s.r_std += (it->reward - s.r) * (it->reward - s.r);
    s.cr_std += (it->cr_cm_s - s.cr) * (it->cr_cm_s - s.cr);
  }
  s.r_std = std::sqrt(s.r_std / static_cast<double>(n));
  s.cr_std = std::sqrt(s.cr_std / static_cast<double>(n));
  return s;
}

}  // namespace robocut::learn
