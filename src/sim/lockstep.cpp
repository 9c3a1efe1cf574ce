#include "robocut/sim/lockstep.hpp"

#include <algorithm>
#include <cmath>

#include "robocut/ft/butterworth.hpp"

namespace robocut::sim {

using common::Vec3;

Lockstep::Lockstep(const FoodLibrary& foods, const KnifeLibrary& knives, const common::Config& cfg,
                   PlantConfig plant_cfg)
    : foods_(foods), knives_(knives), cfg_(cfg), plant_cfg_(plant_cfg) {}

SliceResult Lockstep::run_slice(const SliceSpec& spec, const SliceOptions& opt) {
  Plant plant(foods_, knives_, plant_cfg_, spec.seed);
  plant.load_food(spec.food, spec.seed, spec.randomise);
  plant.arm().set_wrist(spec.knife == KnifeId::kFruit ? 0.0 : M_PI);
  plant.place_edge_above_food(spec.start_gap_m);

  const double dt = plant.dt();
  const double ctrl_dt = cfg_.control.period_ms * 1e-3;
  const int decim = std::max(1, static_cast<int>(std::lround(ctrl_dt / dt)));
  const Eigen::Matrix3d rot = tool_rotation(plant.arm().wrist());

  // Tare in free air: 100 ms average of the raw reading (gravity + bias at this orientation).
  Vec3 tare = Vec3::Zero();
  constexpr int kTareSamples = 100;
  for (int i = 0; i < kTareSamples; ++i) {
    plant.step();
    tare += plant.sensor_reading().force_n;
  }
  tare /= kTareSamples;
  const common::TimeNs t0 = plant.time_ns();

  // Measured task-frame force: what the tool applies to the food, base axes.
  auto measure = [&]() -> Vec3 { return -(rot * (plant.sensor_reading().force_n - tare)); };

  ft::Butterworth2 filt_x(cfg_.sensor.filter_cutoff_hz, 1.0 / dt);
  ft::Butterworth2 filt_z(cfg_.sensor.filter_cutoff_hz, 1.0 / dt);
  Vec3 m0 = measure();
  filt_x.reset(m0.x());
  filt_z.reset(m0.z());

  control::CuttingController ctrl(control::ControllerParams::from_config(cfg_.control));
  const double x_center = plant.arm().position().x();
  ctrl.reset(x_center, m0.z());
  const control::SetPoints sp{spec.fz_n, spec.vs_cm_s * 0.01};

  SliceResult res;
  res.height_m = plant.food_top_z_m();
  const double accel = std::max(cfg_.control.max_accel_z_mps2, cfg_.control.max_accel_x_mps2);
  double fx = m0.x(), fz = m0.z();
  Vec3 last_pos = plant.arm().position();
  double contact_z = std::nan("");
  double done_at = -1;
  const double contact_n = cfg_.control.contact_force_n;

  for (int countdown = 0;; --countdown) {
    if (countdown == 0) {
      countdown = decim;
      const double t = common::ns_to_s(plant.time_ns() - t0);
      const Vec3 pos = plant.arm().position();
      // Work over the last control interval, with the force measured at its start.
      const Vec3 dpos = pos - last_pos;
      res.work_x_j += fx * dpos.x();
      res.work_z_j += fz * dpos.z();
      last_pos = pos;

      const control::ControllerInput in{fz, pos.x()};
      const auto out = ctrl.rt_step(sp, in, ctrl_dt);
      plant.arm().command_velocity(Vec3(out.vx_mps, 0, out.vz_mps), accel);
      ++res.control_ticks;
      res.peak_fz_n = std::max(res.peak_fz_n, std::abs(fz));
      res.peak_fx_n = std::max(res.peak_fx_n, std::abs(fx));
      if (std::isnan(contact_z) && std::abs(fz) >= contact_n) contact_z = pos.z();
      if (opt.keep_samples) res.samples.push_back({t, fx, fz});
      if (opt.log != nullptr) {
        log::LogRecord r;
        r.t_s = t;
        r.wrench[0] = fx;
        r.wrench[2] = fz;
        const auto pose = plant.arm().pose();
        for (int k = 0; k < 3; ++k) {
          r.tcp_pose[k] = pose.position_m[k];
          r.tcp_pose[k + 3] = pose.rotvec_rad[k];
          r.tcp_speed[k] = plant.arm().velocity()[k];
        }
        r.target_fz_n = out.fz_target_n;
        r.target_vs_mps = out.vs_mps;
        r.cmd_vx_mps = out.vx_mps;
        r.cmd_vz_mps = out.vz_mps;
        r.phase = done_at >= 0 ? common::Phase::kDone
                               : (spec.max_control_ticks > 0 ? common::Phase::kTrialCut
                                                             : common::Phase::kCutting);
        r.limits = out.limits;
        r.slice = 0;
        r.episode = static_cast<std::int32_t>(out.reversals / 2);
        opt.log->write(r);
      }

      if (done_at < 0) {
        if (plant.cut()->complete()) {
          res.cut = true;
          res.time_s = t;
          done_at = t;
          res.energy_j = std::abs(res.work_x_j) + std::abs(res.work_z_j);
        } else if (spec.max_control_ticks > 0 && res.control_ticks >= spec.max_control_ticks) {
          res.halted = true;
          res.time_s = t;
          break;
        } else if (t >= spec.timeout_s) {
          res.time_s = t;
          break;
        }
      }
      if (done_at >= 0 && t - done_at >= spec.post_cut_s) break;
    }
    plant.step();
    const Vec3 m = measure();
    fx = filt_x.rt_step(m.x());
    fz = filt_z.rt_step(m.z());
  }
  if (!res.cut) res.energy_j = std::abs(res.work_x_j) + std::abs(res.work_z_j);
  res.crack_m = plant.cut()->crack_m();
  if (!std::isnan(contact_z)) res.descent_m = contact_z - plant.arm().position().z();
  return res;
}

}  // namespace robocut::sim
