#include "robocut/eval/ppo_training.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "robocut/common/error.hpp"
#include "robocut/learn/agent.hpp"
#include "robocut/sim/lockstep_cell.hpp"

namespace robocut::eval {

bool converged_over(const std::vector<learn::SliceMetrics>& s, const std::vector<double>& ent,
                    std::size_t k) {
  if (k < 2 || k >= s.size() || k >= ent.size()) return false;
  double mean = 0;
  for (std::size_t i = k - 2; i <= k; ++i) mean += s[i].reward;
  mean /= 3;
  const double band = std::max(Convergence::kRewardBand * std::abs(mean), Convergence::kRewardAbs);
  for (std::size_t i = k - 2; i <= k; ++i) {
    if (std::abs(s[i].reward - mean) > band || ent[i] > Convergence::kEntropy || !s[i].cut)
      return false;
  }
  return true;
}

int convergence_slice(const std::vector<learn::SliceMetrics>& s, const std::vector<double>& ent) {
  for (std::size_t k = 2; k < s.size() && k < ent.size(); ++k)
    if (converged_over(s, ent, k)) return static_cast<int>(k) + 1;
  return -1;
}

PretrainCandidate pretrain_candidate(int seed, const TrainResult& run) {
  PretrainCandidate c;
  c.seed = seed;
  const std::size_t n = std::min(run.slices.size(), run.slice_entropy.size());
  c.converged_at_end = n >= 3 && converged_over(run.slices, run.slice_entropy, n - 1);
  const std::size_t from = n >= 3 ? n - 3 : 0;
  double e = 0;
  for (std::size_t i = from; i < n; ++i) e += run.slice_entropy[i];
  c.entropy_last3 = n > from ? e / static_cast<double>(n - from) : 0.0;
  c.r_last3 = run.last3.r;
  c.converged_at_slice = run.convergence.slice;
  return c;
}

int pick_pretrained(const std::vector<PretrainCandidate>& c) {
  // A policy that settled on a worse setting is not the one to ship: only the converged runs
  // within 5 % of the best converged R compete on entropy.
  double best_r = -std::numeric_limits<double>::infinity();
  for (const auto& x : c) {
    if (x.converged_at_end) best_r = std::max(best_r, x.r_last3);
  }
  const double floor_r = best_r - kPretrainRWithin * std::abs(best_r);
  int best = -1;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!c[i].converged_at_end || c[i].r_last3 < floor_r) continue;
    const auto& b = best < 0 ? c[i] : c[static_cast<std::size_t>(best)];
    if (best < 0 || c[i].entropy_last3 < b.entropy_last3 ||
        (c[i].entropy_last3 == b.entropy_last3 && c[i].seed < b.seed))
      best = static_cast<int>(i);
  }
  return best;
}

TrainResult run_ppo(const sim::Lockstep& ls, learn::Ppo& ppo, const TrainSpec& spec,
                    const std::function<void(int, const learn::SliceMetrics&)>& progress) {
  if (spec.slices < 1) throw UsageError("slices must be at least 1");
  const auto wall0 = std::chrono::steady_clock::now();
  const common::Config& cfg = ls.config();
  sim::LockstepOptions lo;
  lo.seed = spec.seed;
  lo.randomise = spec.randomise;
  lo.knife = spec.knife;
  lo.start_gap_m = 0.011;
  sim::LockstepCell cell(ls.foods(), ls.knives(), cfg, spec.food, lo);
  const double height = cell.plant().food_top_z_m();
  const learn::SetPointBox box = learn::SetPointBox::from_config(cfg);

  learn::PolicyMailbox mailbox(cfg.learn);
  learn::Trainer trainer(cfg, ppo, mailbox, !spec.frozen);
  trainer.publish_start();
  rt::SpscRing<learn::AgentEvent> ring(4096);
  learn::AgentOptions ao;
  ao.learning = true;  // frozen runs skip the update, not the statistics
  ao.greedy = spec.greedy;
  ao.random_init_episodes = cfg.learn.random_init_episodes;
  ao.seed = spec.seed * 7919 + static_cast<std::uint64_t>(ppo.episodes);
  learn::PolicyAgent agent(cfg, mailbox, &ring, ao, height);

  if (!cell.sequencer().request_cut(spec.slices, agent.source({box.fz_min_n, 0.0})))
    throw Error("the lockstep sequencer refused the cut (not idle)");
  learn::SliceMeter report(learn::RewardParams::from_config(cfg), height);
  TrainResult res;
  double slice_ent_sum = 0;
  int slice_ent_n = 0;
  const double t0 = cell.time_s();
  const double max_s = spec.slices * (cfg.safety.slice_timeout_s + 30.0);
  bool started = false;
  while (cell.time_s() - t0 < max_s) {
    const auto& o = cell.rt_tick();
    const log::LogRecord row = sim::log_record(o, cell.time_s() - t0);
    if (spec.log != nullptr) spec.log->write(row);
    agent.rt_on_row(row);
    if (report.rt_add(row)) {
      res.slices.push_back(report.last());
      res.slice_entropy.push_back(slice_ent_n > 0 ? slice_ent_sum / slice_ent_n : 0.0);
      slice_ent_sum = 0;
      slice_ent_n = 0;
      if (progress) progress(static_cast<int>(res.slices.size()), report.last());
    }
    // The learner's side, between ticks (on the robot: the learner thread).
    learn::AgentEvent e;
    while (ring.try_pop(e)) {
      if (e.kind == learn::AgentEvent::Kind::kStep) {
        slice_ent_sum += e.entropy;
        ++slice_ent_n;
        const int step =
            res.trace.empty() || res.trace.back().slice != e.slice ? 0 : res.trace.back().step + 1;
        res.trace.push_back({e.slice, step, e.step.obs[4], e.step.obs[5]});
      }
      if (trainer.consume(e)) res.episodes.push_back(trainer.last());
    }
    const auto ph = o.seq.phase;
    if (ph == common::Phase::kFault) {
      res.fault = o.seq.fault;
      break;
    }
    if (ph != common::Phase::kIdle) started = true;
    if (started && (ph == common::Phase::kDone || ph == common::Phase::kIdle)) break;
  }
  res.dropped = agent.stats().dropped.load();
  res.last3 = learn::summarise(res.slices, 3);
  res.convergence.slice = convergence_slice(res.slices, res.slice_entropy);
  res.sim_s = cell.time_s() - t0;
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}

}  // namespace robocut::eval
