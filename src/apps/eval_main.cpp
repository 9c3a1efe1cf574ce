// robocut-eval: the paper's evaluation in one command (docs/results.md): per food, the knife the
// trial cuts choose, the fixed policy, PPO from scratch and from the shipped pre-trained models,
// the few-trial tuner, all through the daemon's control step in lockstep; the table beside the
// paper's numbers, the figures' data, and the plots.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "eval_report.hpp"
#include "exit_codes.hpp"
#include "library_options.hpp"
#include "plot_script.hpp"
#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/common/knife.hpp"
#include "robocut/common/version.hpp"
#include "robocut/eval/ppo_training.hpp"
#include "robocut/eval/sweep.hpp"
#include "robocut/eval/tuning.hpp"
#include "robocut/knife/selection.hpp"
#include "robocut/learn/model_file.hpp"
#include "robocut/sim/cell_knife_motion.hpp"
#include "robocut/sim/food.hpp"

using namespace robocut;
using nlohmann::json;
using robocut::apps::load_human;
using robocut::apps::num;
using robocut::apps::paper_row;
using robocut::apps::results_md;

using apps::kExitFailure;
using apps::kExitOk;

namespace {

constexpr double kNa = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Options {
  int runs = 5;
  int seed = 1;
  int max_slices = 30;         // PPO from scratch: slices per run (convergence sought within)
  int pretrained_slices = 12;  // PPO pre-trained: slices per run
  int fp_slices = 6;
  int budget = 12;  // tuner
  int sweep_seeds = 2;
  double peak_bound_n = 20;  // safe tuner
  double peak_weight = 0.5;  // peak-aware reward variant
  std::string human;
  std::string out = "eval-results";
  bool json_out = false;
  bool plots = true;
  int jobs = 2;
  std::vector<std::string> foods;
  std::vector<int> seeds;  // --seeds: one evaluation per seed, and a summary over them
  std::string knife_model, fruit_model, serrated_model;
};

// Metrics over a set of slices (pooled over runs): mean and std of R and CR, CE = mean speed /
// mean energy (the paper's definition).
json summary_json(const std::vector<learn::SliceMetrics>& s) {
  const auto m = learn::summarise(s, static_cast<int>(s.size()));
  double ce_sd = 0;
  if (s.size() > 1) {
    double mean = 0;
    for (const auto& x : s) mean += x.ce;
    mean /= static_cast<double>(s.size());
    for (const auto& x : s) ce_sd += (x.ce - mean) * (x.ce - mean);
    ce_sd = std::sqrt(ce_sd / static_cast<double>(s.size() - 1));
  }
  int cut = 0;
  for (const auto& x : s) cut += x.cut ? 1 : 0;
  return {{"slices", m.slices}, {"r", m.r},   {"r_std", m.r_std},   {"ce", m.ce},
          {"ce_std", ce_sd},    {"cr", m.cr}, {"cr_std", m.cr_std}, {"cut", cut}};
}

// The window the paper measures: the 3 slices after convergence (slices c+1..c+3), or the last 3
// when the run did not converge.
std::pair<int, int> window(int converged, int n) {
  if (converged > 0 && converged + 3 <= n) return {converged, converged + 3};
  return {std::max(0, n - 3), n};
}

class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), t0_(std::chrono::steady_clock::now()) {}
  void say(const std::string& food, const std::string& what) {
    if (quiet_) return;
    std::lock_guard<std::mutex> l(mu_);
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    std::fprintf(stderr, "[%6.1f s] %-12s %s\n", t, food.c_str(), what.c_str());
  }

 private:
  bool quiet_;
  std::chrono::steady_clock::time_point t0_;
  std::mutex mu_;
};

struct FoodOut {
  json j;
  std::string curves_csv, slices_csv, trace_csv;
  std::string error;
};

learn::TunerOptions tuner_box(const common::Config& cfg, sim::KnifeId knife) {
  const auto box = learn::SetPointBox::from_config(cfg);
  learn::TunerOptions o;
  o.fz_min_n = box.fz_min_n;
  o.fz_max_n = std::min(box.fz_max_n, -2.0);
  o.vs_min_cm_s = 0;
  o.vs_max_cm_s = box.vs_max_cm_s;
  const auto fp = common::paper_fixed_policy(
      knife == sim::KnifeId::kSerrated ? common::Knife::kSerrated : common::Knife::kFruit);
  o.start_fz_n = std::clamp(fp.fz_n, o.fz_min_n, o.fz_max_n);
  o.start_vs_cm_s = std::clamp(fp.vs_cm_s, o.vs_min_cm_s, o.vs_max_cm_s);
  return o;
}

FoodOut evaluate_food(const std::string& food, const Options& opt, const sim::FoodLibrary& foods,
                      const sim::KnifeLibrary& knives, const common::Config& cfg,
                      const knife::KnifeModel& kmodel, Progress& pr) {
  FoodOut out;
  json& j = out.j;
  j["food"] = food;
  const sim::Lockstep ls(foods, knives, cfg);
  const auto seed0 = static_cast<std::uint64_t>(opt.seed);
  std::ostringstream curves, slices, trace;

  // 1. The knife: home, the model's trial cuts, the SVM (knife::select_knife, as robocutd does).
  pr.say(food, "trial cuts and knife selection");
  sim::LockstepCell kcell(foods, knives, cfg, food, seed0, sim::KnifeId::kFruit);
  sim::CellKnifeMotion motion(kcell);
  if (!kcell.sequencer().request_home()) throw Error("home refused in lockstep");
  motion.run(30);
  const auto sel = knife::select_knife(motion, kmodel);
  const bool serrated = sel.knife == common::Knife::kSerrated;
  const auto knife = serrated ? sim::KnifeId::kSerrated : sim::KnifeId::kFruit;
  const std::string kname = serrated ? "serrated" : "fruit";
  j["knife"] = {{"chosen", kname},
                {"library_label", foods.get(food).label},
                {"decision", sel.prediction.decision},
                {"features", sel.features}};
  if (const auto* p = paper_row(food)) j["knife"]["paper"] = p->knife;

  // 2. Constant set-points over a grid: the best constant setting (the tuner's target) and the
  // peak-aware reward's optimum.
  pr.say(food, "set-point sweep (" + std::to_string(opt.sweep_seeds) + " samples per cell)");
  eval::SweepSpec ss;
  ss.food = food;
  ss.knife = knife;
  ss.fz_n = eval::default_sweep_forces();
  ss.vs_cm_s = eval::default_sweep_speeds();
  ss.seeds = opt.sweep_seeds;
  ss.seed0 = seed0 + 1000;
  const auto sw = eval::run_sweep(ls, ss);
  double best_r = kNa;
  if (sw.best >= 0) {
    const auto& b = sw.cells[static_cast<std::size_t>(sw.best)];
    best_r = b.reward;
    j["best_constant"] = {{"fz_n", b.fz_n},
                          {"vs_cm_s", b.vs_cm_s},
                          {"r", b.reward},
                          {"peak_fz_n", std::abs(b.peak_fz_n)}};
  } else {
    j["best_constant"] = nullptr;
  }
  {
    int bi = -1;
    double bv = -1e300;
    for (std::size_t i = 0; i < sw.cells.size(); ++i) {
      const auto& c = sw.cells[i];
      if (c.cuts < c.runs) continue;
      const double v = eval::peak_aware_reward(c.reward, c.peak_fz_n, opt.peak_weight);
      if (v > bv) {
        bv = v;
        bi = static_cast<int>(i);
      }
    }
    if (bi >= 0) {
      const auto& c = sw.cells[static_cast<std::size_t>(bi)];
      j["peak_aware_optimum"] = {{"weight", opt.peak_weight}, {"fz_n", c.fz_n},
                                 {"vs_cm_s", c.vs_cm_s},      {"r", c.reward},
                                 {"r_peak_aware", bv},        {"peak_fz_n", std::abs(c.peak_fz_n)}};
    }
  }

  // 3. The fixed policy: the same items as PPO's runs (a food sample varies more than the
  // methods differ on hard foods), the last 3 of its slices per run, pooled.
  const auto fpp = common::paper_fixed_policy(sel.knife);
  {
    std::vector<learn::SliceMetrics> last;
    json runs = json::array();
    for (int run = 0; run < opt.runs; ++run) {
      pr.say(food, "fixed policy run " + std::to_string(run + 1) + "/" + std::to_string(opt.runs));
      const auto fp = eval::run_constant(ls, food, knife, fpp.fz_n, fpp.vs_cm_s, opt.fp_slices,
                                         seed0 + 10 * static_cast<std::uint64_t>(run));
      std::vector<learn::SliceMetrics> mine;
      for (std::size_t i = fp.slices.size() >= 3 ? fp.slices.size() - 3 : 0; i < fp.slices.size();
           ++i)
        mine.push_back(fp.slices[i].metrics);
      last.insert(last.end(), mine.begin(), mine.end());
      json rj = summary_json(mine);
      if (fp.fault != common::Fault::kNone) rj["fault"] = common::fault_name(fp.fault);
      runs.push_back(rj);
      for (std::size_t i = 0; i < fp.slices.size(); ++i)
        slices << food << ",fp," << run << ',' << i + 1 << ',' << fp.slices[i].metrics.reward << ','
               << fpp.fz_n << ',' << fpp.vs_cm_s << ',' << fp.slices[i].peak_fz_n << '\n';
    }
    j["fp"] = summary_json(last);
    j["fp"]["fz_n"] = fpp.fz_n;
    j["fp"]["vs_cm_s"] = fpp.vs_cm_s;
    j["fp"]["runs"] = runs;
  }

  // 4. PPO from scratch and from the shipped pre-trained model.
  const std::string pre_path = serrated ? opt.serrated_model : opt.fruit_model;
  for (const bool pre : {false, true}) {
    const std::string method = pre ? "ppo_pretrained" : "ppo_scratch";
    json runs = json::array();
    std::vector<learn::SliceMetrics> pooled;
    std::vector<double> conv_slices;
    for (int run = 0; run < opt.runs; ++run) {
      pr.say(food, method + " run " + std::to_string(run + 1) + "/" + std::to_string(opt.runs));
      common::LearnConfig lc = cfg.learn;
      lc.seed = opt.seed * 100 + run;
      learn::Ppo ppo(lc, cfg.reward.gamma);
      if (pre) {
        (void)learn::load_model(pre_path, ppo);
        ppo.restart_schedule();
      }
      eval::TrainSpec ts;
      ts.food = food;
      ts.knife = knife;
      ts.slices = pre ? opt.pretrained_slices : opt.max_slices;
      ts.seed = seed0 + 10 * static_cast<std::uint64_t>(run) + (pre ? 5 : 0);
      const auto r = eval::run_ppo(ls, ppo, ts);
      const int n = static_cast<int>(r.slices.size());
      const auto [w0, w1] = window(r.convergence.slice, n);
      std::vector<learn::SliceMetrics> win(r.slices.begin() + w0, r.slices.begin() + w1);
      pooled.insert(pooled.end(), win.begin(), win.end());
      std::vector<double> rs;
      for (const auto& m : r.slices) rs.push_back(m.cut ? m.reward : -kInf);  // stuck: no success
      // The converged set-points: the mean over the window's policy steps.
      double fz = 0, vs = 0;
      int ns = 0;
      for (const auto& t : r.trace) {
        if (t.slice > w0 && t.slice <= w1) {
          fz += t.fz_n;
          vs += t.vs_cm_s;
          ++ns;
        }
      }
      json rj = summary_json(win);
      rj["converged_at_slice"] =
          r.convergence.slice > 0 ? json(r.convergence.slice) : json(nullptr);
      rj["window"] = {w0 + 1, w1};
      rj["slices_run"] = n;
      rj["slices_to_5pct"] =
          std::isfinite(best_r) ? json(eval::slices_to_reach(rs, best_r)) : json(nullptr);
      rj["fz_n"] = ns > 0 ? json(fz / ns) : json(nullptr);
      rj["vs_cm_s"] = ns > 0 ? json(vs / ns) : json(nullptr);
      rj["wall_s"] = r.wall_s;
      rj["dropped_transitions"] = r.dropped;
      if (r.fault != common::Fault::kNone) rj["fault"] = common::fault_name(r.fault);
      runs.push_back(rj);
      if (r.convergence.slice > 0) conv_slices.push_back(r.convergence.slice);
      for (const auto& e : r.episodes)
        curves << food << ',' << method << ',' << run << ',' << e.episode << ',' << e.slice << ','
               << e.episode_return << ',' << e.entropy << '\n';
      for (std::size_t i = 0; i < r.slices.size(); ++i)
        slices << food << ',' << method << ',' << run << ',' << i + 1 << ',' << r.slices[i].reward
               << ",,,\n";
      if (run == 0) {
        for (const auto& t : r.trace)
          trace << food << ',' << method << ',' << t.slice << ',' << t.step << ',' << t.fz_n << ','
                << t.vs_cm_s << '\n';
      }
    }
    json m = summary_json(pooled);
    m["runs"] = runs;
    m["converged_runs"] = conv_slices.size();
    double cmean = 0;
    for (const double c : conv_slices) cmean += c;
    m["mean_converged_at_slice"] =
        conv_slices.empty() ? json(nullptr) : json(cmean / static_cast<double>(conv_slices.size()));
    j[method] = m;
  }

  // 5. The few-trial tuner (plain, safe, and on the peak-aware reward).
  // tuner_centre starts in the middle of the box instead of at the fixed policy: how many slices
  // it needs when the start is not already good.
  struct Variant {
    const char* name;
    double bound, weight;
    bool centre;
  };
  for (const Variant v : {Variant{"tuner", 0, 0, false}, Variant{"tuner_centre", 0, 0, true},
                          Variant{"tuner_safe", opt.peak_bound_n, 0, false},
                          Variant{"tuner_peak_aware", 0, opt.peak_weight, false}}) {
    json runs = json::array();
    std::vector<learn::SliceMetrics> pooled;
    double peak_sum = 0;
    int peak_n = 0;
    for (int run = 0; run < opt.runs; ++run) {
      pr.say(food, std::string(v.name) + " run " + std::to_string(run + 1) + "/" +
                       std::to_string(opt.runs));
      eval::TuneSpec ts;
      ts.food = food;
      ts.knife = knife;
      ts.budget = opt.budget;
      ts.final_slices = 3;
      ts.seed = seed0 + 10 * static_cast<std::uint64_t>(run) + 7;
      ts.tuner = tuner_box(cfg, knife);
      ts.tuner.peak_bound_n = v.bound;
      if (v.bound > 0) ts.tuner.start_fz_n = std::max(ts.tuner.fz_min_n, -0.8 * v.bound);
      if (v.centre) {
        ts.tuner.start_fz_n = 0.5 * (ts.tuner.fz_min_n + ts.tuner.fz_max_n);
        ts.tuner.start_vs_cm_s = 0.5 * (ts.tuner.vs_min_cm_s + ts.tuner.vs_max_cm_s);
      }
      ts.peak_weight = v.weight;
      const auto r = eval::run_tuned(ls, ts);
      std::vector<learn::SliceMetrics> fin;
      std::vector<double> rs;
      double max_peak = 0;
      for (const auto& s : r.slices) {
        if (s.recommended) {
          fin.push_back(s.metrics);
          peak_sum += s.peak_fz_n;
          ++peak_n;
        } else {
          rs.push_back(s.metrics.cut ? s.metrics.reward : -kInf);
        }
        max_peak = std::max(max_peak, s.peak_fz_n);
      }
      pooled.insert(pooled.end(), fin.begin(), fin.end());
      json rj = summary_json(fin);
      rj["fz_n"] = r.best.fz_n;
      rj["vs_cm_s"] = r.best.vs_cm_s;
      rj["slices_to_5pct"] =
          std::isfinite(best_r) ? json(eval::slices_to_reach(rs, best_r)) : json(nullptr);
      rj["max_peak_fz_n"] = max_peak;
      rj["slices_run"] = opt.budget;
      rj["wall_s"] = r.wall_s;
      if (r.fault != common::Fault::kNone) rj["fault"] = common::fault_name(r.fault);
      runs.push_back(rj);
      for (std::size_t i = 0; i < r.slices.size(); ++i)
        slices << food << ',' << v.name << ',' << run << ',' << i + 1 << ','
               << r.slices[i].metrics.reward << ',' << r.slices[i].fz_n << ','
               << r.slices[i].vs_cm_s << ',' << r.slices[i].peak_fz_n << '\n';
    }
    json m = summary_json(pooled);
    m["runs"] = runs;
    m["mean_peak_fz_n"] = peak_n > 0 ? json(peak_sum / peak_n) : json(nullptr);
    if (v.bound > 0) m["peak_bound_n"] = v.bound;
    if (v.weight > 0) m["peak_weight"] = v.weight;
    j[v.name] = m;
  }
  out.curves_csv = curves.str();
  out.slices_csv = slices.str();
  out.trace_csv = trace.str();
  pr.say(food, "done");
  return out;
}

// The inputs every seed of an evaluation shares, loaded and checked once.
struct Inputs {
  const common::Config& cfg;
  const sim::FoodLibrary& foods;
  const sim::KnifeLibrary& knives;
  const knife::KnifeModel& kmodel;
  const json& human;
};

// One evaluation at opt.seed: every food of opt.foods, the files in opt.out and the figures.
// Returns what results.json holds.
json run_paper(const Options& opt, const std::string& command, const Inputs& in) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto& cfg = in.cfg;
  const auto& foods = in.foods;
  const auto& knives = in.knives;
  const auto& kmodel = in.kmodel;
  const auto& human = in.human;
  std::filesystem::create_directories(opt.out);
  Progress pr(false);
  std::vector<FoodOut> outs(opt.foods.size());
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i = next++; i < opt.foods.size(); i = next++) {
      try {
        outs[i] = evaluate_food(opt.foods[i], opt, foods, knives, cfg, kmodel, pr);
      } catch (const std::exception& e) {
        outs[i].error = e.what();
        pr.say(opt.foods[i], std::string("failed: ") + e.what());
      }
    }
  };
  std::vector<std::thread> pool;
  const int jobs = std::min<int>(opt.jobs, static_cast<int>(opt.foods.size()));
  for (int i = 0; i < jobs; ++i) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  for (std::size_t i = 0; i < outs.size(); ++i) {
    if (!outs[i].error.empty())
      throw Error("evaluating " + opt.foods[i] + " failed: " + outs[i].error);
  }

  json all;
  all["format"] = "robocut-eval-paper/1";
  all["command"] = command;
  all["version"] = version_string();
  all["config_digest"] = common::config_digest(cfg);
  all["runs"] = opt.runs;
  all["seed"] = opt.seed;
  all["jobs"] = jobs;
  all["peak_bound_n"] = opt.peak_bound_n;
  all["peak_weight"] = opt.peak_weight;
  all["budget"] = opt.budget;
  all["max_slices"] = opt.max_slices;
  all["pretrained_slices"] = opt.pretrained_slices;
  // The file says what its figures are (robocut-human evaluate --note): the table shows it.
  all["human_source"] = opt.human.empty()
                            ? json(nullptr)
                            : json(human.contains("source") && human["source"].is_string() &&
                                           !human["source"].get<std::string>().empty()
                                       ? human["source"].get<std::string>() + " (" + opt.human + ")"
                                       : opt.human);
  all["foods"] = json::array();
  std::string curves = "food,method,run,episode,slice,return,entropy\n";
  std::string slices = "food,method,run,slice,reward,fz_n,vs_cm_s,peak_fz_n\n";
  std::string trace = "food,method,slice,step,fz_n,vs_cm_s\n";
  for (auto& o : outs) {
    const std::string food = o.j["food"];
    if (!human.is_null() && human["foods"].contains(food)) {
      o.j["human"] = human["foods"][food];
      // A rendered or synthetic stand-in says so in every cell it fills.
      o.j["human"]["example"] = human.value("example", false);
    }
    if (const auto* p = paper_row(food)) {
      json pj;
      const char* names[] = {"rl", "fp", "human"};
      for (int i = 0; i < 3; ++i) {
        pj[names[i]] = {{"r", num(p->r[i])},   {"r_std", num(p->r_sd[i])},
                        {"ce", num(p->ce[i])}, {"ce_std", num(p->ce_sd[i])},
                        {"cr", num(p->cr[i])}, {"cr_std", num(p->cr_sd[i])}};
      }
      pj["knife"] = p->knife;
      o.j["paper"] = pj;
    }
    all["foods"].push_back(o.j);
    curves += o.curves_csv;
    slices += o.slices_csv;
    trace += o.trace_csv;
  }
  all["wall_s"] =
      std::round(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() *
                 10) /
      10;
  // Shape checks the paper states (docs/results.md discusses them).
  int rl_best = 0, fp_ce = 0, scratch_best = 0, pre_best = 0, conv_scratch = 0, conv_pre = 0;
  json rl_missed = json::array();
  for (const auto& f : all["foods"]) {
    const double fp = f["fp"]["r"].get<double>();
    const double sc = f["ppo_scratch"]["r"].get<double>();
    const double pre = f["ppo_pretrained"]["r"].get<double>();
    if (std::max(sc, pre) > fp) {
      ++rl_best;
    } else {
      rl_missed.push_back(f["food"]);
    }
    if (sc > fp) ++scratch_best;
    if (pre > fp) ++pre_best;
    conv_scratch += f["ppo_scratch"]["converged_runs"].get<int>();
    conv_pre += f["ppo_pretrained"]["converged_runs"].get<int>();
    if (f["fp"]["ce"].get<double>() >= 0.9 * f["ppo_scratch"]["ce"].get<double>()) ++fp_ce;
  }
  const int n_foods = static_cast<int>(all["foods"].size());
  all["shape"] = {{"rl_above_fp_on_r", rl_best},
                  {"rl_not_above_fp", rl_missed},
                  {"ppo_scratch_above_fp_on_r", scratch_best},
                  {"ppo_pretrained_above_fp_on_r", pre_best},
                  {"ppo_scratch_converged_runs", conv_scratch},
                  {"ppo_pretrained_converged_runs", conv_pre},
                  {"runs_per_method", n_foods * opt.runs},
                  {"fp_ce_within_10pct_of_rl", fp_ce},
                  {"foods", n_foods}};
  const std::string dir = opt.out;
  common::write_file_atomic(dir + "/results.json", all.dump(2) + "\n");
  common::write_file_atomic(dir + "/results.md", results_md(all));
  common::write_file_atomic(dir + "/curves.csv", curves);
  common::write_file_atomic(dir + "/slices.csv", slices);
  common::write_file_atomic(dir + "/setpoints.csv", trace);
  std::fprintf(stderr, "robocut-eval: %zu foods in %.1f s: %s/results.md, results.json\n",
               opt.foods.size(), all["wall_s"].get<double>(), dir.c_str());
  if (opt.plots) {
    const std::string cmd = apps::plot_command("plot_results.py", "'" + dir + "'");
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr,
                   "robocut-eval: warning: drawing the figures failed (needs "
                   "python3-matplotlib: apt-get install python3-matplotlib; or set "
                   "ROBOCUT_PYTHON); the data is in %s, draw later with tools/plot_results.py "
                   "%s\n",
                   dir.c_str(), dir.c_str());
    }
  }
  return all;
}

// The evaluation repeated at each of opt.seeds, each into opt.out/seed-S/ (the files of one
// evaluation), and what the paper's claims come to over the seeds: seeds.json and seeds.md in
// opt.out. Returns what seeds.json holds.
json run_seeds(const Options& opt, const std::string& command, const Inputs& in) {
  std::filesystem::create_directories(opt.out);
  json sj;
  sj["format"] = "robocut-eval-seeds/1";
  sj["command"] = command;
  sj["version"] = version_string();
  sj["config_digest"] = common::config_digest(in.cfg);
  sj["seeds"] = json::array();
  std::string md =
      "# robocut-eval paper over " + std::to_string(opt.seeds.size()) + " seeds\n\n`" + command +
      "`\n\nPer seed: foods on which PPO (the better of from scratch and "
      "pre-trained) has a higher R than the fixed policy (the paper: 9 of 10), each "
      "method's count, and runs that met the convergence criterion (docs/learning.md). "
      "Each seed's tables are in seed-S/results.md.\n\n"
      "| seed | RL above FP | PPO scratch above FP | PPO pre-trained above FP | "
      "converged from scratch | converged pre-trained | RL not above FP on |\n"
      "|---|---|---|---|---|---|---|\n";
  int met = 0;
  for (std::size_t k = 0; k < opt.seeds.size(); ++k) {
    Options o = opt;
    o.seed = opt.seeds[k];
    o.out = opt.out + "/seed-" + std::to_string(o.seed);
    std::fprintf(stderr, "robocut-eval: seed %d (%zu of %zu) into %s\n", o.seed, k + 1,
                 opt.seeds.size(), o.out.c_str());
    const json r = run_paper(o, command, in);
    const json& sh = r["shape"];
    json row = sh;
    row["seed"] = o.seed;
    row["dir"] = o.out;
    sj["seeds"].push_back(row);
    const int foods = sh["foods"].get<int>(), runs = sh["runs_per_method"].get<int>();
    const int rl = sh["rl_above_fp_on_r"].get<int>();
    // The paper's claim, scaled to the foods evaluated: all but one.
    if (rl >= foods - 1) ++met;
    std::string missed;
    for (const auto& f : sh["rl_not_above_fp"]) {
      missed += (missed.empty() ? "" : ", ") + f.get<std::string>();
    }
    const auto of = [](int a, int b) { return std::to_string(a) + " of " + std::to_string(b); };
    md += "| " + std::to_string(o.seed) + " | " + of(rl, foods) + " | " +
          of(sh["ppo_scratch_above_fp_on_r"].get<int>(), foods) + " | " +
          of(sh["ppo_pretrained_above_fp_on_r"].get<int>(), foods) + " | " +
          of(sh["ppo_scratch_converged_runs"].get<int>(), runs) + " | " +
          of(sh["ppo_pretrained_converged_runs"].get<int>(), runs) + " | " +
          (missed.empty() ? "-" : missed) + " |\n";
  }
  sj["seeds_with_rl_above_fp_on_all_but_one"] = met;
  md += "\nRL above FP on all but one of the foods (the paper's 9 of 10) at " +
        std::to_string(met) + " of " + std::to_string(opt.seeds.size()) + " seeds.\n";
  common::write_file_atomic(opt.out + "/seeds.json", sj.dump(2) + "\n");
  common::write_file_atomic(opt.out + "/seeds.md", md);
  std::fprintf(stderr, "robocut-eval: %zu seeds: %s/seeds.md, seeds.json\n", opt.seeds.size(),
               opt.out.c_str());
  return sj;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"robocut-eval: the paper's evaluation in lockstep simulation (docs/results.md)"};
  app.footer(robocut::apps::kExitCodesHelp);
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("robocut-eval ") + version_string());
  apps::LibraryPaths lib;
  lib.add_options(app);
  Options opt;
  opt.knife_model = sim::firmware_path("models/knife_default.model");
  opt.fruit_model = sim::firmware_path("models/ppo_fruit_cucumber.model");
  opt.serrated_model = sim::firmware_path("models/ppo_serrated_baguette.model");
  auto* paper = app.add_subcommand(
      "paper", "The results table: fixed policy, PPO (scratch, pre-trained), tuner, per food");
  paper->add_option("--runs", opt.runs, "Runs per method and food")
      ->check(CLI::Range(1, 50))
      ->capture_default_str();
  auto* seed_opt = paper->add_option("--seed", opt.seed, "Base seed (0..2^20)")
                       ->check(CLI::Range(0, 1 << 20))
                       ->capture_default_str();
  paper
      ->add_option("--seeds", opt.seeds,
                   "Repeat the evaluation at each of these base seeds (comma-separated), each "
                   "into OUT/seed-S/, with a summary over the seeds in OUT/seeds.md and seeds.json")
      ->delimiter(',')
      ->check(CLI::Range(0, 1 << 20))
      ->excludes(seed_opt);
  paper->add_option("--out", opt.out, "Output directory (results.md, results.json, CSVs, img/)")
      ->capture_default_str();
  paper->add_flag("--json", opt.json_out,
                  "Print results.json (with --seeds: seeds.json) on stdout too");
  paper->add_option("--only", opt.foods, "Foods to evaluate (default: the paper's ten)")
      ->delimiter(',');
  paper->add_option("--max-slices", opt.max_slices, "PPO from scratch: slices per run")
      ->check(CLI::Range(4, 500))
      ->capture_default_str();
  paper
      ->add_option("--pretrained-slices", opt.pretrained_slices,
                   "PPO from a pre-trained model: slices per run")
      ->check(CLI::Range(4, 500))
      ->capture_default_str();
  paper->add_option("--budget", opt.budget, "Tuner: slices it chooses before its recommendation")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  paper->add_option("--sweep-seeds", opt.sweep_seeds, "Samples per cell of the constant sweep")
      ->check(CLI::Range(1, 20))
      ->capture_default_str();
  paper->add_option("--peak-bound", opt.peak_bound_n, "Safe tuner: peak |Fz| bound [N]")
      ->check(CLI::Range(2.0, 100.0))
      ->capture_default_str();
  paper
      ->add_option("--peak-weight", opt.peak_weight,
                   "Peak-aware reward: R - w (peak |Fz| / 30 N)^2")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  paper
      ->add_option("--human", opt.human,
                   "Human results (format robocut-human-results/1, docs/results.md)")
      ->check(CLI::ExistingFile);
  paper->add_option("--jobs", opt.jobs, "Foods evaluated in parallel")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  paper->add_flag("!--no-plots", opt.plots, "Do not draw the figures (tools/plot_results.py)");
  paper->add_option("--knife-model", opt.knife_model, "Knife SVM")->capture_default_str();
  paper->add_option("--fruit-model", opt.fruit_model, "Pre-trained PPO, fruit knife")
      ->capture_default_str();
  paper->add_option("--serrated-model", opt.serrated_model, "Pre-trained PPO, serrated knife")
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return apps::parse_exit(app, e);
  }
  std::string command = "robocut-eval";
  for (int i = 1; i < argc; ++i) command += std::string(" ") + argv[i];
  {
    std::vector<int> sorted = opt.seeds;
    std::sort(sorted.begin(), sorted.end());
    if (const auto d = std::adjacent_find(sorted.begin(), sorted.end()); d != sorted.end()) {
      std::fprintf(stderr, "robocut-eval: --seeds names seed %d twice (each writes OUT/seed-%d/)\n",
                   *d, *d);
      return apps::kExitUsage;
    }
  }

  try {
    const auto cfg = common::load_config(lib.config);
    const auto foods = sim::FoodLibrary::load(lib.foods);
    const auto knives = sim::KnifeLibrary::load(lib.knives);
    const auto kmodel = knife::KnifeModel::load(opt.knife_model);
    {
      learn::Ppo probe(cfg.learn, cfg.reward.gamma);  // refuse a bad model before hours of work
      (void)learn::load_model(opt.fruit_model, probe);
      (void)learn::load_model(opt.serrated_model, probe);
    }
    const json human = load_human(opt.human);
    if (opt.foods.empty()) {
      opt.foods = robocut::apps::paper_foods();
    }
    for (const auto& f : opt.foods) (void)foods.get(f);  // unknown food: an error naming it

    const Inputs in{cfg, foods, knives, kmodel, human};
    json all;
    if (opt.seeds.empty()) {
      all = run_paper(opt, command, in);
    } else {
      all = run_seeds(opt, command, in);
    }
    if (opt.json_out) std::cout << all.dump(2) << "\n";
    return kExitOk;
  } catch (const std::exception& e) {
    return apps::report_error("robocut-eval", e);
  }
}
