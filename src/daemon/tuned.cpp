// The learner thread's tuned cut: constant set-points per slice, chosen between the slices by
// the few-trial tuner (learn/tuner.hpp), handed to the control thread through the loop's tuned
// source (learn/tuned_source.hpp). The same tuner and hand-off robocut-eval runs in lockstep.
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "learner.hpp"
#include "robocut/common/knife.hpp"
#include "robocut/learn/tuner.hpp"

namespace robocut::daemon {

using common::Fault;
using nlohmann::json;

LearnerResult Learner::tuned_cut(const LearnerJob& lj) {
  LearnerResult res;
  res.job = lj.job;
  auto& loop = ctx_.loop;
  const auto down = knife_down_for_cut(res);
  if (!down) return res;
  const auto box = learn::SetPointBox::from_config(ctx_.cfg);
  const auto fp = common::paper_fixed_policy(*down);
  learn::TunerOptions o;
  o.fz_min_n = box.fz_min_n;
  o.fz_max_n = std::min(box.fz_max_n, -2.0);
  o.vs_min_cm_s = 0;
  o.vs_max_cm_s = box.vs_max_cm_s;
  o.peak_bound_n = lj.req.peak_bound_n.value_or(0.0);
  // The start: the operator's point, else the paper's fixed policy for the knife (kept under a
  // peak bound: a force loop's peak is near its target).
  double fz0 = lj.req.fz_n.value_or(fp.fz_n);
  if (!lj.req.fz_n && o.peak_bound_n > 0) fz0 = std::max(fz0, -0.8 * o.peak_bound_n);
  o.start_fz_n = std::clamp(fz0, o.fz_min_n, o.fz_max_n);
  o.start_vs_cm_s = std::clamp(lj.req.vs_cm_s.value_or(fp.vs_cm_s), o.vs_min_cm_s, o.vs_max_cm_s);
  o.seed = static_cast<std::uint64_t>(ctx_.cfg.learn.seed) + lj.job;
  std::unique_ptr<learn::SetPointTuner> tuner;
  try {
    tuner = std::make_unique<learn::SetPointTuner>(o);
  } catch (const Error& e) {
    res.code = errc::kBadRequest;
    res.message = e.what();
    return res;
  }
  const int slices = lj.req.slices;
  const int budget = std::clamp(lj.req.tune_slices.value_or(slices - 3), 1, slices);

  std::vector<learn::TunerPoint> points{tuner->next()};  // id 0: the start
  ControlRequest r;
  r.kind = RequestKind::kCut;
  r.count = slices;
  r.tuned = true;
  r.fz_n = points[0].fz_n;
  r.vs_mps = points[0].vs_cm_s * 0.01;
  ControlEvent e;
  submit(lj.job, r, e);
  if (e.kind == EventKind::kRefused) {
    throw RefusedError(e.fault != Fault::kNone
                           ? "refused: fault " + std::string(common::fault_name(e.fault)) +
                                 " is latched; clear it with reset"
                           : std::string("refused: the sequencer is busy"));
  }
  spdlog::info("tuned cut: {} slices, the tuner chooses {} (start {:.1f} N, {:.2f} cm/s{})", slices,
               budget, o.start_fz_n, o.start_vs_cm_s,
               o.peak_bound_n > 0 ? fmt::format(", peak bound {:.1f} N", o.peak_bound_n) : "");

  struct Half {
    bool stats = false, metrics = false;
    control::SliceStats st;
    std::uint64_t point = 0;
    learn::SliceMetrics m;
  };
  std::map<int, Half> halves;  // by 0-based slice
  json trials = json::array();
  bool done = false;
  const auto publish_event = [&](json ev) {
    ev["job"] = lj.job;
    {
      const std::lock_guard<std::mutex> l(mu_);
      policy_events_.push_back(std::move(ev));
      if (policy_events_.size() > 1024) policy_events_.pop_front();
    }
    const std::uint64_t one = 1;
    (void)!::write(result_fd_, &one, sizeof one);
  };
  while (!done && run_.load()) {
    if (!wait(lj.job, {EventKind::kSliceFinished, EventKind::kSliceMetrics, EventKind::kJobDone}, e,
              0.05))
      continue;
    if (e.kind == EventKind::kJobDone) {
      done = true;
      break;
    }
    if (e.kind == EventKind::kSliceFinished) {
      Half& h = halves[e.slice - 1];
      h.stats = true;
      h.st = e.slice_stats;
      h.point = e.tuned_point;
    } else {
      Half& h = halves[e.metrics.slice];
      h.metrics = true;
      h.m = e.metrics;
    }
    for (auto it = halves.begin(); it != halves.end() && it->second.stats && it->second.metrics;) {
      const int k = it->first;  // 0-based
      const Half& h = it->second;
      const learn::TunerPoint& p = points.at(std::min<std::size_t>(h.point, points.size() - 1));
      const bool recommended = k >= budget;
      const double peak = std::abs(h.st.peak_fz_n);
      if (!recommended) tuner->tell({p.fz_n, p.vs_cm_s, h.m.reward, peak, h.m.cut});
      json tj{{"slice", k},
              {"fz_n", p.fz_n},
              {"vs_cm_s", p.vs_cm_s},
              {"reward", h.m.reward},
              {"peak_fz_n", peak},
              {"cut", h.m.cut},
              {"recommended", recommended}};
      // The next slice's point: the tuner's proposal, or its recommendation once the budget is
      // spent. Published while the arm retracts; taken at the next slice's first policy tick.
      if (k + 1 < slices) {
        const learn::TunerPoint next = k + 1 < budget ? tuner->next() : tuner->best();
        points.push_back(next);
        loop.tuned_source().publish({next.fz_n, next.vs_cm_s, points.size() - 1});
        tj["next_fz_n"] = next.fz_n;
        tj["next_vs_cm_s"] = next.vs_cm_s;
        tj["next_is_recommendation"] = k + 1 >= budget;
      }
      trials.push_back(tj);
      json ev = tj;
      ev["event"] = "tuned";
      publish_event(std::move(ev));
      it = halves.erase(it);
    }
  }
  if (!done) throw RefusedError("the daemon is stopping: the cut was not finished");
  if (e.fault != Fault::kNone) {
    throw FaultError(e.fault, "fault " + std::string(common::fault_name(e.fault)) + ": " +
                                  std::string(common::fault_description(e.fault)) +
                                  "; the knife was stopped. Fix the cause, then robocutctl reset");
  }
  const auto best = tuner->best();
  res.ok = true;
  res.result = {
      {"policy", "tuned"},
      {"tune_slices", budget},
      {"peak_bound_n", o.peak_bound_n > 0 ? json(o.peak_bound_n) : json(nullptr)},
      {"trials", trials},
      {"recommendation",
       {{"fz_n", best.fz_n}, {"vs_cm_s", best.vs_cm_s}, {"predicted_reward", best.mean}}}};
  return res;
}

}  // namespace robocut::daemon
