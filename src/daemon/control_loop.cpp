#include "robocut/daemon/control_loop.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace robocut::daemon {

using common::Fault;
using common::Phase;

ControlLoop::ControlLoop(const common::Config& cfg, const control::SequencerConfig& sc,
                         control::ControlIo& io, double ft_rate_hz)
    : io_(io),
      step_(cfg, sc, ft_rate_hz),
      seq_(step_.sequencer()),
      mailbox_(cfg.learn),
      agent_(cfg, mailbox_, &agent_events_, learn::AgentOptions{}),
      meter_(learn::RewardParams::from_config(cfg)),
      random_init_episodes_(cfg.learn.random_init_episodes) {
  const auto rows = static_cast<std::size_t>(
      std::max(1.0, std::ceil(cfg.safety.blackbox_seconds / (cfg.control.period_ms * 1e-3))));
  box_.resize(rows);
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
  if (k == EventKind::kSliceFinished) {
    e.slice_stats = seq_.last_slice();
    e.tuned_point = tuned_.last_taken();  // the next slice has not started: this slice's point
  }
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
      const bool idle = seq_.phase() == Phase::kIdle || seq_.phase() == Phase::kDone;
      if (r.ppo && idle) {  // (busy: refused below; the running cut's agent is not touched)
        learn::AgentOptions ao;
        ao.learning = r.learning;
        ao.random_init_episodes = random_init_episodes_;
        ao.seed = r.seed;
        agent_.rt_restart(ao);
        src = agent_.source({r.fz_n, r.vs_mps});
      } else if (r.tuned && idle) {
        src = tuned_.source({r.fz_n, r.vs_mps * 100, 0});  // id 0: the start point
      }
      ok = seq_.request_cut(r.count, src);
      if (ok) policy_active_.store(r.ppo, std::memory_order_relaxed);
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

void ControlLoop::rt_safe_stop() noexcept { (void)io_.rt_safe_stop(seq_.config().stop_decel_mps2); }

void ControlLoop::rt_tick(common::TimeNs now) noexcept {
  ++tick_;
  // ---- requests: the operator's first (a stop must never wait behind the learner)
  ControlRequest req;
  while (from_command_.try_pop(req)) rt_handle(req);
  while (from_learner_.try_pop(req)) rt_handle(req);

  if (armed_.load(std::memory_order_acquire) && !step_.armed()) step_.arm();
  const control::StepOutput so = step_.rt_tick(now, io_);
  const control::SequencerOutput& out = so.seq;
  const control::SequencerInput& in = so.in;
  const auto& rs = so.robot;
  const auto& c = out.cmd;
  const bool armed = so.armed;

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
  for (int i = 0; i < 6; ++i) {
    r.wrench[i] = so.wrench[i];
    r.raw_wrench[i] = so.raw_wrench[i];
  }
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
  r.q6_rad = rs.q6_rad;
  r.motion_done = in.motion_done;
  // The paper's metrics of every cut, and the agent's reward, from this tick's row.
  r.t_s = common::ns_to_s(now);
  if (policy_active_.load(std::memory_order_relaxed)) agent_.rt_on_row(r);
  const bool slice_measured = meter_.rt_add(r);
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
  st.fx_n = so.wrench[0];
  st.fz_n = so.wrench[2];
  for (int i = 0; i < 6; ++i) st.wrench[i] = so.wrench[i];
  for (int i = 0; i < 3; ++i) st.tcp_m[i] = rs.tcp_pose[i];
  st.q6_rad = rs.q6_rad;
  st.sp_fz_n = out.sp_applied.fz_target_n;
  st.sp_vs_mps = out.sp_applied.vs_mps;
  st.cmd_vx_mps = r.cmd_vx_mps;
  st.cmd_vz_mps = r.cmd_vz_mps;
  st.limits = out.ctrl.limits;
  st.robot_connected = io_.rt_robot_connected();
  st.armed = armed;
  st.robot_seen = so.have_robot;
  st.ft_seen = step_.ft_samples() > 0;
  st.safety_mode = rs.safety_mode;
  st.robot_mode = rs.robot_mode;
  st.program_state = rs.program_state;
  st.program_running = in.safety.program_running;
  st.digital_in = rs.digital_in;
  st.job = job_;
  st.ft_samples = step_.ft_samples();
  st.commands_sent = step_.sent();
  st.send_failures = step_.send_failures();
  st.robot_read_misses = step_.robot_read_misses();
  st.sensor_age_ms = step_.ft_samples() > 0 ? static_cast<double>(now - so.ft_stamp_ns) * 1e-6 : -1;
  st.robot_age_ms = so.have_robot ? static_cast<double>(now - rs.stamp_ns) * 1e-6 : -1;
  {
    const auto& sc = seq_.config();
    const int k = seq_.knife();
    st.start_z_m = sc.tcp_z_for_edge(k, sc.start_edge_m[2]);
    st.board_z_m = sc.tcp_z_for_edge(k, sc.board_z_m);
  }
  slot_.write(st);
  // Fault and job-end events last: whoever handles them sees this tick's status and black box.
  if (slice_measured) {
    ControlEvent e;
    e.kind = EventKind::kSliceMetrics;
    e.job = job_;
    e.request = job_kind_;
    e.phase = out.phase;
    e.slice = meter_.last().slice;
    e.metrics = meter_.last();
    e.t_ns = now;
    e.tick = tick_;
    (void)events_.try_push(e);
  }
  if (fault_now) rt_emit(EventKind::kFault, now, out.fault);
  if (job_active_) {
    const bool idle = out.phase == Phase::kIdle || out.phase == Phase::kDone;
    if (!idle) job_started_ = true;
    if (out.phase == Phase::kFault || (job_started_ && idle)) {
      rt_emit(EventKind::kJobDone, now, out.fault);
      job_active_ = false;
      policy_active_.store(false, std::memory_order_relaxed);
    }
  }
  last_phase_ = out.phase;
  ticks_.store(tick_, std::memory_order_release);
}

}  // namespace robocut::daemon
