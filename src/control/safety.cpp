#include "robocut/control/safety.hpp"

#include <cmath>

namespace robocut::control {

using common::Fault;

SafetyLimits SafetyLimits::from_config(const common::SafetyConfig& s) {
  SafetyLimits l;
  l.force_limit_n = s.force_limit_n;
  l.torque_limit_nm = s.torque_limit_nm;
  l.sensor_max_age_ns = static_cast<common::TimeNs>(s.sensor_max_age_ms * 1e6);
  l.robot_max_age_ns = static_cast<common::TimeNs>(s.robot_max_age_ms * 1e6);
  l.slice_guard_s = s.slice_timeout_s + 2.0;
  l.reduced_mode_allowed = s.allow_reduced_mode;
  for (int i = 0; i < 3; ++i) {
    l.workspace_min_m[i] = s.workspace_min_m[static_cast<std::size_t>(i)];
    l.workspace_max_m[i] = s.workspace_max_m[static_cast<std::size_t>(i)];
  }
  return l;
}

Fault safety_state_fault(common::SafetyState s, bool reduced_allowed) noexcept {
  using common::SafetyState;
  switch (s) {
    case SafetyState::kNormal:
      return Fault::kNone;
    case SafetyState::kReduced:
      return reduced_allowed ? Fault::kNone : Fault::kReducedMode;
    case SafetyState::kProtectiveStop:
      return Fault::kProtectiveStop;
    case SafetyState::kSafeguardStop:
      return Fault::kSafeguardStop;
    case SafetyState::kEmergencyStop:
      return Fault::kEmergencyStop;
    case SafetyState::kFault:
      return Fault::kSafetyFault;
  }
  return Fault::kSafetyFault;
}

Fault SafetySupervisor::rt_check(const SafetyInput& in) noexcept {
  if (latched_ != Fault::kNone) return latched_;
  Fault f = Fault::kNone;
  bool finite = std::isfinite(in.cmd_mps[0]) && std::isfinite(in.cmd_mps[1]);
  for (double v : in.wrench) finite = finite && std::isfinite(v);
  for (double v : in.edge_m) finite = finite && std::isfinite(v);
  if (!finite) {
    f = Fault::kNonFinite;
  } else if (in.now_ns - in.sensor_stamp_ns > l_.sensor_max_age_ns) {
    f = Fault::kSensorStale;
  } else if (in.now_ns - in.robot_stamp_ns > l_.robot_max_age_ns) {
    f = Fault::kRobotStale;
  } else if (const Fault sf = safety_state_fault(in.safety, l_.reduced_mode_allowed);
             sf != Fault::kNone) {
    f = sf;
  } else if (!in.robot_running) {
    f = Fault::kRobotMode;
  } else if (!in.program_running) {
    f = Fault::kProgramNotRunning;
  } else {
    // All six axes: a lateral push (Fy) or a twist on the blade is as dangerous as Fz.
    for (int i = 0; i < 3; ++i) {
      if (std::abs(in.wrench[i]) > l_.force_limit_n) f = Fault::kForceLimit;
      if (std::abs(in.wrench[i + 3]) > l_.torque_limit_nm) f = Fault::kForceLimit;
    }
    if (f == Fault::kNone) {
      for (int i = 0; i < 3; ++i) {
        if (in.edge_m[i] < l_.workspace_min_m[i] || in.edge_m[i] > l_.workspace_max_m[i])
          f = Fault::kWorkspace;
      }
    }
    if (f == Fault::kNone && in.slice_active && in.slice_elapsed_s > l_.slice_guard_s)
      f = Fault::kSliceTimeout;
  }
  latched_ = f;
  return f;
}

}  // namespace robocut::control
