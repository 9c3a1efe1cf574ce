// The job table: a motion request becomes a job (one holds motion at a time); the control loop's
// events and the learner's results finish it, with the reply to its client and events to the
// subscribers.
#include <systemd/sd-daemon.h>

#include <algorithm>

#include "daemon_impl.hpp"
#include "robocut/common/knife.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/replay/cell_metadata.hpp"

namespace robocut::daemon {

using common::Fault;
using common::Phase;

std::string dump_line(const json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

const char* knife_of(double q6) {
  const auto k = common::knife_down(q6);
  return k ? common::knife_name(*k).data() : "between";
}

void Daemon::Impl::reply_ok(Client& c, const std::string& id_json, Command cmd,
                            const json& result) {
  json j{{"ok", true}, {"cmd", command_name(cmd)}, {"result", result}};
  if (!id_json.empty()) j["id"] = json::parse(id_json, nullptr, false);
  server.send_line(c, dump_line(j));
}

void Daemon::Impl::reply_err(Client& c, const std::string& id_json, const std::string& code,
                             const std::string& msg) {
  ++request_errors;
  server.send_line(c, error_reply({code, msg, id_json}));
}

void Daemon::Impl::broadcast(const json& ev, std::uint64_t job) {
  std::uint64_t waiter = 0;
  if (auto it = pending.find(job); it != pending.end() && it->second.wait)
    waiter = it->second.client;
  server.broadcast(dump_line(ev), waiter);
}

log::Metadata Daemon::Impl::cell_metadata() const {
  log::Metadata m{{"food", sim ? sim->food() : std::string("unknown")},
                  {"knife", knife_of(loop->status().q6_rad)},
                  {"source", opt.sim ? "robocutd --sim (RTDE + Net F/T over loopback)"
                                     : "robocutd (robot " + robot->endpoints().host + ")"}};
  log::add_standard_metadata(m, cfg);
  replay::write_cell_geometry(cell, m);
  return m;
}

std::string Daemon::Impl::record_job(std::uint64_t job, const std::string& what, const json& policy,
                                     const std::string& food_name) {
  log::Metadata m = cell_metadata();
  if (!food_name.empty()) m["food"] = food_name;
  m["policy"] = policy.dump();
  m["request"] = what;
  if (policy.is_object() && policy.contains("slices"))
    m["slices"] = std::to_string(policy["slices"].get<int>());
  const std::string file =
      now_stamp() + "-" + what + "-" + m["food"] + "-j" + std::to_string(job) + ".csv";
  return recordings->begin(file, m, *loop, clock.now_ns(), false, job);
}

void Daemon::Impl::finish_job(std::uint64_t job, bool ok, const std::string& code,
                              const std::string& msg, json result) {
  auto it = pending.find(job);
  if (it == pending.end()) return;
  Pending p = std::move(it->second);
  pending.erase(it);
  if (motion_job == job) {
    motion_job = 0;
    motion_client = 0;
  }
  if (!p.recording.empty() && recordings->job() == job)
    result["log"] = recordings->end(*loop, control.running());
  if (!p.wait && p.accepted) return;  // replied at acceptance
  Client* c = server.by_id(p.client);
  if (c == nullptr) return;
  if (ok) {
    if (p.cmd == Command::kCut) {
      result["slices"] = p.slices;
      const int got = static_cast<int>(p.slices.size());
      result["complete"] = got >= p.slices_requested;
      if (got < p.slices_requested) {
        // The one way a cut ends early without a fault: the approach met the board, not food.
        result["note"] = "the food ended: no food under the knife at slice " +
                         std::to_string(got + 1) + "; " + std::to_string(got) + " of " +
                         std::to_string(p.slices_requested) +
                         " slices cut (load the next item, or cut fewer slices)";
      }
    }
    reply_ok(*c, p.id_json, p.cmd, result);
  } else {
    reply_err(*c, p.id_json, code, msg);
  }
}

void Daemon::Impl::on_control_event(const ControlEvent& e) {
  learner->on_event(e);  // the learner keeps the events of its job
  auto it = pending.find(e.job);
  json ev{{"event", ""}, {"job", e.job}};
  switch (e.kind) {
    case EventKind::kAccepted:
      if (it != pending.end() && !it->second.learner) {
        it->second.accepted = true;
        if (!it->second.wait) {
          if (Client* c = server.by_id(it->second.client))
            reply_ok(*c, it->second.id_json, it->second.cmd, {{"job", e.job}, {"accepted", true}});
        }
      }
      return;
    case EventKind::kRefused:
      if (it != pending.end() && !it->second.learner) {
        std::string msg =
            e.fault != Fault::kNone
                ? "fault " + std::string(common::fault_name(e.fault)) +
                      " is latched: find the cause (status, black box), then send reset"
                : std::string("not possible in phase ") + common::phase_name(e.phase).data();
        if (e.request == RequestKind::kReset)
          msg = "reset refused: no fault is latched, or its cause persists";
        it->second.accepted = false;
        it->second.wait = true;  // the refusal is the reply
        finish_job(e.job, false, errc::kRefused, msg, nullptr);
      }
      return;
    case EventKind::kPhase:
      ev["event"] = "phase";
      ev["phase"] = common::phase_name(e.phase);
      ev["slice"] = e.slice;
      break;
    case EventKind::kSliceFinished: {
      const auto& s = e.slice_stats;
      ev["event"] = "slice";
      ev["slice"] = e.slice - 1;
      ev["outcome"] = s.cut ? "cut" : "stuck";
      ev["time_s"] = s.time_s;
      // The slice's energy is the metric's (the meter's sum over steps, in the metrics event),
      // not the sequencer's |sum E^x| + |sum E^z|: one energy beside CE, as the log gives it.
      // Its episodes too (the learner's, the last, partial stroke included), not the
      // sequencer's count of completed strokes.
      ev["peak_fz_n"] = s.peak_fz_n;
      ev["peak_fx_n"] = s.peak_fx_n;
      if (it != pending.end()) {
        json sl = ev;
        sl.erase("event");
        sl.erase("job");
        if (auto m = it->second.metrics.find(e.slice - 1); m != it->second.metrics.end()) {
          sl.update(m->second);
          it->second.metrics.erase(m);
        }
        it->second.slices.push_back(sl);
      }
      break;
    }
    case EventKind::kSliceMetrics: {
      // The paper's metrics (learn/metrics.hpp), measured on the control thread's rows.
      const auto& m = e.metrics;
      const json mj{{"reward", m.reward},      {"return", m.return_sum},
                    {"energy_j", m.energy_j},  {"ce", m.ce},
                    {"cr_cm_s", m.cr_cm_s},    {"steps", m.steps},
                    {"episodes", m.episodes},  {"cut", m.cut},
                    {"timed_out", m.timed_out}};
      ev["event"] = "metrics";
      ev["slice"] = m.slice;
      ev.update(mj);
      if (it != pending.end()) {
        bool merged = false;
        for (auto& sl : it->second.slices) {
          if (sl.value("slice", -1) == m.slice) {
            sl.update(mj);
            merged = true;
          }
        }
        if (!merged) it->second.metrics[m.slice] = mj;
      }
      break;
    }
    case EventKind::kTrialFinished:
      ev["event"] = "trial";
      break;
    case EventKind::kFault: {
      ev["event"] = "fault";
      ev["fault"] = common::fault_name(e.fault);
      ev["tick"] = e.tick;
      ev["description"] = common::fault_description(e.fault);
      ++fault_count;
      ev.update(recordings->dump_blackbox(e.fault, cell_metadata(), *loop));
      sd_notifyf(0, "STATUS=fault %s: robocutctl reset after fixing the cause",
                 common::fault_name(e.fault).data());
      break;
    }
    case EventKind::kJobDone:
      ev["event"] = "done";
      ev["fault"] = common::fault_name(e.fault);
      broadcast(ev, e.job);
      if (it != pending.end() && !it->second.learner) {
        if (e.fault != Fault::kNone && e.request != RequestKind::kStop &&
            e.request != RequestKind::kReset) {
          finish_job(e.job, false, errc::kFault,
                     "fault " + std::string(common::fault_name(e.fault)) + ": " +
                         std::string(common::fault_description(e.fault)) +
                         "; the knife was stopped. Fix the cause, then robocutctl reset",
                     nullptr);
        } else {
          finish_job(e.job, true, "", "", status_json());
        }
      }
      return;
  }
  broadcast(ev, e.job);
}

void Daemon::Impl::progress_events() {
  const common::TimeNs now = clock.now_ns();
  for (auto& [job, p] : pending) {
    if (!p.accepted && !p.learner) continue;
    if (now - p.last_progress < 250 * common::kNsPerMs) continue;
    p.last_progress = now;
    const Status s = loop->status();
    double depth = 0;
    if (s.phase == Phase::kCutting || s.phase == Phase::kTrialCut) {
      const double span = s.start_z_m - s.board_z_m;
      depth = span > 0 ? std::clamp((s.start_z_m - s.tcp_m[2]) / span, 0.0, 1.0) : 0;
    }
    json ev{{"event", "progress"},
            {"job", job},
            {"phase", common::phase_name(s.phase)},
            {"slice", s.slice},
            {"slices_done", s.slices_done},
            {"slices", p.slices_requested},
            {"depth", depth},
            {"fz_n", s.fz_n},
            {"fx_n", s.fx_n}};
    if (p.wait)
      if (Client* c = server.by_id(p.client)) server.send_line(*c, dump_line(ev));
  }
}

}  // namespace robocut::daemon
