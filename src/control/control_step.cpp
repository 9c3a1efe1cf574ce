#include "robocut/control/control_step.hpp"

#include <cmath>

namespace robocut::control {

using common::Fault;
using common::Phase;

ControlStep::ControlStep(const common::Config& cfg, const SequencerConfig& sc, double ft_rate_hz)
    : seq_(sc, ControllerParams::from_config(cfg.control), SafetyLimits::from_config(cfg.safety),
           cfg.control.period_ms * 1e-3),
      mount_(SensorMount::from_config(cfg.sensor)),
      dt_(cfg.control.period_ms * 1e-3),
      tare_samples_(cfg.sensor.tare_samples) {
  meas_.design(cfg.sensor.filter_cutoff_hz, ft_rate_hz);
}

StepOutput ControlStep::rt_tick(common::TimeNs now, ControlIo& io) noexcept {
  ++tick_;
  StepOutput o;
  o.armed = armed_;
  // ---- robot. A missed read keeps the last good state: its stamp keeps ageing, so a receive
  // thread that really stops still latches robot_stale after the configured age, and one that
  // was only preempted mid-write costs nothing.
  {
    common::RobotFeedback fresh;
    if (io.rt_robot(fresh)) {
      rs_ = fresh;
      robot_seen_ = true;
    } else if (robot_seen_) {
      ++robot_misses_;
    }
  }
  o.robot = rs_;
  o.have_robot = robot_seen_;

  // ---- force, in the task frame at the sensor's pose (TCP, tool offset, adapter).
  const SensorPose& sp = pose_.rt_update(rs_, mount_);
  meas_.rt_orient(sp.r_bs, sp.lever_b);
  ft::FtSample s;
  while (io.rt_next_ft(s)) {
    meas_.rt_push(s.comp);
    for (int i = 0; i < 6; ++i) raw_[i] = s.raw[i];
    ft_stamp_ = s.t_ns;
    ft_status_ = s.status;
  }
  for (int i = 0; i < 6; ++i) {
    o.wrench[i] = meas_.wrench()[i];
    o.raw_wrench[i] = raw_[i];
  }
  o.ft_stamp_ns = ft_stamp_;
  o.ft_status = ft_status_;

  SequencerInput& in = o.in;
  in.now_ns = now;
  in.fx_n = meas_.fx();
  in.fz_n = meas_.fz();
  for (int i = 0; i < 6; ++i) in.wrench[i] = meas_.wrench()[i];
  for (int i = 0; i < 3; ++i) in.tcp_m[i] = rs_.tcp_pose[i];
  in.q6_rad = rs_.q6_rad;
  in.motion_done = robot_seen_ && rs_.motion_done;
  in.safety.sensor_stamp_ns = meas_.samples() > 0 ? ft_stamp_ : 0;
  in.safety.robot_stamp_ns = robot_seen_ ? rs_.stamp_ns : 0;
  in.safety.safety = rs_.safety;
  in.safety.robot_running = rs_.robot_running;
  in.safety.program_running = robot_seen_ && rs_.program_running;

  if (armed_) {
    if (!io.rt_robot_connected()) seq_.rt_latch_fault(Fault::kConnectionLost);
    if (const Fault sf = io.rt_sensor_fault(); sf != Fault::kNone) seq_.rt_latch_fault(sf);
    o.seq = seq_.rt_tick(in);
  }
  // ---- the command, every tick (it feeds the program's input watchdog)
  o.sent = io.rt_command(o.seq.cmd);
  if (o.sent) {
    ++sent_;
  } else {
    ++send_fail_;
  }
  // Tare in free air at the start of every approach, and at the end of a knife switch (lifted,
  // at rest): without a gravity model turning wrist 3 by 180 degrees turns the mount's weight in
  // the sensor frame, and the idle reading would be off by twice it until the next approach.
  const bool approach = o.seq.phase == Phase::kApproach && last_phase_ != Phase::kApproach;
  const bool switched = o.seq.phase == Phase::kIdle && last_phase_ == Phase::kKnifeSwitch;
  if (approach || switched) {
    io.rt_tare(tare_samples_);
    o.tare_requested = true;
  }
  last_phase_ = o.seq.phase;
  return o;
}

}  // namespace robocut::control
