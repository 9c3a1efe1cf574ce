#include "robocut/replay/replay.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <string_view>

#include "robocut/common/error.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/replay/cell_metadata.hpp"

namespace robocut::replay {

using common::Fault;
using common::Phase;

namespace {

bool idle_like(Phase p) { return p == Phase::kIdle || p == Phase::kDone; }

/// Faults the logged inputs can produce by themselves; the others are injected.
bool reproducible(Fault f) {
  return f == Fault::kForceLimit || f == Fault::kWorkspace || f == Fault::kSliceTimeout ||
         f == Fault::kNonFinite;
}

/// A policy session's decisions are not reproducible here (the policy samples its actions and
/// its weights change after every episode): the replay takes them as inputs, the set-points the
/// log recorded on each policy tick, and checks the rest of the control step against them.
struct RecordedPolicy {
  const log::LogRecord* row = nullptr;
};
void recorded_policy(void* ctx, const control::PolicyObservation& /*obs*/, control::SetPoints& sp) {
  const auto* rp = static_cast<const RecordedPolicy*>(ctx);
  sp = {rp->row->target_fz_n, rp->row->target_vs_mps};
}

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

}  // namespace

ReplayReport replay_session(const std::string& path, const common::Config& cfg,
                            const ReplayOptions& opt) {
  log::SessionLogReader rd(path);
  std::vector<log::LogRecord> rows;
  log::LogRecord r;
  while (rd.next(r)) rows.push_back(r);
  const auto& meta = rd.metadata();
  if (rd.version() < 2) {
    throw FormatError(path + ": a v" + std::to_string(rd.version()) +
                      " log lacks q6_rad and motion_done; replay needs v2 (robocut 0.2 or later)");
  }
  if (rows.empty()) throw FormatError(path + ": no data rows to replay");

  control::SequencerConfig sc = control::SequencerConfig::from_config(cfg);
  read_cell_geometry(meta, sc, path);
  const double dt = cfg.control.period_ms * 1e-3;
  control::Sequencer seq(sc, control::ControllerParams::from_config(cfg.control),
                         control::SafetyLimits::from_config(cfg.safety), dt);

  ReplayReport rep;
  rep.path = path;
  rep.rows = rows.size();
  // The paper's metrics twice: over the log as recorded (its time-out flag from v4 on, by
  // duration before) and over the recorded inputs with the replay's outputs.
  const auto p = learn::RewardParams::from_config(cfg);
  learn::SliceMeter rec_meter(p, 0,
                              rd.version() >= 4 ? learn::SliceMeter::TimeoutFrom::kRowFlag
                                                : learn::SliceMeter::TimeoutFrom::kDuration);
  learn::SliceMeter rep_meter(p, 0, learn::SliceMeter::TimeoutFrom::kRowFlag);
  std::vector<learn::SliceMetrics> rec_slices, rep_slices;
  std::vector<control::SliceStats> seq_slices;
  auto diverge = [&](std::size_t i, const std::string& what) {
    if (static_cast<int>(rep.divergences.size()) < opt.max_divergences)
      rep.divergences.push_back({i + 1, rows[i].t_s, what});
  };

  Phase prev = Phase::kIdle;
  RecordedPolicy policy_row;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& row = rows[i];
    policy_row.row = &row;
    // ---- requests recovered from the phase sequence
    if (idle_like(prev) && !idle_like(row.phase) && row.phase != Phase::kFault) {
      if (row.phase == Phase::kHome) {
        seq.request_home();
        rep.requests.push_back("home");
      } else if (row.phase == Phase::kKnifeSwitch) {
        seq.request_switch_knife();
        rep.requests.push_back("switch_knife");
      } else if (row.phase == Phase::kApproach) {
        std::size_t j = i;
        while (j < rows.size() && rows[j].phase == Phase::kApproach) ++j;
        if (j < rows.size() && rows[j].phase == Phase::kTrialCut) {
          int n = 0;
          for (std::size_t k = j; k < rows.size() && rows[k].phase == Phase::kTrialCut; ++k) ++n;
          seq.request_trial_cut({rows[j].target_fz_n, rows[j].target_vs_mps}, n);
          rep.requests.push_back("trial_cut fz=" + num(rows[j].target_fz_n) + " vs=" +
                                 num(rows[j].target_vs_mps) + " samples=" + std::to_string(n));
        } else {
          int slices = 0;
          double fz = -30, vs = 0;
          bool got_sp = false, varying = false;
          for (std::size_t k = i; k < rows.size() && !idle_like(rows[k].phase); ++k) {
            if (rows[k].phase == Phase::kCutting) {
              slices = std::max(slices, rows[k].slice + 1);
              if (!got_sp) {
                fz = rows[k].target_fz_n;
                vs = rows[k].target_vs_mps;
                got_sp = true;
              } else if (rows[k].target_fz_n != fz || rows[k].target_vs_mps != vs) {
                varying = true;  // a policy (or a tuner) chose them
              }
            }
            if (rows[k].phase == Phase::kFault) break;
          }
          if (meta.count("slices") != 0) {
            const double v = metadata_number(meta, "slices", 1, path);
            if (v < 1 || v > 1000 || v != std::floor(v)) {
              throw FormatError(path + ": metadata slices = '" + meta.at("slices") +
                                "': expected a whole number of slices, 1..1000");
            }
            slices = static_cast<int>(v);
          }
          control::SetPointSource src;
          src.fixed = {fz, vs};
          if (varying) {
            src.policy = recorded_policy;
            src.ctx = &policy_row;
          }
          seq.request_cut(std::max(1, slices), src);
          rep.requests.push_back(
              "cut slices=" + std::to_string(std::max(1, slices)) + " fz=" + num(fz) + " vs=" +
              num(vs) + (varying ? " (then the recorded set-points at each policy tick)" : ""));
        }
      }
    }
    if (prev == Phase::kFault && row.phase == Phase::kIdle) {
      seq.request_reset();
      rep.requests.push_back("reset");
    }
    if (row.phase == Phase::kFault && prev != Phase::kFault && !reproducible(row.fault)) {
      if (row.fault == Fault::kOperatorStop) {
        seq.request_stop();
      } else {
        seq.rt_latch_fault(row.fault);
      }
      rep.injected_faults.push_back(std::string(common::fault_name(row.fault)) +
                                    " at t=" + num(row.t_s) + " s");
    }

    // ---- the step, with the logged inputs
    control::SequencerInput in;
    in.now_ns = static_cast<common::TimeNs>(std::llround(row.t_s * 1e9));
    in.fx_n = row.wrench[0];
    in.fz_n = row.wrench[2];
    for (int k = 0; k < 3; ++k) in.tcp_m[k] = row.tcp_pose[k];
    in.q6_rad = row.q6_rad;
    in.motion_done = row.motion_done;
    in.safety.sensor_stamp_ns = in.now_ns;
    in.safety.robot_stamp_ns = in.now_ns;
    const auto out = seq.rt_tick(in);

    // ---- compare
    const double vx = out.cmd.kind == control::MotionCommand::kSpeedL ? out.cmd.v_mps[0] : 0.0;
    const double vz = out.cmd.kind == control::MotionCommand::kSpeedL ? out.cmd.v_mps[2] : 0.0;
    if (out.phase != row.phase) {
      ++rep.phase_mismatches;
      diverge(i, "phase: recorded " + std::string(common::phase_name(row.phase)) + ", replayed " +
                     std::string(common::phase_name(out.phase)));
    }
    const double dc = std::max(std::abs(vx - row.cmd_vx_mps), std::abs(vz - row.cmd_vz_mps));
    rep.max_cmd_diff_mps = std::max(rep.max_cmd_diff_mps, dc);
    if (dc > opt.command_tolerance_mps) {
      ++rep.command_mismatches;
      diverge(i, "command: recorded (" + num(row.cmd_vx_mps) + ", " + num(row.cmd_vz_mps) +
                     ") m/s, replayed (" + num(vx) + ", " + num(vz) + ")");
    }
    const double dtg = std::max(std::abs(out.sp_applied.fz_target_n - row.target_fz_n),
                                std::abs(out.sp_applied.vs_mps - row.target_vs_mps) * 100);
    rep.max_target_diff_n = std::max(rep.max_target_diff_n, dtg);
    if (dtg > opt.target_tolerance_n && row.phase == Phase::kCutting) {
      ++rep.target_mismatches;
      diverge(i, "set-points: recorded (" + num(row.target_fz_n) + " N, " + num(row.target_vs_mps) +
                     " m/s), replayed (" + num(out.sp_applied.fz_target_n) + ", " +
                     num(out.sp_applied.vs_mps) + ")");
    }
    if (rec_meter.rt_add(row)) rec_slices.push_back(rec_meter.last());
    log::LogRecord replayed = row;
    replayed.phase = out.phase;
    replayed.fault = out.fault;
    replayed.limits = out.ctrl.limits;
    replayed.slice = out.slice;
    replayed.episode = out.episode;
    replayed.target_fz_n = out.sp_applied.fz_target_n;
    replayed.target_vs_mps = out.sp_applied.vs_mps;
    replayed.cmd_vx_mps = vx;
    replayed.cmd_vz_mps = vz;
    if (rep_meter.rt_add(replayed)) rep_slices.push_back(rep_meter.last());
    if (out.slice_finished) seq_slices.push_back(seq.last_slice());
    prev = row.phase;
  }
  if (rec_meter.rt_finish()) rec_slices.push_back(rec_meter.last());
  if (rep_meter.rt_finish()) rep_slices.push_back(rep_meter.last());

  const std::size_t n = std::max({rec_slices.size(), rep_slices.size(), seq_slices.size()});
  std::vector<ReplayDivergence> slice_divergences;
  for (std::size_t k = 0; k < n; ++k) {
    ReplaySlice s;
    s.index = static_cast<int>(k);
    s.have_recorded = k < rec_slices.size();
    s.have_replayed = k < rep_slices.size();
    if (s.have_recorded) s.recorded = rec_slices[k];
    if (s.have_replayed) s.replayed = rep_slices[k];
    if (k < seq_slices.size()) s.sequencer = seq_slices[k];
    if (s.have_recorded != s.have_replayed ||
        std::string_view(learn::outcome_name(s.recorded)) != learn::outcome_name(s.replayed)) {
      ++rep.outcome_mismatches;
      if (static_cast<int>(slice_divergences.size()) < opt.max_divergences) {
        slice_divergences.push_back(
            {0, 0,
             "slice " + std::to_string(k + 1) + ": recorded " +
                 (s.have_recorded ? learn::outcome_name(s.recorded) : "absent") + ", replayed " +
                 (s.have_replayed ? learn::outcome_name(s.replayed) : "absent")});
      }
    }
    rep.slices.push_back(s);
  }
  // A slice that ends differently heads the list: the rows that follow from it come after.
  rep.divergences.insert(rep.divergences.begin(), slice_divergences.begin(),
                         slice_divergences.end());
  if (static_cast<int>(rep.divergences.size()) > opt.max_divergences)
    rep.divergences.resize(static_cast<std::size_t>(opt.max_divergences));
  return rep;
}

}  // namespace robocut::replay
