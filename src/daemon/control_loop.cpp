#include "robocut/daemon/control_loop.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "robocut/ft/gravity.hpp"
#include "robocut/ur/command_map.hpp"
#include "robocut/ur/register_map.hpp"

namespace robocut::daemon {

using common::Fault;
using common::Phase;

void task_frame_force(const double f[3], const double rv[3], double& fx, double& fz) noexcept {
  const Eigen::Vector3d r(rv[0], rv[1], rv[2]);
  const double angle = r.norm();
  Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
  if (angle > 1e-12) rot = Eigen::AngleAxisd(angle, r / angle).toRotationMatrix();
  const Eigen::Vector3d t = -(rot * Eigen::Vector3d(f[0], f[1], f[2]));
  fx = t.x();
  fz = t.z();
}

ControlLoop::ControlLoop(const common::Config& cfg, const control::SequencerConfig& sc,
                         ControlIo& io, double ft_rate_hz)
    : io_(io),
      seq_(sc, control::ControllerParams::from_config(cfg.control),
           control::SafetyLimits::from_config(cfg.safety), cfg.control.period_ms * 1e-3),
      dt_(cfg.control.period_ms * 1e-3) {
  fx_filt_.design(cfg.sensor.filter_cutoff_hz, ft_rate_hz);
  fz_filt_.design(cfg.sensor.filter_cutoff_hz, ft_rate_hz);
  const auto rows = static_cast<std::size_t>(
      std::max(1.0, std::ceil(cfg.safety.blackbox_seconds / (cfg.control.period_ms * 1e-3))));
  box_.resize(rows);
  // The first package of a session is an explicit stop (with the token): the registers may hold
  // what a dead session left there.
  const auto stop = ur::stop_registers(sc.stop_decel_mps2);
  last_cmd_ = stop.cmd;
  std::copy(stop.p, stop.p + 8, last_params_);
  last_discrete_seq_ = ur::regs::own_stop_seq(0);
  Status s;
  s.start_z_m = sc.tcp_z_for_edge(0, sc.start_edge_m[2]);
  s.board_z_m = sc.tcp_z_for_edge(0, sc.board_z_m);
  slot_.write(s);
}

std::vector<log::LogRecord> ControlLoop::blackbox() const {
  std::vector<log::LogRecord> out;
  if (!frozen_.load(std::memory_order_acquire)) return out;
  const std::size_t n = box_count_.load(std::memory_order_acquire);
  const std::size_t cap = box_.size();
  out.reserve(n);
  // box_next_ is not written while frozen: the oldest row is there once the ring has wrapped.
  const std::size_t first = n < cap ? 0 : box_next_;
  for (std::size_t i = 0; i < n; ++i) out.push_back(box_[(first + i) % cap]);
  return out;
}

void ControlLoop::rt_emit(EventKind k, common::TimeNs now, Fault f) noexcept {
  ControlEvent e;
  e.kind = k;
  e.job = job_;
  e.request = job_kind_;
  e.phase = seq_.phase();
  e.fault = f;
  e.slice = seq_.slices_done();
  e.t_ns = now;
  e.tick = tick_;
  if (k == EventKind::kSliceFinished) e.slice_stats = seq_.last_slice();
  (void)events_.try_push(e);  // a full event ring (nobody listening) drops events, never blocks
}

void ControlLoop::rt_handle(const ControlRequest& r) noexcept {
  bool ok = false;
  if (!armed_.load(std::memory_order_acquire)) {
    // Start-up: nothing is accepted before the program runs (a stop is what streams anyway).
    const std::uint64_t prev_job = job_;
    job_ = r.job;
    rt_emit(EventKind::kRefused, 0, common::Fault::kNone);
    job_ = prev_job;
    return;
  }
  switch (r.kind) {
    case RequestKind::kHome:
      ok = seq_.request_home();
      break;
    case RequestKind::kTrialCut:
      ok = seq_.request_trial_cut({r.fz_n, r.vs_mps}, r.count);
      break;
    case RequestKind::kCut: {
      control::SetPointSource src;
      src.fixed = {r.fz_n, r.vs_mps};
      ok = seq_.request_cut(r.count, src);
      break;
    }
    case RequestKind::kSwitchKnife:
      ok = seq_.request_switch_knife();
      break;
    case RequestKind::kStop:
      seq_.request_stop();
      ok = true;
      break;
    case RequestKind::kReset:
      ok = seq_.request_reset();
      break;
    case RequestKind::kSetCell:
      ok = seq_.set_cell(r.start_edge_m, r.board_z_m);
      break;
  }
  const std::uint64_t prev_job = job_;
  const RequestKind prev_kind = job_kind_;
  job_ = r.job;
  job_kind_ = r.kind;
  if (!ok) {
    rt_emit(EventKind::kRefused, 0, seq_.safety().latched());
    job_ = prev_job;
    job_kind_ = prev_kind;
    return;
  }
  rt_emit(EventKind::kAccepted, 0);
  const bool motion = r.kind == RequestKind::kHome || r.kind == RequestKind::kTrialCut ||
                      r.kind == RequestKind::kCut || r.kind == RequestKind::kSwitchKnife;
  if (motion) {
    job_active_ = true;
    job_started_ = false;
  } else {
    // stop/reset/set_cell finish at once; a running job keeps its id for its own end event.
    rt_emit(EventKind::kJobDone, 0);
    job_ = prev_job;
    job_kind_ = prev_kind;
  }
}

void ControlLoop::rt_safe_stop() noexcept {
  const auto stop = ur::stop_registers(seq_.config().stop_decel_mps2);
  // A new sequence number so the program treats it as a new command.
  last_discrete_seq_ = ur::regs::own_stop_seq(last_discrete_seq_);
  (void)io_.rt_send(stop.cmd, last_discrete_seq_, stop.p);
}

void ControlLoop::rt_tick(common::TimeNs now) noexcept {
  ++tick_;
  // ---- requests: the operator's first (a stop must never wait behind the learner)
  ControlRequest req;
  while (from_command_.try_pop(req)) rt_handle(req);
  while (from_learner_.try_pop(req)) rt_handle(req);

  // ---- measurements
  // A missed read keeps the last good state: its stamp keeps ageing, so a receive thread that
  // really stops still latches robot_stale after the configured age, and one that was only
  // preempted mid-write costs nothing.
  {
    ur::RobotState fresh;
    if (io_.rt_robot(fresh)) {
      rs_ = fresh;
      robot_seen_ = true;
    } else if (robot_seen_) {
      ++robot_misses_;
    }
  }
  const ur::RobotState& rs = rs_;
  const bool have_robot = robot_seen_;
  if (orient_ != nullptr && have_robot) {
    orient_->write(ft::Rotation::of(
        ft::rotvec_to_matrix(common::Vec3(rs.tcp_pose[3], rs.tcp_pose[4], rs.tcp_pose[5]))));
  }
  ft::FtSample s;
  while (io_.rt_next_ft(s)) {
    double fx = 0, fz = 0;
    task_frame_force(s.comp, rs.tcp_pose + 3, fx, fz);
    if (!filt_primed_) {
      fx_filt_.reset(fx);
      fz_filt_.reset(fz);
      filt_primed_ = true;
    }
    fx_ = fx_filt_.rt_step(fx);
    fz_ = fz_filt_.rt_step(fz);
    ft_stamp_ = s.t_ns;
    ft_status_ = s.status;
    ++ft_samples_;
  }

  control::SequencerInput in;
  in.now_ns = now;
  in.fx_n = fx_;
  in.fz_n = fz_;
  for (int i = 0; i < 3; ++i) in.tcp_m[i] = rs.tcp_pose[i];
  in.q6_rad = rs.q[5];
  in.motion_done = have_robot && ur::motion_done(rs, last_discrete_seq_);
  in.safety.sensor_stamp_ns = ft_samples_ > 0 ? ft_stamp_ : 0;
  in.safety.robot_stamp_ns = have_robot ? rs.received_ns : 0;
  in.safety.safety = ur::safety_state_of(rs.safety_mode);
  in.safety.robot_running = ur::robot_running(rs);
  in.safety.program_running = have_robot && ur::program_running(rs, io_.session_token());
  // Before the program has reported in (start-up), the loop only streams its stop: the
  // supervisor would find "program not running" in what is the expected order of things.
  const bool armed = armed_.load(std::memory_order_acquire);
  control::SequencerOutput out;
  if (armed) {
    if (!io_.rt_robot_connected()) seq_.rt_latch_fault(Fault::kConnectionLost);
    out = seq_.rt_tick(in);
  }

  // ---- command out: every tick (it feeds the program's input watchdog)
  const auto& c = out.cmd;
  if (c.kind != control::MotionCommand::kNone) {
    // A new command replaces the registers; kNone repeats the last one (a discrete command is
    // not re-executed: same sequence number; a speedl outside cutting has been superseded by a
    // stop or a move already).
    const auto reg = ur::to_registers(c);
    last_cmd_ = reg.cmd;
    std::copy(reg.p, reg.p + 8, last_params_);
    if (c.kind != control::MotionCommand::kSpeedL) last_discrete_seq_ = c.seq;
  }
  if (io_.rt_send(last_cmd_, last_discrete_seq_, last_params_)) {
    ++sent_;
  } else {
    ++send_fail_;
  }

  // Tare in free air at the start of every approach, as the lockstep cell does.
  if (out.phase == Phase::kApproach && last_phase_ != Phase::kApproach) io_.rt_tare(50);

  // ---- events
  if (out.phase != last_phase_) rt_emit(EventKind::kPhase, now, out.fault);
  if (out.trial_finished) {
    TrialRecord t;
    t.job = job_;
    t.result = seq_.trial();
    (void)trials_.try_push(t);
    rt_emit(EventKind::kTrialFinished, now);
  }
  if (out.slice_finished) rt_emit(EventKind::kSliceFinished, now);
  const bool fault_now = out.phase == Phase::kFault && last_phase_ != Phase::kFault;
  if (fault_now) {
    if (job_active_ && job_kind_ == RequestKind::kTrialCut) {
      TrialRecord t;
      t.job = job_;
      t.fault = out.fault;
      t.result.samples = 0;
      (void)trials_.try_push(t);
    }
  }

  // ---- log row, black box, status
  log::LogRecord r;
  r.wrench[0] = fx_;
  r.wrench[2] = fz_;
  for (int i = 0; i < 6; ++i) {
    r.tcp_pose[i] = rs.tcp_pose[i];
    r.tcp_speed[i] = rs.tcp_speed[i];
  }
  r.target_fz_n = out.sp_applied.fz_target_n;
  r.target_vs_mps = out.sp_applied.vs_mps;
  r.cmd_vx_mps = c.kind == control::MotionCommand::kSpeedL ? c.v_mps[0] : 0.0;
  r.cmd_vz_mps = c.kind == control::MotionCommand::kSpeedL ? c.v_mps[2] : 0.0;
  r.phase = out.phase;
  r.fault = out.fault;
  r.limits = out.ctrl.limits;
  r.slice = out.slice;
  r.episode = out.episode;
  r.q6_rad = rs.q[5];
  r.motion_done = in.motion_done;
  if (log::SessionRecorder* rec = rec_.load(std::memory_order_acquire)) {
    r.t_s = common::ns_to_s(now - rec_t0_.load(std::memory_order_relaxed));
    if (!rec->rt_push(r)) rows_dropped_.fetch_add(1, std::memory_order_relaxed);
  }
  if (!frozen_.load(std::memory_order_acquire)) {
    r.t_s = common::ns_to_s(now);
    box_[box_next_] = r;
    box_next_ = (box_next_ + 1) % box_.size();
    const std::size_t n = box_count_.load(std::memory_order_relaxed);
    if (n < box_.size()) box_count_.store(n + 1, std::memory_order_release);
    // The fault's own row is the last one kept: freeze now, before the fault event is queued.
    if (fault_now) frozen_.store(true, std::memory_order_release);
  }

  Status st;
  st.ticks = tick_;
  st.now_ns = now;
  st.phase = out.phase;
  st.fault = seq_.safety().latched();
  st.slice = out.slice;
  st.slices_done = seq_.slices_done();
  st.episode = out.episode;
  st.fx_n = fx_;
  st.fz_n = fz_;
  for (int i = 0; i < 3; ++i) st.tcp_m[i] = rs.tcp_pose[i];
  st.q6_rad = rs.q[5];
  st.sp_fz_n = out.sp_applied.fz_target_n;
  st.sp_vs_mps = out.sp_applied.vs_mps;
  st.cmd_vx_mps = r.cmd_vx_mps;
  st.cmd_vz_mps = r.cmd_vz_mps;
  st.limits = out.ctrl.limits;
  st.robot_connected = io_.rt_robot_connected();
  st.armed = armed;
  st.robot_seen = robot_seen_;
  st.ft_seen = ft_samples_ > 0;
  st.safety_mode = rs.safety_mode;
  st.robot_mode = rs.robot_mode;
  st.program_state = rs.out_int[ur::regs::kState - 24];
  st.program_running = in.safety.program_running;
  st.digital_in = rs.digital_in;
  st.job = job_;
  st.ft_samples = ft_samples_;
  st.commands_sent = sent_;
  st.send_failures = send_fail_;
  st.robot_read_misses = robot_misses_;
  st.sensor_age_ms = ft_samples_ > 0 ? static_cast<double>(now - ft_stamp_) * 1e-6 : -1;
  st.robot_age_ms = have_robot ? static_cast<double>(now - rs.received_ns) * 1e-6 : -1;
  {
    const auto& sc = seq_.config();
    const int k = seq_.knife();
    st.start_z_m = sc.tcp_z_for_edge(k, sc.start_edge_m[2]);
    st.board_z_m = sc.tcp_z_for_edge(k, sc.board_z_m);
  }
  slot_.write(st);
  // Fault and job-end events last: whoever handles them sees this tick's status and black box.
  if (fault_now) rt_emit(EventKind::kFault, now, out.fault);
  if (job_active_) {
    const bool idle = out.phase == Phase::kIdle || out.phase == Phase::kDone;
    if (!idle) job_started_ = true;
    if (out.phase == Phase::kFault || (job_started_ && idle)) {
      rt_emit(EventKind::kJobDone, now, out.fault);
      job_active_ = false;
    }
  }
  last_phase_ = out.phase;
  ticks_.store(tick_, std::memory_order_release);
}

}  // namespace robocut::daemon
