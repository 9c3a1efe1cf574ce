// The status reply (docs/api.md, "status"): the control loop's snapshot and every room's counters.
#include "daemon_impl.hpp"
#include "robocut/ur/command_map.hpp"

namespace robocut::daemon {

namespace {

const char* safety_state_name(common::SafetyState s) {
  switch (s) {
    case common::SafetyState::kNormal:
      return "normal";
    case common::SafetyState::kReduced:
      return "reduced";
    case common::SafetyState::kProtectiveStop:
      return "protective_stop";
    case common::SafetyState::kSafeguardStop:
      return "safeguard_stop";
    case common::SafetyState::kEmergencyStop:
      return "emergency_stop";
    case common::SafetyState::kFault:
      return "fault";
  }
  return "fault";
}

}  // namespace

json Daemon::Impl::status_json() {
  const Status s = loop->status();
  const LoopStats ls = control.stats();
  const std::string& perr = robot->program_error();
  const std::string& bb = recordings->last_blackbox();
  json j{
      {"phase", common::phase_name(s.phase)},
      {"fault", common::fault_name(s.fault)},
      {"knife", knife_of(s.q6_rad)},
      {"slice", s.slice},
      {"slices_done", s.slices_done},
      {"episode", s.episode},
      {"force_n", {{"fx", s.fx_n}, {"fz", s.fz_n}}},
      {"wrench",
       {{"fx_n", s.wrench[0]},
        {"fy_n", s.wrench[1]},
        {"fz_n", s.wrench[2]},
        {"tx_nm", s.wrench[3]},
        {"ty_nm", s.wrench[4]},
        {"tz_nm", s.wrench[5]}}},
      {"tcp_m", {s.tcp_m[0], s.tcp_m[1], s.tcp_m[2]}},
      {"wrist3_rad", s.q6_rad},
      {"set_points", {{"fz_n", s.sp_fz_n}, {"vs_cm_s", s.sp_vs_mps * 100}}},
      {"limits", common::limit_names(s.limits)},
      {"robot",
       {{"connected", s.robot_connected},
        {"robot_mode", s.robot_mode},
        {"safety_mode", s.safety_mode},
        {"program_state", s.program_state},
        {"program_running", s.program_running},
        {"session_token", robot->session_token()},
        {"program_error", perr.empty() ? json(nullptr) : json(perr)},
        {"safety", safety_state_name(ur::safety_state_of(s.safety_mode))},
        {"age_ms", s.robot_age_ms},
        {"read_misses", s.robot_read_misses}}},
      {"sensor", {{"samples", s.ft_samples}, {"age_ms", s.sensor_age_ms}}},
      {"loop",
       {{"ticks", s.ticks},
        {"period_ms", cfg.control.period_ms},
        {"overruns", ls.overruns},
        // The ticks the latency and data-age figures below cover (published after the first
        // tick and every 50): 0 means none measured yet, and the figures are not measurements.
        {"latency_ticks", ls.ticks},
        {"wake_latency_us",
         {{"p50", ls.wake_p50_us}, {"p99", ls.wake_p99_us}, {"max", ls.wake_max_us}}},
        {"tick_us", {{"p50", ls.tick_p50_us}, {"p99", ls.tick_p99_us}, {"max", ls.tick_max_us}}},
        {"ft_to_command_us",
         {{"p50", ls.ft_to_cmd_p50_us},
          {"p99", ls.ft_to_cmd_p99_us},
          {"max", ls.ft_to_cmd_max_us},
          {"count", ls.ft_to_cmd_count}}},
        {"data_age_ms",
         {{"sensor",
           {{"p50", ls.sensor_age_p50_ms},
            {"p99", ls.sensor_age_p99_ms},
            {"max", ls.sensor_age_max_ms},
            {"limit", cfg.safety.sensor_max_age_ms}}},
          {"robot",
           {{"p50", ls.robot_age_p50_ms},
            {"p99", ls.robot_age_p99_ms},
            {"max", ls.robot_age_max_ms},
            {"limit", cfg.safety.robot_max_age_ms}}}}},
        {"sensor_phase",
         {{"lock", ls.phase_lock},
          {"offset_us", ls.phase_lock ? json(cfg.threads.sensor_phase_us) : json(nullptr)},
          {"locked", ls.phase_locked},
          {"error_us", ls.phase_error_us},
          {"adjustments", ls.phase_adjustments}}},
        {"realtime", control.setup().fifo},
        {"cpu_dma_latency_us",
         latency_hold && latency_hold->held() ? json(latency_hold->value_us()) : json(nullptr)},
        {"commands_sent", s.commands_sent},
        {"send_failures", s.send_failures}}},
      {"job", motion_job},
      {"recording", recordings->recording() ? json(recordings->path()) : json(nullptr)},
      {"watchdog",
       {{"usec", watchdog_usec}, {"feeds", watchdog_feeds}, {"withheld", watchdog_withheld}}},
      {"clients", server.clients()},
      {"requests", requests},
      {"request_errors", request_errors},
      {"blackbox", bb.empty() ? json(nullptr) : json(bb)},
      {"blackbox_error",
       recordings->blackbox_error().empty() ? json(nullptr) : json(recordings->blackbox_error())},
      {"learner",
       {{"job", learner->current_job()}, {"busy_iterations", learner->busy_iterations()}}},
      {"mode", opt.sim ? "sim" : "live"}};
  if (sim) {
    j["food"] = sim->food();
    j["sim"] = {{"pid", sim->pid()},
                {"rtde_port", sim->rtde_port()},
                {"dashboard_port", sim->dashboard_port()},
                {"primary_port", sim->primary_port()},
                {"netft_port", sim->netft_port()}};
  }
  const auto fs_ = sensor->stats();
  j["sensor"]["lost"] = fs_.lost;
  j["sensor"]["malformed"] = fs_.malformed;
  j["sensor"]["out_of_window"] = fs_.out_of_window;
  j["sensor"]["resyncs"] = fs_.resyncs;
  j["sensor"]["start_requests"] = fs_.start_requests;
  j["sensor"]["rate_hz"] = fs_.rate_hz;
  j["sensor"]["rejected"] = fs_.rejected;  // NaN, impossible values, unusable recorded rows
  j["sensor"]["transport"] = cfg.sensor.transport;
  if (!calibration_source.empty()) {
    j["sensor"]["calibration"] = {
        {"source", calibration_source},
        {"counts_per_force", cfg.sensor.netft.counts_per_force},
        {"counts_per_torque", cfg.sensor.netft.counts_per_torque},
        {"error", calibration_error.empty() ? json(nullptr) : json(calibration_error)}};
  }
  j["telemetry"] = telemetry ? json{{"enabled", true},
                                    {"target", telemetry->target()},
                                    {"rate_hz", cfg.telemetry.rate_hz},
                                    {"sent", telemetry->sent()},
                                    {"failed", telemetry->failed()}}
                             : json{{"enabled", false}};
  json pol = learner->policy_json();
  const auto& ag = loop->agent_stats();
  pol["active"] = loop->policy_active();
  pol["agent"] = {{"steps", ag.steps.load()},
                  {"episodes", ag.episodes.load()},
                  {"policies_adopted", ag.adopted.load()},
                  {"limited", ag.limited.load()},
                  {"dropped", ag.dropped.load()},
                  {"entropy", ag.last_entropy.load()}};
  j["policy"] = pol;
  const auto rs = robot->rtde().stats();
  j["robot"]["packages"] = rs.packages;
  j["robot"]["deadline_faults"] = rs.deadline_faults;
  return j;
}

}  // namespace robocut::daemon
