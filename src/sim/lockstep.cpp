#include "robocut/sim/lockstep.hpp"

#include <algorithm>
#include <cmath>

#include "robocut/common/error.hpp"

namespace robocut::sim {

log::LogRecord log_record(const control::StepOutput& o, double t_s) {
  log::LogRecord r;
  r.t_s = t_s;
  for (int i = 0; i < 6; ++i) {
    r.wrench[i] = o.wrench[i];
    r.raw_wrench[i] = o.raw_wrench[i];
    r.tcp_pose[i] = o.robot.tcp_pose[i];
    r.tcp_speed[i] = o.robot.tcp_speed[i];
  }
  r.target_fz_n = o.seq.sp_applied.fz_target_n;
  r.target_vs_mps = o.seq.sp_applied.vs_mps;
  const bool speedl = o.seq.cmd.kind == common::MotionCommand::kSpeedL;
  r.cmd_vx_mps = speedl ? o.seq.cmd.v_mps[0] : 0.0;
  r.cmd_vz_mps = speedl ? o.seq.cmd.v_mps[2] : 0.0;
  r.phase = o.seq.phase;
  r.fault = o.seq.fault;
  r.limits = o.seq.ctrl.limits;
  r.slice = o.seq.slice;
  r.episode = o.seq.episode;
  r.q6_rad = o.robot.q6_rad;
  r.motion_done = o.in.motion_done;
  return r;
}

Lockstep::Lockstep(const FoodLibrary& foods, const KnifeLibrary& knives, const common::Config& cfg)
    : foods_(foods), knives_(knives), cfg_(cfg) {}

SliceResult Lockstep::run_slice(const SliceSpec& spec, const SliceOptions& opt) const {
  auto cfg = cfg_;
  cfg.safety.slice_timeout_s = spec.timeout_s;
  LockstepOptions lo;
  lo.seed = spec.seed;
  lo.randomise = spec.randomise;
  lo.knife = spec.knife;
  lo.start_gap_m = 0.011;  // just above the approach's start (1 cm above the food)
  LockstepCell cell(foods_, knives_, cfg, spec.food, lo);
  SliceResult res;
  res.height_m = cell.plant().food_top_z_m();
  if (opt.keep_samples) {
    res.samples.reserve(static_cast<std::size_t>((spec.timeout_s + 1) / cell.step().dt_s()) + 4);
  }
  control::SetPointSource src;
  src.fixed = {spec.fz_n, spec.vs_cm_s * 0.01};
  if (!cell.sequencer().request_cut(1, src))
    throw Error("the lockstep sequencer refused the cut (not idle)");
  log::SessionLogWriter* log = opt.log;
  // The same meter a daemon session log is measured with, on the same rows.
  learn::SliceMeter meter(learn::RewardParams::from_config(cfg), res.height_m);
  const double t0 = cell.time_s();
  double contact_t = -1, contact_z = 0;
  bool finished = false;
  std::vector<ForceSample> descent;  // kept with keep_samples: the approach's descent
  if (opt.keep_samples) descent.reserve(static_cast<std::size_t>(3.0 / cell.step().dt_s()));
  // Approach (at most the fall from 1 cm at 1 cm/s and the board), the slice, the retract.
  const double max_s = spec.timeout_s + 30.0;
  while (cell.time_s() - t0 < max_s) {
    const auto& o = cell.rt_tick();
    const log::LogRecord row = log_record(o, cell.time_s() - t0);
    if (meter.rt_add(row)) res.metrics = meter.last();
    if (log != nullptr) {
      try {
        log->write(row);
      } catch (const std::exception& e) {
        // A failing log (disk full) must not stop the simulated cut, nor be lost.
        if (res.log_error.empty()) res.log_error = e.what();
        log = nullptr;
      }
    }
    if (o.seq.phase == common::Phase::kCutting) {
      if (contact_t < 0) {
        contact_t = cell.time_s();
        contact_z = o.robot.tcp_pose[2];
        // The descent before contact, re-timed from it (negative times).
        for (auto& x : descent) x.t_s -= contact_t;
        res.samples.insert(res.samples.begin(), descent.begin(), descent.end());
      }
      ++res.control_ticks;
      if (opt.keep_samples)
        res.samples.push_back({cell.time_s() - contact_t, o.wrench[0], o.wrench[2]});
    } else if (opt.keep_samples && contact_t < 0 && o.seq.phase == common::Phase::kApproach &&
               o.seq.cmd.kind == common::MotionCommand::kSpeedL) {
      descent.push_back({cell.time_s(), o.wrench[0], o.wrench[2]});
    }
    if (o.seq.slice_finished) {
      const auto& st = cell.sequencer().last_slice();
      res.cut = st.cut;
      res.time_s = st.time_s;
      res.energy_j = st.energy_j;
      res.work_x_j = st.work_x_j;
      res.work_z_j = st.work_z_j;
      res.peak_fz_n = st.peak_fz_n;
      res.peak_fx_n = st.peak_fx_n;
      res.episodes = st.episodes;
      res.descent_m = contact_z - o.robot.tcp_pose[2];
      res.crack_m = cell.plant().cut()->crack_m();
      finished = true;
    }
    if (o.seq.phase == common::Phase::kFault) {
      res.fault = o.seq.fault;
      break;
    }
    if (finished && (o.seq.phase == common::Phase::kDone || o.seq.phase == common::Phase::kIdle))
      break;
  }
  res.simulated_s = cell.time_s() - t0;
  return res;
}

control::TrialResult Lockstep::run_trial(const TrialSpec& spec) const {
  LockstepOptions lo;
  lo.seed = spec.seed;
  lo.randomise = spec.randomise;
  lo.knife = KnifeId::kFruit;  // trial cuts are made with the fruit knife (paper)
  lo.start_gap_m = 0.011;
  LockstepCell cell(foods_, knives_, cfg_, spec.food, lo);
  if (spec.cross_section > 0) cell.plant().start_slice(spec.cross_section);
  if (!cell.sequencer().request_trial_cut({spec.fz_n, spec.vs_cm_s * 0.01}, spec.samples))
    throw Error("the lockstep sequencer refused the trial cut");
  const auto out = cell.run_until_settled(60);
  if (out.phase == common::Phase::kFault) {
    throw Error("trial cut of " + spec.food +
                " faulted: " + std::string(common::fault_name(out.fault)));
  }
  return cell.sequencer().trial();
}

}  // namespace robocut::sim
