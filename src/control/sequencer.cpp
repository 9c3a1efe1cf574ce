#include "robocut/control/sequencer.hpp"

#include <algorithm>
#include <cmath>

#include "robocut/common/knife.hpp"

namespace robocut::control {

using common::Fault;
using common::Phase;

SequencerConfig SequencerConfig::from_config(const common::Config& cfg) {
  SequencerConfig sc;
  for (std::size_t i = 0; i < 3; ++i) {
    sc.start_edge_m[i] = cfg.cell.start_edge_m[i];
    for (std::size_t k = 0; k < 2; ++k) sc.edge_offset_m[k][i] = cfg.cell.edge_offset_m[k][i];
  }
  sc.board_z_m = cfg.cell.board_z_m;
  sc.stop_decel_mps2 = cfg.control.stop_decel_mps2;
  sc.slice_thickness_m = cfg.cell.slice_thickness_m;
  sc.retract_m = cfg.cell.retract_m;
  sc.move_speed_mps = cfg.cell.move_speed_mps;
  sc.move_accel_mps2 = cfg.cell.move_accel_mps2;
  sc.contact_force_n = cfg.control.contact_force_n;
  {
    // The tare averages tare_samples at the stream's rate, then the 2nd-order low-pass takes
    // about 1 / cutoff to follow the zero's step; one tick more for the request to reach the
    // sensor's thread. A file source plays at its recording's rate: 1 kHz assumed.
    const double rate = cfg.sensor.stream_rate_hz() > 0 ? cfg.sensor.stream_rate_hz() : 1000.0;
    const double settle_s =
        cfg.sensor.tare_samples / rate + 1.0 / std::max(cfg.sensor.filter_cutoff_hz, 1e-3);
    sc.tare_settle_ticks =
        static_cast<int>(std::ceil(settle_s / (cfg.control.period_ms * 1e-3))) + 1;
  }
  sc.approach_speed_mps = cfg.control.approach_speed_mps;
  sc.slice_timeout_s = cfg.safety.slice_timeout_s;
  sc.policy_decimation = cfg.control.policy_decimation;
  return sc;
}

Sequencer::Sequencer(const SequencerConfig& cfg, const ControllerParams& ctrl,
                     const SafetyLimits& limits, double dt)
    : cfg_(cfg), ctrl_(ctrl), safety_(limits), dt_(dt) {
  slice_y_ = cfg.start_edge_m[1];
}

MotionCommand Sequencer::move_edge_to(const double edge[3]) noexcept {
  double tcp[3];
  for (int i = 0; i < 3; ++i) tcp[i] = edge[i] - cfg_.edge_offset_m[knife_][i];
  return move_tcp_to(tcp);
}

MotionCommand Sequencer::move_tcp_to(const double t[3]) noexcept {
  MotionCommand c;
  c.kind = MotionCommand::kMoveL;
  for (int i = 0; i < 3; ++i) c.target_m[i] = t[i];
  c.speed = cfg_.move_speed_mps;
  c.accel = cfg_.move_accel_mps2;
  c.seq = ++seq_;
  return c;
}

MotionCommand Sequencer::stop_cmd() noexcept {
  MotionCommand c;
  c.kind = MotionCommand::kStop;
  c.accel = cfg_.stop_decel_mps2;
  c.seq = ++seq_;
  return c;
}

namespace {
bool idle_like(Phase p) { return p == Phase::kIdle || p == Phase::kDone; }
/// Faults after which the robot itself is not in a state to move: no retract.
bool robot_side(Fault f) {
  return f == Fault::kProtectiveStop || f == Fault::kSafeguardStop || f == Fault::kEmergencyStop ||
         f == Fault::kSafetyFault || f == Fault::kRobotMode || f == Fault::kProgramNotRunning ||
         f == Fault::kRobotStale || f == Fault::kConnectionLost;
}
}  // namespace

bool Sequencer::request_home() noexcept {
  if (!idle_like(phase_)) return false;
  go(Phase::kHome, Step::kMoveAbove);
  issued_ = false;
  ticks_in_phase_ = 0;
  return true;
}

bool Sequencer::request_trial_cut(SetPoints sp, int samples) noexcept {
  if (!idle_like(phase_) || samples < 1 || samples > TrialResult::kMaxSamples) return false;
  sp_ = sp;
  trial_target_ = samples;
  trial_.samples = 0;
  after_approach_ = Phase::kTrialCut;
  go(Phase::kApproach, Step::kMoveAbove);
  issued_ = false;
  ticks_in_phase_ = 0;
  return true;
}

bool Sequencer::request_cut(int slices, const SetPointSource& src) noexcept {
  if (!idle_like(phase_) || slices < 1) return false;
  src_ = src;
  sp_ = src.fixed;
  slices_left_ = slices;
  slice_ = -1;  // slices are numbered per cut request
  slices_done_ = 0;
  after_approach_ = Phase::kCutting;
  go(Phase::kApproach, Step::kMoveAbove);
  issued_ = false;
  ticks_in_phase_ = 0;
  return true;
}

bool Sequencer::request_switch_knife() noexcept {
  if (!idle_like(phase_)) return false;
  go(Phase::kKnifeSwitch, Step::kLift);
  issued_ = false;
  ticks_in_phase_ = 0;
  return true;
}

void Sequencer::request_stop() noexcept { safety_.rt_latch(Fault::kOperatorStop); }

bool Sequencer::request_reset() noexcept {
  if (phase_ != Phase::kFault) return false;
  safety_.reset();
  go(Phase::kIdle, Step::kNone);
  issued_ = false;
  return true;
}

bool Sequencer::set_cell(const double start_edge_m[3], double board_z_m) noexcept {
  if (!idle_like(phase_)) return false;
  for (int i = 0; i < 3; ++i) cfg_.start_edge_m[i] = start_edge_m[i];
  cfg_.board_z_m = board_z_m;
  slice_y_ = start_edge_m[1];
  return true;
}

SequencerOutput Sequencer::rt_tick(const SequencerInput& in) noexcept {
  SequencerOutput out;
  ++ticks_in_phase_;
  const double t_slice = common::ns_to_s(in.now_ns - slice_t0_);
  // The knife that is down decides where the edge is (the last one seen down while turning).
  // Evaluated when the wrist angle changes (it turns only for a knife switch; a cosine a tick).
  if (in.q6_rad != knife_q6_) {
    knife_q6_ = in.q6_rad;
    if (const auto k = common::knife_down(in.q6_rad)) knife_ = static_cast<int>(*k);
  }
  const double* off = cfg_.edge_offset_m[knife_];
  const double edge_z = in.tcp_m[2] + off[2];
  const bool at_board = edge_z <= cfg_.board_z_m + cfg_.board_margin_m;

  // ---- Safety, every tick, before any command goes out.
  SafetyInput si = in.safety;
  si.now_ns = in.now_ns;
  for (int i = 0; i < 6; ++i) si.wrench[i] = in.wrench[i];
  si.wrench[0] = in.fx_n;  // the controller's own inputs win where a driver set only these
  si.wrench[2] = in.fz_n;
  for (int i = 0; i < 3; ++i) si.edge_m[i] = in.tcp_m[i] + off[i];
  si.slice_active = phase_ == Phase::kCutting;
  si.slice_elapsed_s = t_slice;
  const Fault f = safety_.rt_check(si);
  if (f != Fault::kNone && phase_ != Phase::kFault) {
    go(Phase::kFault, Step::kNone);
    retract_after_fault_ = !robot_side(f);
    issued_ = false;
    ticks_in_phase_ = 0;
    out.cmd = stop_cmd();  // zero velocity first
    out.phase = phase_;
    out.fault = f;
    return out;
  }
  out.fault = f;

  auto motion_finished = [&] { return issued_ && ticks_in_phase_ > 2 && in.motion_done; };

  switch (phase_) {
    case Phase::kFault:
      // Stopped; then lift the knife out of the food when the robot itself can move.
      if (retract_after_fault_ && !issued_ && ticks_in_phase_ > 20) {
        const double up[3] = {in.tcp_m[0], in.tcp_m[1], in.tcp_m[2] + cfg_.retract_m};
        out.cmd = move_tcp_to(up);
        issued_ = true;
      }
      break;

    case Phase::kIdle:
    case Phase::kDone:
      break;

    case Phase::kHome:
      if (!issued_) {
        out.cmd = move_edge_to(cfg_.start_edge_m);
        issued_ = true;
        ticks_in_phase_ = 1;
      } else if (motion_finished()) {
        slice_y_ = cfg_.start_edge_m[1];
        go(Phase::kIdle, Step::kNone);
      }
      break;

    case Phase::kApproach:
      if (step_ == Step::kMoveAbove) {
        if (!issued_) {
          const double above[3] = {cfg_.start_edge_m[0], slice_y_, cfg_.start_edge_m[2]};
          out.cmd = move_edge_to(above);
          issued_ = true;
          ticks_in_phase_ = 1;
        } else if (motion_finished()) {
          begin_descent();  // ticks_in_phase_ runs on from the approach's start (the tare)
        }
      } else {  // descend slowly until the food pushes back
        out.cmd.kind = MotionCommand::kSpeedL;
        out.cmd.v_mps[2] = -cfg_.approach_speed_mps;
        out.cmd.accel = cfg_.move_accel_mps2;
        // Contact: the food pushes back by contact_force_n against the free-air reading of the
        // first baseline_ticks of the descent (pressing down reads negative), for contact_ticks
        // ticks in a row. Relative and debounced, so a tare error or drift in free air and the
        // sensor noise do not count, and soft tofu (under 1 N) still does.
        // The baseline waits for the tare the approach started with: before it has settled the
        // reading still carries the old zero (with the sensor's drift since), which a stale or
        // early baseline would take for contact in the air, or for no contact in the food.
        if (ticks_in_phase_ <= static_cast<std::uint64_t>(std::max(cfg_.tare_settle_ticks, 0))) {
          contact_run_ = 0;
        } else if (baseline_n_ < cfg_.baseline_ticks) {
          baseline_sum_ += in.fz_n;
          ++baseline_n_;
          contact_run_ = 0;
        } else {
          const double rel = in.fz_n - baseline_sum_ / baseline_n_;
          contact_run_ = rel <= -cfg_.contact_force_n ? contact_run_ + 1 : 0;
        }
        if (contact_run_ >= cfg_.contact_ticks) {
          contact_run_ = 0;
          contact_z_ = in.tcp_m[2];
          slice_t0_ = in.now_ns;
          ctrl_.reset(in.tcp_m[0], in.fz_n, -cfg_.approach_speed_mps, 0.0);
          cur_ = SliceStats{};
          ep_reversals0_ = 0;
          ep_t0_s_ = 0;
          board_t_ = -1;
          for (int i = 0; i < 3; ++i) last_pos_[i] = in.tcp_m[i];
          if (after_approach_ == Phase::kCutting) ++slice_;
          go(after_approach_, Step::kWorking);
          ticks_in_phase_ = 0;
        } else if (at_board) {
          // Down to the board without touching anything: no food here.
          slices_left_ = 0;
          go(Phase::kRetract, Step::kLift);
          contact_z_ = in.tcp_m[2];
          issued_ = false;
        }
      }
      break;

    case Phase::kTrialCut: {
      const auto c = ctrl_.rt_step(sp_, {in.fz_n, in.tcp_m[0]}, dt_);
      out.ctrl = c;
      out.cmd.kind = MotionCommand::kSpeedL;
      out.cmd.v_mps[0] = c.vx_mps;
      out.cmd.v_mps[2] = c.vz_mps;
      out.cmd.accel = cfg_.move_accel_mps2;
      trial_.fx[static_cast<std::size_t>(trial_.samples)] = in.fx_n;
      trial_.fz[static_cast<std::size_t>(trial_.samples)] = in.fz_n;
      trial_.z[static_cast<std::size_t>(trial_.samples)] = in.tcp_m[2];
      if (++trial_.samples >= trial_target_) {
        out.trial_finished = true;
        out.cmd = stop_cmd();
        go(Phase::kRetract, Step::kLift);
        issued_ = false;
      }
      break;
    }

    case Phase::kCutting: {
      // Episodes completed before this tick: a row belongs to the episode whose stroke it
      // finishes, and the next episode (and its first policy step) starts on the tick after.
      const int episode = cur_.episodes;
      const double dz = in.tcp_m[2] - last_pos_[2];
      if (src_.policy != nullptr) {
        const bool first = ticks_in_phase_ <= 1;
        const bool new_episode = first || episode != policy_episode_;
        if (new_episode || ticks_since_policy_ >= cfg_.policy_decimation) {
          PolicyObservation ob;
          ob.vx_mps = (in.tcp_m[0] - last_pos_[0]) / dt_;
          ob.vz_mps = dz / dt_;
          ob.fx_n = in.fx_n;
          ob.fz_n = in.fz_n;
          ob.sp = sp_;
          ob.slice = slice_;
          ob.episode = episode;
          ob.slice_start = first;
          ob.episode_start = new_episode;
          src_.policy(src_.ctx, ob, sp_);
          // The contact tick's row (phase cutting, before the first policy tick) opens the
          // slice's first step in the reward meter: count it, so the meter's 10-row steps and
          // the policy's steps end on the same rows.
          ticks_since_policy_ = first ? 1 : 0;
          policy_episode_ = episode;
        }
        ++ticks_since_policy_;
      }
      const auto c = ctrl_.rt_step(sp_, {in.fz_n, in.tcp_m[0]}, dt_);
      out.ctrl = c;
      cur_.peak_fz_n = std::max(cur_.peak_fz_n, std::abs(in.fz_n));
      cur_.peak_fx_n = std::max(cur_.peak_fx_n, std::abs(in.fx_n));
      // Work split per axis (E^x, E^z of the paper), summed as magnitudes at the end.
      work_x_ += in.fx_n * (in.tcp_m[0] - last_pos_[0]);
      work_z_ += in.fz_n * dz;
      for (int i = 0; i < 3; ++i) last_pos_[i] = in.tcp_m[i];
      // An episode is one back-and-forth stroke (two reversals) while sawing, chop_episode_s
      // while chopping; counted from where the last one ended, so it stays monotone when a
      // policy switches between sawing and chopping.
      const double ep_len = t_slice - ep_t0_s_;
      if (c.reversals >= ep_reversals0_ + 2 || (c.vs_mps <= 0 && ep_len >= cfg_.chop_episode_s) ||
          ep_len >= cfg_.episode_timeout_s) {
        ++cur_.episodes;
        ep_reversals0_ = c.reversals;
        ep_t0_s_ = t_slice;
      }
      out.episode = episode;
      out.cmd.kind = MotionCommand::kSpeedL;
      out.cmd.v_mps[0] = c.vx_mps;
      out.cmd.v_mps[2] = c.vz_mps;
      out.cmd.accel = cfg_.move_accel_mps2;
      // The edge at the board: the slice is through; it ends once the knife presses on the board
      // with the target force, or after the dwell.
      if (at_board && board_t_ < 0) board_t_ = t_slice;
      const bool pressed =
          board_t_ >= 0 && (std::abs(in.fz_n) >= 0.95 * std::abs(sp_.fz_target_n) ||
                            t_slice - board_t_ >= cfg_.board_dwell_s);
      if (pressed || (board_t_ < 0 && t_slice >= cfg_.slice_timeout_s)) {
        cur_.cut = board_t_ >= 0;
        if (!cur_.cut) out.ctrl.limits |= common::kLimitSliceTimeout;  // into the log row
        cur_.time_s = cur_.cut ? board_t_ : t_slice;
        cur_.duration_s = t_slice;
        board_t_ = -1;
        cur_.energy_j = std::abs(work_x_) + std::abs(work_z_);
        cur_.work_x_j = work_x_;
        cur_.work_z_j = work_z_;
        work_x_ = work_z_ = 0;
        last_slice_ = cur_;
        ++slices_done_;
        --slices_left_;
        out.slice_finished = true;
        out.cmd = stop_cmd();
        go(Phase::kRetract, Step::kLift);
        issued_ = false;
      }
      break;
    }

    case Phase::kRetract:
      if (!issued_) {
        const double up[3] = {in.tcp_m[0], in.tcp_m[1],
                              std::max(contact_z_ + cfg_.retract_m, in.tcp_m[2])};
        out.cmd = move_tcp_to(up);
        issued_ = true;
        ticks_in_phase_ = 1;
      } else if (motion_finished()) {
        issued_ = false;
        if (after_approach_ == Phase::kTrialCut) {
          // A trial cut consumes a cross-section: the next approach starts a slice further on.
          slice_y_ += cfg_.slice_thickness_m;
          go(Phase::kIdle, Step::kNone);
        } else if (slices_left_ > 0) {
          go(Phase::kAdvance, Step::kAdvance);
        } else {
          go(Phase::kDone, Step::kNone);
        }
      }
      break;

    case Phase::kAdvance:
      if (!issued_) {
        slice_y_ += cfg_.slice_thickness_m;
        const double next[3] = {cfg_.start_edge_m[0], slice_y_, edge_z};
        out.cmd = move_edge_to(next);
        issued_ = true;
        ticks_in_phase_ = 1;
      } else if (motion_finished()) {
        // Straight into the descent, with a fresh baseline (after the tare this approach
        // starts): the last slice's was taken before the sensor drifted and before its re-zero.
        go(Phase::kApproach, Step::kDescend);
        begin_descent();
        ticks_in_phase_ = 0;  // the tare is requested now (ControlStep, at the approach's start)
      }
      break;

    case Phase::kKnifeSwitch:
      if (step_ == Step::kLift) {
        if (!issued_) {
          const double up[3] = {
              in.tcp_m[0], in.tcp_m[1],
              std::max(in.tcp_m[2], cfg_.tcp_z_for_edge(knife_, cfg_.start_edge_m[2]))};
          out.cmd = move_tcp_to(up);
          issued_ = true;
          ticks_in_phase_ = 1;
        } else if (motion_finished()) {
          const auto target =
              common::knife_switch_target(in.q6_rad, cfg_.wrist_min_rad, cfg_.wrist_max_rad);
          if (!target) {
            safety_.rt_latch(Fault::kInternal);  // cannot turn either way inside the range
            break;
          }
          wrist_target_ = *target;
          step_ = Step::kTurn;
          issued_ = false;
        }
      } else {
        if (!issued_) {
          out.cmd.kind = MotionCommand::kMoveWrist;
          out.cmd.q6_rad = wrist_target_;
          out.cmd.speed = cfg_.wrist_speed_rps;
          out.cmd.seq = ++seq_;
          issued_ = true;
          ticks_in_phase_ = 1;
        } else if (motion_finished() &&
                   std::abs(in.q6_rad - wrist_target_) < cfg_.wrist_tolerance_rad) {
          go(Phase::kIdle, Step::kNone);  // confirmed by the joint angle
          issued_ = false;
        }
      }
      break;

    default:
      break;
  }
  out.phase = phase_;
  out.slice = (phase_ == Phase::kCutting) ? slice_ : -1;
  out.sp_applied = sp_;
  return out;
}

}  // namespace robocut::control
