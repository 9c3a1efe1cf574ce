#include "robocut/eval/tuning.hpp"

#include <chrono>
#include <cmath>

#include "robocut/common/error.hpp"
#include "robocut/learn/tuned_source.hpp"
#include "robocut/sim/lockstep_cell.hpp"

namespace robocut::eval {

double peak_aware_reward(double reward, double peak_fz_n, double peak_weight) noexcept {
  const double p = std::abs(peak_fz_n) / 30.0;
  return reward - peak_weight * p * p;
}

int slices_to_reach(const std::vector<double>& rewards, double target, double tol) {
  const double bar = target - tol * std::abs(target);
  for (std::size_t i = 0; i < rewards.size(); ++i)
    if (rewards[i] >= bar) return static_cast<int>(i) + 1;
  return -1;
}

namespace {

// One cut request of `slices` slices from `src`; after each slice `on_slice(metrics, stats)`
// (the metrics of the shared meter and the sequencer's stats of the same slice) runs between
// ticks, where the learner thread would run.
template <typename OnSlice>
void cut_session(sim::LockstepCell& cell, const common::Config& cfg,
                 const control::SetPointSource& src, int slices, TuneResult& res,
                 OnSlice&& on_slice) {
  const double height = cell.plant().food_top_z_m();
  if (!cell.sequencer().request_cut(slices, src))
    throw Error("the lockstep sequencer refused the cut (not idle)");
  learn::SliceMeter meter(learn::RewardParams::from_config(cfg), height);
  std::vector<learn::SliceMetrics> metrics;
  std::vector<control::SliceStats> stats;
  std::size_t paired = 0;
  const double t0 = cell.time_s();
  const double max_s = slices * (cfg.safety.slice_timeout_s + 30.0);
  bool started = false;
  while (cell.time_s() - t0 < max_s) {
    const auto& o = cell.rt_tick();
    if (meter.rt_add(sim::log_record(o, cell.time_s() - t0))) metrics.push_back(meter.last());
    if (o.seq.slice_finished) stats.push_back(cell.sequencer().last_slice());
    while (paired < metrics.size() && paired < stats.size()) {
      on_slice(metrics[paired], stats[paired]);
      ++paired;
    }
    const auto ph = o.seq.phase;
    if (ph == common::Phase::kFault) {
      res.fault = o.seq.fault;
      break;
    }
    if (ph != common::Phase::kIdle) started = true;
    if (started && (ph == common::Phase::kDone || ph == common::Phase::kIdle)) break;
  }
  res.sim_s = cell.time_s() - t0;
}

sim::LockstepOptions cell_options(sim::KnifeId knife, std::uint64_t seed, bool randomise) {
  sim::LockstepOptions lo;
  lo.seed = seed;
  lo.randomise = randomise;
  lo.knife = knife;
  lo.start_gap_m = 0.011;
  return lo;
}

}  // namespace

TuneResult run_tuned(const sim::Lockstep& ls, const TuneSpec& spec,
                     const std::function<void(int, const TunedSlice&)>& progress) {
  if (spec.budget < 1) throw UsageError("the tuner's budget must be at least 1 slice");
  if (spec.final_slices < 0) throw UsageError("final slices must be >= 0");
  const auto wall0 = std::chrono::steady_clock::now();
  const common::Config& cfg = ls.config();
  sim::LockstepCell cell(ls.foods(), ls.knives(), cfg, spec.food,
                         cell_options(spec.knife, spec.seed, spec.randomise));
  learn::TunerOptions to = spec.tuner;
  to.seed = spec.seed;
  learn::SetPointTuner tuner(to);
  learn::TunedSource source;
  std::vector<learn::TunerPoint> points;  // by id - 1
  const auto propose = [&](const learn::TunerPoint& p) {
    points.push_back(p);
    return learn::TunedPoint{p.fz_n, p.vs_cm_s, points.size()};
  };
  const auto start = propose(tuner.next());
  const auto src = source.source(start);
  TuneResult res;
  const int total = spec.budget + spec.final_slices;
  cut_session(cell, cfg, src, total, res,
              [&](const learn::SliceMetrics& m, const control::SliceStats& st) {
                const std::uint64_t id = source.last_taken();
                const learn::TunerPoint& p = points.at(id - 1);
                TunedSlice s;
                s.metrics = m;
                s.fz_n = p.fz_n;
                s.vs_cm_s = p.vs_cm_s;
                s.peak_fz_n = std::abs(st.peak_fz_n);
                s.told_reward = peak_aware_reward(m.reward, s.peak_fz_n, spec.peak_weight);
                s.recommended = static_cast<int>(res.slices.size()) >= spec.budget;
                const int k = static_cast<int>(res.slices.size()) + 1;
                if (!s.recommended) {
                  tuner.tell({p.fz_n, p.vs_cm_s, s.told_reward, s.peak_fz_n, m.cut});
                }
                res.slices.push_back(s);
                if (k < spec.budget) {
                  source.publish(propose(tuner.next()));
                } else if (k == spec.budget) {
                  res.best = tuner.best();
                  source.publish(propose(res.best));
                }
                if (progress) progress(k, s);
              });
  if (res.slices.size() <= static_cast<std::size_t>(spec.budget)) res.best = tuner.best();
  std::vector<learn::SliceMetrics> fin;
  for (const auto& s : res.slices)
    if (s.recommended) fin.push_back(s.metrics);
  res.last3 = learn::summarise(fin, 3);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}

TuneResult run_constant(const sim::Lockstep& ls, const std::string& food, sim::KnifeId knife,
                        double fz_n, double vs_cm_s, int slices, std::uint64_t seed,
                        bool randomise) {
  if (slices < 1) throw UsageError("slices must be at least 1");
  const auto wall0 = std::chrono::steady_clock::now();
  const common::Config& cfg = ls.config();
  sim::LockstepCell cell(ls.foods(), ls.knives(), cfg, food, cell_options(knife, seed, randomise));
  control::SetPointSource src;
  src.fixed = {fz_n, vs_cm_s * 0.01};
  TuneResult res;
  std::vector<learn::SliceMetrics> all;
  cut_session(cell, cfg, src, slices, res,
              [&](const learn::SliceMetrics& m, const control::SliceStats& st) {
                TunedSlice s;
                s.metrics = m;
                s.fz_n = fz_n;
                s.vs_cm_s = vs_cm_s;
                s.peak_fz_n = std::abs(st.peak_fz_n);
                s.told_reward = m.reward;
                s.recommended = true;
                res.slices.push_back(s);
                all.push_back(m);
              });
  res.best.fz_n = fz_n;
  res.best.vs_cm_s = vs_cm_s;
  res.last3 = learn::summarise(all, 3);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return res;
}

}  // namespace robocut::eval
