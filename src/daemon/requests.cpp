// What each request does (docs/api.md). Read-only requests are answered here; motion becomes a
// job (jobs.cpp) for the control thread or the learner.
#include <spdlog/spdlog.h>

#include "daemon_impl.hpp"
#include "robocut/common/knife.hpp"
#include "robocut/common/version.hpp"

namespace robocut::daemon {

using common::Fault;
using common::Phase;

namespace {

Pending pending_for(const Client& c, const Request& q) {
  Pending p;
  p.client = c.id;
  p.id_json = q.id_json;
  p.cmd = q.cmd;
  p.wait = q.wait;
  return p;
}

}  // namespace

json Daemon::Impl::version_json() {
  const auto* v = robot->rtde().controller_version();
  return {{"robocutd", robocut::version_string()},
          {"api", 1},
          {"controller", {v[0], v[1], v[2], v[3]}},
          {"config", cfg.source},
          {"config_digest", common::config_digest(cfg)}};
}

void Daemon::Impl::submit_motion(Client& c, const Request& q) {
  if (motion_job != 0) {
    reply_err(c, q.id_json, errc::kBusy,
              "job " + std::to_string(motion_job) + " (client " + std::to_string(motion_client) +
                  ") is moving the robot: wait for it, or send stop");
    return;
  }
  const Status st = loop->status();
  if (st.phase == Phase::kFault) {
    reply_err(c, q.id_json, errc::kRefused,
              "fault " + std::string(common::fault_name(st.fault)) +
                  " is latched: find the cause (robocutctl status), then robocutctl reset");
    return;
  }
  if (q.cmd == Command::kSelectKnife && !model) {
    reply_err(c, q.id_json, errc::kUnavailable, "no knife model loaded: " + model_error);
    return;
  }
  const std::uint64_t job = next_job++;
  Pending p = pending_for(c, q);
  p.slices_requested = q.cmd == Command::kCut ? q.slices : 0;
  json policy = nullptr;
  ControlRequest r;
  r.job = job;
  switch (q.cmd) {
    case Command::kHome:
      r.kind = RequestKind::kHome;
      break;
    case Command::kSwitchKnife:
      r.kind = RequestKind::kSwitchKnife;
      break;
    case Command::kCut: {
      r.kind = RequestKind::kCut;
      r.count = q.slices;
      if (q.policy == "tuned") {
        p.learner = true;  // the tuner runs on the learner thread between the slices
        policy = {{"policy", "tuned"}, {"slices", q.slices}};
        if (q.tune_slices) policy["tune_slices"] = *q.tune_slices;
        if (q.peak_bound_n) policy["peak_bound_n"] = *q.peak_bound_n;
        break;
      }
      if (q.policy == "ppo") {
        // The learner thread runs it: it holds the model and trains between the episodes.
        p.learner = true;
        policy = {{"policy", "ppo"},
                  {"model", q.model.empty() ? json("the knife's model") : json(q.model)},
                  {"frozen", q.frozen},
                  {"slices", q.slices}};
        break;
      }
      // The paper's fixed policies: chop with the fruit knife, saw with the serrated knife.
      const auto fp =
          common::paper_fixed_policy(common::knife_down(st.q6_rad).value_or(common::Knife::kFruit));
      r.fz_n = q.fz_n.value_or(fp.fz_n);
      r.vs_mps = q.vs_cm_s.value_or(fp.vs_cm_s) * 0.01;
      policy = {
          {"policy", "fixed"}, {"fz_n", r.fz_n}, {"vs_cm_s", r.vs_mps * 100}, {"slices", q.slices}};
      break;
    }
    case Command::kTrialCut:
    case Command::kSelectKnife:
      p.learner = true;
      policy = q.cmd == Command::kTrialCut ? json{{"policy", "trial"},
                                                  {"fz_n", q.fz_n.value_or(-5.0)},
                                                  {"vs_cm_s", q.vs_cm_s.value_or(0.0)}}
                                           : json{{"policy", "trial cuts of the knife model"}};
      break;
    default:
      break;
  }
  if (q.record && (q.cmd == Command::kCut || p.learner) && !recordings->recording()) {
    // (A manual recording running: the job's rows go there.)
    const std::string err = record_job(job, std::string(command_name(q.cmd)), policy, q.food);
    if (!err.empty()) {
      reply_err(c, q.id_json, errc::kIo, "cannot record the session: " + err);
      return;
    }
    p.recording = recordings->path();
  }
  motion_job = job;
  motion_client = c.id;
  pending.emplace(job, p);
  if (p.learner) {
    LearnerJob lj;
    lj.job = job;
    lj.req = q;
    lj.kind = q.cmd == Command::kTrialCut                     ? LearnerJob::kTrialCut
              : q.cmd == Command::kCut && q.policy == "tuned" ? LearnerJob::kTunedCut
              : q.cmd == Command::kCut                        ? LearnerJob::kPolicyCut
                                                              : LearnerJob::kSelectKnife;
    learner->post(lj);
    if (!q.wait) {
      pending[job].accepted = true;
      reply_ok(c, q.id_json, q.cmd, {{"job", job}, {"accepted", true}});
    }
    return;
  }
  if (!loop->submit(r)) {
    pending.erase(job);
    motion_job = 0;
    reply_err(c, q.id_json, errc::kBusy, "the control loop's request queue is full");
  }
}

void Daemon::Impl::submit_reset(Client& c, const Request& q) {
  const Status st = loop->status();
  if (st.phase != Phase::kFault) {
    reply_err(c, q.id_json, errc::kRefused,
              "no fault is latched (phase " + std::string(common::phase_name(st.phase)) + ")");
    return;
  }
  if (motion_job != 0) {
    reply_err(c, q.id_json, errc::kBusy,
              "a recovery is already running (job " + std::to_string(motion_job) + ")");
    return;
  }
  const std::uint64_t job = next_job++;
  Pending p = pending_for(c, q);
  p.wait = true;  // a reset always answers when the recovery is over
  p.learner = true;
  pending.emplace(job, p);
  motion_job = job;
  motion_client = c.id;
  LearnerJob lj;
  lj.job = job;
  lj.req = q;
  lj.uid = c.uid;
  lj.pid = c.pid;
  lj.kind = LearnerJob::kRecover;
  learner->post(lj);
}

void Daemon::Impl::load_food(Client& c, const Request& q) {
  if (!sim) {
    reply_err(c, q.id_json, errc::kUnavailable, "load_food exists only with robocutd --sim");
    return;
  }
  const Phase ph = loop->status().phase;
  if (motion_job != 0 || (ph != Phase::kIdle && ph != Phase::kDone)) {
    reply_err(c, q.id_json, errc::kBusy, "the cell is not idle");
    return;
  }
  const json r = sim->load_food(q.food, q.seed);
  if (!r.value("ok", false)) {
    reply_err(c, q.id_json, errc::kBadRequest, r.value("error", std::string("load_food failed")));
    return;
  }
  const auto sc = sequencer_config();
  ControlRequest cr;
  cr.kind = RequestKind::kSetCell;
  cr.job = next_job++;
  cell = sc;
  for (int i = 0; i < 3; ++i) cr.start_edge_m[i] = sc.start_edge_m[i];
  cr.board_z_m = sc.board_z_m;
  (void)loop->submit(cr);
  reply_ok(c, q.id_json, q.cmd,
           {{"food", q.food},
            {"seed", q.seed},
            {"start_edge_z_m", sc.start_edge_m[2]},
            {"board_z_m", sc.board_z_m}});
}

void Daemon::Impl::sim_fault(Client& c, const Request& q) {
  if (!sim) {
    reply_err(c, q.id_json, errc::kUnavailable, "sim_fault exists only with robocutd --sim");
    return;
  }
  const SimFault f = *q.fault;
  // The daemon's own thread: held in the daemon. Everything else happens in the cell.
  if (f == SimFault::kControlStall || f == SimFault::kControlResume) {
    if (f == SimFault::kControlStall) {
      control.hold();
    } else {
      control.release();
    }
    reply_ok(c, q.id_json, q.cmd, {{"injected", sim_fault_name(f)}});
    return;
  }
  json req{{"cmd", "fault"}, {"fault", std::string(sim_fault_name(f))}};
  if (f == SimFault::kAckButton) req["input"] = cfg.safety.protective_stop_ack_input;
  if (f == SimFault::kLateralPush) req["force_n"] = q.force_n;
  const json r = sim->request(req);
  if (!r.value("ok", false)) {
    reply_err(c, q.id_json, errc::kInternal,
              "the simulated cell refused: " + r.value("error", std::string("?")));
    return;
  }
  reply_ok(c, q.id_json, q.cmd, {{"injected", sim_fault_name(f)}});
}

void Daemon::Impl::handle_request(Client& c, const std::string& line) {
  ++requests;
  auto pr = parse_request(line, cfg.control);
  if (!pr.request) {
    ++request_errors;
    server.send_line(c, error_reply(pr.error));
    return;
  }
  const Request& q = *pr.request;
  if (!is_read_only(q.cmd) && !c.may_move) {
    reply_err(c, q.id_json, errc::kPermission,
              std::string(command_name(q.cmd)) + " needs root or membership of group '" +
                  cfg.paths.command_group + "' (uid " + std::to_string(c.uid) +
                  " is neither); read-only requests: status, version, subscribe");
    return;
  }
  switch (q.cmd) {
    case Command::kStatus:
      reply_ok(c, q.id_json, q.cmd, status_json());
      return;
    case Command::kVersion:
      reply_ok(c, q.id_json, q.cmd, version_json());
      return;
    case Command::kSubscribe:
      c.subscribed = true;
      reply_ok(c, q.id_json, q.cmd, {{"subscribed", true}});
      return;
    case Command::kStop: {
      // Immediate: straight to the control thread, whoever holds motion.
      ControlRequest r;
      r.kind = RequestKind::kStop;
      r.job = next_job++;
      if (!loop->submit(r)) {
        reply_err(c, q.id_json, errc::kInternal, "the control loop's request queue is full");
        return;
      }
      reply_ok(c, q.id_json, q.cmd, {{"stopping", true}});
      return;
    }
    case Command::kReset:
      submit_reset(c, q);
      return;
    case Command::kRecordStart: {
      if (recordings->recording()) {
        reply_err(c, q.id_json, errc::kBusy, "already recording to " + recordings->path());
        return;
      }
      log::Metadata m = cell_metadata();
      m["policy"] = json{{"policy", "manual recording"}}.dump();
      m["request"] = "manual";
      const std::string file = q.path.empty() ? now_stamp() + "-manual-" + m["food"] + "-j" +
                                                    std::to_string(next_job - 1) + ".csv"
                                              : q.path;
      const std::string err = recordings->begin(file, m, *loop, clock.now_ns(), true, 0);
      if (!err.empty()) {
        reply_err(c, q.id_json, errc::kIo, err);
        return;
      }
      reply_ok(c, q.id_json, q.cmd, {{"path", recordings->path()}});
      return;
    }
    case Command::kRecordStop:
      if (!recordings->recording() || !recordings->manual()) {
        reply_err(c, q.id_json, errc::kRefused, "no manual recording is running");
        return;
      }
      reply_ok(c, q.id_json, q.cmd, recordings->end(*loop, control.running()));
      return;
    case Command::kLoadFood:
      load_food(c, q);
      return;
    case Command::kSimFault:
      sim_fault(c, q);
      return;
    case Command::kSaveModel: {
      const std::string file = cfg.paths.model_dir + "/" + q.path;
      try {
        reply_ok(c, q.id_json, q.cmd, learner->save_policy(file));
      } catch (const RefusedError& e) {
        reply_err(c, q.id_json, errc::kRefused, e.what());
      } catch (const std::exception& e) {
        reply_err(c, q.id_json, errc::kIo, "cannot write " + file + ": " + e.what());
      }
      return;
    }
    case Command::kShutdown:
      reply_ok(c, q.id_json, q.cmd, {{"shutting_down", true}});
      shutdown = true;
      return;
    default:
      submit_motion(c, q);
      return;
  }
}

}  // namespace robocut::daemon
