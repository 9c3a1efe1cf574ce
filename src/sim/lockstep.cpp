#include "robocut/sim/lockstep.hpp"

#include <algorithm>
#include <cmath>

#include "robocut/ft/butterworth.hpp"

namespace robocut::sim {

using common::Vec3;

Lockstep::Lockstep(const FoodLibrary& foods, const KnifeLibrary& knives, const common::Config& cfg,
                   PlantConfig plant_cfg)
    : foods_(foods), knives_(knives), cfg_(cfg), plant_cfg_(plant_cfg) {}

SliceRunner::SliceRunner(const FoodLibrary& foods, const KnifeLibrary& knives,
                         const common::Config& cfg, const PlantConfig& plant_cfg,
                         const SliceSpec& spec, const SliceOptions& opt)
    : cfg_(cfg),
      spec_(spec),
      opt_(opt),
      plant_(foods, knives, plant_cfg,
             spec.seed * 7919 + static_cast<std::uint64_t>(spec.slice_index)),
      ctrl_(control::ControllerParams::from_config(cfg.control)),
      contact_z_(std::nan("")) {
  plant_.load_food(spec.food, spec.seed, spec.randomise);
  if (spec.slice_index != 0) plant_.start_slice(spec.slice_index);
  plant_.arm().set_wrist(spec.knife == KnifeId::kFruit ? 0.0 : M_PI);
  plant_.place_edge_above_food(spec.start_gap_m);

  dt_ = plant_.dt();
  ctrl_dt_ = cfg.control.period_ms * 1e-3;
  decim_ = std::max(1, static_cast<int>(std::lround(ctrl_dt_ / dt_)));
  rot_ = tool_rotation(plant_.arm().wrist());
  accel_ = std::max(cfg.control.max_accel_z_mps2, cfg.control.max_accel_x_mps2);
  contact_n_ = cfg.control.contact_force_n;

  // Tare in free air: 100 ms average of the raw reading (gravity + bias at this orientation).
  constexpr int kTareSamples = 100;
  for (int i = 0; i < kTareSamples; ++i) {
    plant_.step();
    tare_ += plant_.sensor_reading().force_n;
  }
  tare_ /= kTareSamples;
  t0_ = plant_.time_ns();

  filt_x_.design(cfg.sensor.filter_cutoff_hz, 1.0 / dt_);
  filt_z_.design(cfg.sensor.filter_cutoff_hz, 1.0 / dt_);
  const Vec3 m0 = -(rot_ * (plant_.sensor_reading().force_n - tare_));
  filt_x_.reset(m0.x());
  filt_z_.reset(m0.z());
  fx_ = m0.x();
  fz_ = m0.z();
  x_center_ = plant_.arm().position().x();
  ctrl_.reset(x_center_, m0.z());
  sp_ = {spec.fz_n, spec.vs_cm_s * 0.01};
  res_.height_m = plant_.food_top_z_m();
  last_pos_ = plant_.arm().position();
  if (opt_.keep_samples) {
    // Reserve what the slice can produce, so keeping samples does not allocate per tick.
    const double ticks = spec.max_control_ticks > 0
                             ? spec.max_control_ticks
                             : std::min((spec.timeout_s + spec.post_cut_s) / ctrl_dt_, 1e6);
    res_.samples.reserve(static_cast<std::size_t>(ticks) + 4);
  }
}

void SliceRunner::record(const control::ControllerOutput& out, double t) {
  if (opt_.keep_samples) res_.samples.push_back({t, fx_, fz_});
  if (opt_.log == nullptr) return;
  log::LogRecord r;
  r.t_s = t;
  r.wrench[0] = fx_;
  r.wrench[2] = fz_;
  const auto pose = plant_.arm().pose();
  for (int k = 0; k < 3; ++k) {
    r.tcp_pose[k] = pose.position_m[k];
    r.tcp_pose[k + 3] = pose.rotvec_rad[k];
    r.tcp_speed[k] = plant_.arm().velocity()[k];
  }
  r.target_fz_n = out.fz_target_n;
  r.target_vs_mps = out.vs_mps;
  r.cmd_vx_mps = out.vx_mps;
  r.cmd_vz_mps = out.vz_mps;
  r.phase = done_at_ >= 0 ? common::Phase::kDone
                          : (spec_.max_control_ticks > 0 ? common::Phase::kTrialCut
                                                         : common::Phase::kCutting);
  r.limits = out.limits;
  r.slice = 0;
  r.episode = static_cast<std::int32_t>(out.reversals / 2);
  r.q6_rad = plant_.arm().wrist();
  r.motion_done = plant_.arm().motion_done();
  opt_.log->write(r);
}

void SliceRunner::finish() noexcept {
  over_ = true;
  if (!res_.cut) res_.energy_j = std::abs(res_.work_x_j) + std::abs(res_.work_z_j);
  res_.crack_m = plant_.cut()->crack_m();
  if (!std::isnan(contact_z_)) res_.descent_m = contact_z_ - plant_.arm().position().z();
}

bool SliceRunner::rt_tick() noexcept {
  if (over_) return false;
  const double t = common::ns_to_s(plant_.time_ns() - t0_);
  const Vec3 pos = plant_.arm().position();
  // Work over the last control interval, with the force measured at its start.
  const Vec3 dpos = pos - last_pos_;
  res_.work_x_j += fx_ * dpos.x();
  res_.work_z_j += fz_ * dpos.z();
  last_pos_ = pos;

  const control::ControllerInput in{fz_, pos.x()};
  const auto out = ctrl_.rt_step(sp_, in, ctrl_dt_);
  plant_.arm().command_velocity(Vec3(out.vx_mps, 0, out.vz_mps), accel_);
  ++res_.control_ticks;
  res_.peak_fz_n = std::max(res_.peak_fz_n, std::abs(fz_));
  res_.peak_fx_n = std::max(res_.peak_fx_n, std::abs(fx_));
  if (std::isnan(contact_z_) && std::abs(fz_) >= contact_n_) contact_z_ = pos.z();
  if (opt_.keep_samples || opt_.log != nullptr) {
    try {
      record(out, t);
    } catch (const std::exception& e) {
      // A failing log (disk full) must not stop the simulated cut, nor be lost: keep the first
      // error and stop writing.
      if (res_.log_error.empty()) res_.log_error = e.what();
      opt_.log = nullptr;
    }
  }

  if (done_at_ < 0 && plant_.cut()->complete()) {
    res_.cut = true;
    res_.time_s = t;
    done_at_ = t;
    res_.energy_j = std::abs(res_.work_x_j) + std::abs(res_.work_z_j);
  }
  if (spec_.max_control_ticks > 0 && res_.control_ticks >= spec_.max_control_ticks) {
    res_.halted = true;  // a trial cut: halted after its sample count, cut through or not
    if (done_at_ < 0) res_.time_s = t;
    finish();
    return false;
  }
  if (done_at_ < 0) {
    if (t >= spec_.timeout_s) {
      res_.time_s = t;
      finish();
      return false;
    }
  }
  if (done_at_ >= 0 && t - done_at_ >= spec_.post_cut_s) {
    finish();
    return false;
  }
  // Physics until the next control tick: measured task-frame force (what the tool applies to
  // the food, base axes), low-passed at the sensor rate.
  // Only x and z of -R (F - tare) are used: written out, the per-step cost is 6 multiplies.
  const double r00 = rot_(0, 0), r01 = rot_(0, 1), r02 = rot_(0, 2);
  const double r20 = rot_(2, 0), r21 = rot_(2, 1), r22 = rot_(2, 2);
  for (int i = 0; i < decim_; ++i) {
    plant_.step();
    const Vec3& f = plant_.sensor_reading().force_n;
    const double dx = f.x() - tare_.x(), dy = f.y() - tare_.y(), dz = f.z() - tare_.z();
    fx_ = filt_x_.rt_step(-(r00 * dx + r01 * dy + r02 * dz));
    fz_ = filt_z_.rt_step(-(r20 * dx + r21 * dy + r22 * dz));
  }
  return true;
}

SliceResult Lockstep::run_slice(const SliceSpec& spec, const SliceOptions& opt) {
  SliceRunner runner(foods_, knives_, cfg_, plant_cfg_, spec, opt);
  while (runner.rt_tick()) {
  }
  return runner.result();
}

}  // namespace robocut::sim
