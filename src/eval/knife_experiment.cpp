#include "robocut/eval/knife_experiment.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "robocut/common/error.hpp"
#include "robocut/common/random.hpp"

namespace robocut::eval {

using knife::accuracy;
using knife::label_name;

using knife::train_model;

std::vector<TrialCut> paper_parameter_sets() {
  return {{-5, 0.0}, {-5, 0.5}, {-5, 1.0}, {-10, 0.0}, {-10, 0.5}, {-10, 1.0}};
}

double paper_single_set_accuracy(const TrialCut& t) {
  struct E {
    double fz, vs, acc;
  };
  static const E kPaper[] = {{-5, 0.0, 0.76},  {-10, 0.0, 0.71}, {-5, 0.5, 0.81},
                             {-10, 0.5, 0.95}, {-5, 1.0, 0.90},  {-10, 1.0, 0.81}};
  for (const auto& e : kPaper) {
    if (std::abs(e.fz - t.fz_n) < 1e-9 && std::abs(e.vs - t.vs_cm_s) < 1e-9) return e.acc;
  }
  return 0;
}

TrialFeatures run_trial(sim::Lockstep& ls, const std::string& food, const TrialCut& t,
                        std::uint64_t seed, int trial_index, const FeatureSpec& spec) {
  // Through the control step, as the daemon makes them: approach, contact, `samples` ticks.
  sim::TrialSpec s;
  s.food = food;
  s.fz_n = t.fz_n;
  s.vs_cm_s = t.vs_cm_s;
  s.samples = spec.samples;
  s.seed = seed;
  s.cross_section = trial_index;
  s.randomise = true;
  const auto r = ls.run_trial(s);
  const std::vector<double> fx(r.fx.begin(), r.fx.begin() + r.samples);
  const std::vector<double> fz(r.fz.begin(), r.fz.begin() + r.samples);
  const std::vector<double> z(r.z.begin(), r.z.begin() + r.samples);
  return trial_features(fx, fz, z, spec);
}

std::vector<TrialRow> collect(sim::Lockstep& ls, const sim::FoodLibrary& foods,
                              const std::vector<std::string>& food_ids,
                              const std::vector<TrialCut>& sets, int reps, std::uint64_t seed,
                              const FeatureSpec& spec,
                              const std::function<void(int, int)>& progress) {
  std::vector<TrialRow> rows;
  const int total = static_cast<int>(food_ids.size() * sets.size()) * reps;
  int done = 0;
  for (std::size_t fi = 0; fi < food_ids.size(); ++fi) {
    const auto& id = food_ids[fi];
    const auto& label = foods.get(id).label;
    for (int rep = 0; rep < reps; ++rep) {
      // One randomised sample per (food, rep), shared by its trial cuts.
      const std::uint64_t sample_seed =
          seed * 1000003ULL + fi * 1009ULL + static_cast<std::uint64_t>(rep);
      for (std::size_t t = 0; t < sets.size(); ++t) {
        const auto f = run_trial(ls, id, sets[t], sample_seed, static_cast<int>(t) + 1, spec);
        rows.push_back({id, label, rep, sample_seed, sets[t].fz_n, sets[t].vs_cm_s, f.fx_n, f.fz_n,
                        f.descent_mm});
        if (progress) progress(++done, total);
      }
    }
  }
  return rows;
}

ExperimentOptions::ExperimentOptions() {
  holdout_grid.log2_c = {-1, 3, 7, 11, 15};
  holdout_grid.log2_gamma = {3, -1, -5, -9, -13};
}

void stratified_split(const std::vector<Sample>& all, double frac, std::uint64_t seed,
                      std::vector<Sample>& train, std::vector<Sample>& val) {
  common::Rng rng(seed);
  train.clear();
  val.clear();
  for (int cls : {-1, 1}) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (all[i].y == cls) idx.push_back(i);
    }
    for (std::size_t i = idx.size(); i > 1; --i) std::swap(idx[i - 1], idx[rng.below(i)]);
    const auto n_train =
        static_cast<std::size_t>(std::lround(frac * static_cast<double>(idx.size())));
    for (std::size_t k = 0; k < idx.size(); ++k) (k < n_train ? train : val).push_back(all[idx[k]]);
  }
}

namespace {

std::vector<Sample> of_foods(const std::vector<Sample>& s, const std::set<std::string>& foods,
                             bool in) {
  std::vector<Sample> out;
  for (const auto& x : s) {
    if ((foods.count(x.food) != 0) == in) out.push_back(x);
  }
  return out;
}

}  // namespace

namespace {

/// (4): every way of holding out 4 of the foods in `all`, trained on the others with `spec`.
HoldoutResult holdout_splits(const std::vector<Sample>& all, const FeatureSpec& spec,
                             const ExperimentOptions& opt,
                             const std::function<void(const std::string&)>& say) {
  HoldoutResult h;

  std::vector<std::string> foods;
  std::map<std::string, std::string> label;
  for (const auto& s : all) {
    if (label.count(s.food) == 0) foods.push_back(s.food);
    label[s.food] = label_name(s.y);
  }
  const int n = static_cast<int>(foods.size());
  if (n < 5)
    throw InsufficientDataError("holding out 4 foods needs at least 5 foods, the dataset has " +
                                std::to_string(n));
  std::map<std::string, FoodHoldoutStat> st;
  for (const auto& f : foods) st[f] = {f, label[f], 0, 0, 0, 1e300};
  std::map<std::string, int> wrong, count;
  std::map<std::string, double> margin_sum;
  double sum = 0;
  int splits = 0;
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      for (int c = b + 1; c < n; ++c)
        for (int e = c + 1; e < n; ++e) {
          const std::set<std::string> out{
              foods[static_cast<std::size_t>(a)], foods[static_cast<std::size_t>(b)],
              foods[static_cast<std::size_t>(c)], foods[static_cast<std::size_t>(e)]};
          const auto tr = of_foods(all, out, false);
          const auto te = of_foods(all, out, true);
          int pos = 0;
          for (const auto& s : tr) pos += s.y > 0 ? 1 : 0;
          double acc;
          if (pos == 0 || pos == static_cast<int>(tr.size())) {
            // Training foods of one class only: the only possible classifier says that class.
            int ok = 0;
            for (const auto& s : te) ok += (s.y == tr.front().y) ? 1 : 0;
            acc = static_cast<double>(ok) / static_cast<double>(te.size());
            for (const auto& s : te) {
              ++count[s.food];
              if (s.y != tr.front().y) ++wrong[s.food];
            }
          } else {
            const auto m = train_model(tr, spec, opt.holdout_grid);
            int ok = 0;
            for (const auto& s : te) {
              const auto p = m.predict(s.x);
              ok += p.y == s.y ? 1 : 0;
              ++count[s.food];
              if (p.y != s.y) ++wrong[s.food];
              const double mg = s.y * p.decision;
              margin_sum[s.food] += mg;
              st[s.food].min_margin = std::min(st[s.food].min_margin, mg);
            }
            acc = static_cast<double>(ok) / static_cast<double>(te.size());
          }
          for (const auto& f : out) ++st[f].held_out;
          sum += acc;
          ++splits;
          if (acc < h.worst) {
            h.worst = acc;
            h.worst_split.assign(out.begin(), out.end());
          }
          if (splits % 100 == 0) say("hold-out: " + std::to_string(splits) + " splits done");
        }
  h.splits = splits;
  h.mean = sum / splits;
  for (auto& [f, s] : st) {
    s.error_rate = count[f] ? static_cast<double>(wrong[f]) / count[f] : 0;
    s.mean_margin = count[f] ? margin_sum[f] / count[f] : 0;
    if (s.min_margin > 1e299) s.min_margin = 0;
    h.foods.push_back(s);
  }
  std::sort(h.foods.begin(), h.foods.end(), [](const auto& x, const auto& y) {
    return x.error_rate != y.error_rate ? x.error_rate > y.error_rate
                                        : x.mean_margin < y.mean_margin;
  });
  return h;
}

}  // namespace

ExperimentResult run_experiment(const std::vector<TrialRow>& rows, const ExperimentOptions& opt,
                                const std::function<void(const std::string&)>& progress) {
  ExperimentResult res;
  res.trials = static_cast<int>(rows.size());
  Dataset d;
  d.rows = rows;
  auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };

  // (1) single parameter sets, 3:7 split.
  for (const auto& set : paper_parameter_sets()) {
    FeatureSpec spec;
    spec.trials = {set};
    const auto all = d.samples(spec);
    std::vector<Sample> tr, va;
    stratified_split(all, opt.train_fraction, opt.seed, tr, va);
    const auto m = train_model(tr, spec, opt.grid);
    res.single_set.push_back({set, accuracy(m, va), paper_single_set_accuracy(set)});
    say("single set " + FeatureSpec{{set}, 200, 50, 50, true}.to_string().substr(7, 12) + " done");
  }

  // (2) the pair (-10, 0.5) + (-5, 0), same split.
  FeatureSpec pair;
  pair.trials = {{-5.0, 0.0}, {-10.0, 0.5}};
  const auto all = d.samples(pair);
  const auto split_accuracy = [&](const std::vector<Sample>& samples, const FeatureSpec& spec) {
    std::vector<Sample> tr, va;
    stratified_split(samples, opt.train_fraction, opt.seed, tr, va);
    return accuracy(train_model(tr, spec, opt.grid), va);
  };
  res.pair_accuracy = split_accuracy(all, pair);
  say("pair done");

  // (3) unseen foods: train on the others, test on these.
  std::set<std::string> unseen(opt.unseen.begin(), opt.unseen.end());
  res.unseen = opt.unseen;
  {
    const auto tr = of_foods(all, unseen, false);
    const auto te = of_foods(all, unseen, true);
    if (te.empty()) throw InsufficientDataError("none of the unseen foods is in the dataset");
    res.unseen_split_accuracy = accuracy(train_model(tr, pair, opt.grid), te);
    say("unseen split done");
  }
  // (2)-(4) again with the descent as a third feature per trial.
  FeatureSpec pair_d = pair;
  pair_d.descent = true;
  std::vector<Sample> all_d;
  if (opt.descent) {
    all_d = d.samples(pair_d);  // throws naming a row recorded without the descent
    res.descent = true;
    res.pair_descent_accuracy = split_accuracy(all_d, pair_d);
    res.unseen_split_descent_accuracy =
        accuracy(train_model(of_foods(all_d, unseen, false), pair_d, opt.grid),
                 of_foods(all_d, unseen, true));
    say("pair and unseen split with the descent done");
  }
  if (opt.holdout) {
    res.holdout = holdout_splits(all, pair, opt, say);
    if (opt.descent) res.holdout_descent = holdout_splits(all_d, pair_d, opt, say);
  }

  return res;
}

}  // namespace robocut::eval
