#include "robocut/sim/lockstep_cell.hpp"

#include <cmath>

#include "robocut/sim/cell_geometry.hpp"

namespace robocut::sim {

using common::Vec3;

control::SequencerConfig sim_sequencer_config(const Plant& plant, const common::Config& cfg) {
  control::SequencerConfig sc = control::SequencerConfig::from_config(cfg);
  apply_cell_geometry(geometry_of(plant), sc);
  return sc;
}

LockstepCell::LockstepCell(const FoodLibrary& foods, const KnifeLibrary& knives,
                           const common::Config& cfg, const std::string& food, std::uint64_t seed,
                           KnifeId knife)
    : plant_(foods, knives, PlantConfig{}, seed),
      seq_(
          [&] {
            plant_.load_food(food, seed, true);
            plant_.arm().set_wrist(knife == KnifeId::kFruit ? 0.0 : M_PI);
            plant_.place_edge_above_food(0.03);
            return sim_sequencer_config(plant_, cfg);
          }(),
          control::ControllerParams::from_config(cfg.control),
          control::SafetyLimits::from_config(cfg.safety), cfg.control.period_ms * 1e-3) {
  dt_ = cfg.control.period_ms * 1e-3;
  decim_ = std::max(1, static_cast<int>(std::lround(dt_ / plant_.dt())));
  fx_filt_.design(cfg.sensor.filter_cutoff_hz, 1.0 / plant_.dt());
  fz_filt_.design(cfg.sensor.filter_cutoff_hz, 1.0 / plant_.dt());
  // Initial tare in free air.
  rot_ = tool_rotation(plant_.arm().wrist());
  for (int i = 0; i < 100; ++i) {
    plant_.step();
    tare_ += plant_.sensor_reading().force_n;
  }
  tare_ /= 100.0;
  tare_q6_ = plant_.arm().wrist();
  fx_filt_.reset(0);
  fz_filt_.reset(0);
  sensor_stamp_ = plant_.time_ns();
}

control::SequencerOutput LockstepCell::rt_tick() noexcept {
  control::SequencerInput in;
  in.now_ns = plant_.time_ns();
  in.fx_n = fx_;
  in.fz_n = fz_;
  const Vec3& p = plant_.arm().position();
  for (int i = 0; i < 3; ++i) in.tcp_m[i] = p[i];
  in.q6_rad = plant_.arm().wrist();
  in.motion_done = plant_.arm().motion_done();
  in.safety.sensor_stamp_ns = sensor_stamp_;
  in.safety.robot_stamp_ns = in.now_ns;

  const auto out = seq_.rt_tick(in);
  // Tare at the start of every approach (free air, current wrist angle), as the daemon does.
  if (out.phase == common::Phase::kApproach && last_phase_ != common::Phase::kApproach) {
    tare_left_ = 50;
    tare_sum_.setZero();
    // The sequencer approaches a new position each time: a fresh cross-section of the food
    // (the plant is 2-D; the previous crack belongs to the previous position).
    if (approaches_++ > 0) plant_.start_slice(approaches_);
  }
  last_phase_ = out.phase;

  auto& arm = plant_.arm();
  const auto& c = out.cmd;
  switch (c.kind) {
    case control::MotionCommand::kSpeedL:
      arm.command_velocity(Vec3(c.v_mps[0], c.v_mps[1], c.v_mps[2]), c.accel);
      break;
    case control::MotionCommand::kStop:
      arm.command_stop(c.accel);
      applied_seq_ = c.seq;
      break;
    case control::MotionCommand::kMoveL:
      if (c.seq != applied_seq_)
        arm.command_move(Vec3(c.target_m[0], c.target_m[1], c.target_m[2]), c.speed, c.accel);
      applied_seq_ = c.seq;
      break;
    case control::MotionCommand::kMoveWrist:
      if (c.seq != applied_seq_) arm.command_wrist(c.q6_rad);
      applied_seq_ = c.seq;
      break;
    case control::MotionCommand::kNone:
      break;
  }
  for (int i = 0; i < decim_; ++i) {
    plant_.step();
    const double q6 = plant_.arm().wrist();
    if (q6 != tare_q6_) {
      rot_ = tool_rotation(q6);
      tare_q6_ = q6;
    }
    const Vec3& f = plant_.sensor_reading().force_n;
    if (tare_left_ > 0) {
      tare_sum_ += f;
      if (--tare_left_ == 0) tare_ = tare_sum_ / 50.0;
    }
    const Vec3 d = f - tare_;
    const double mx = -(rot_(0, 0) * d.x() + rot_(0, 1) * d.y() + rot_(0, 2) * d.z());
    const double mz = -(rot_(2, 0) * d.x() + rot_(2, 1) * d.y() + rot_(2, 2) * d.z());
    fx_ = fx_filt_.rt_step(mx);
    fz_ = fz_filt_.rt_step(mz);
    if (!sensor_silent_) sensor_stamp_ = plant_.time_ns();
  }
  return out;
}

control::SequencerOutput LockstepCell::run_until_settled(double max_s) {
  control::SequencerOutput out;
  const double t_end = time_s() + max_s;
  bool started = false;
  while (time_s() < t_end) {
    out = rt_tick();
    const auto ph = out.phase;
    if (ph != common::Phase::kIdle && ph != common::Phase::kDone) started = true;
    if (ph == common::Phase::kFault) return out;
    if (started && (ph == common::Phase::kIdle || ph == common::Phase::kDone)) return out;
  }
  return out;
}

}  // namespace robocut::sim
