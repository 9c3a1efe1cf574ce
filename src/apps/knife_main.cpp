// robocut-knife: trial-cut datasets, the knife classifier, and the paper's knife experiments.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "exit_codes.hpp"
#include "library_options.hpp"
#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/version.hpp"
#include "robocut/eval/knife_experiment.hpp"
#include "robocut/knife/classifier.hpp"

using namespace robocut;
using nlohmann::json;

using apps::kExitFailure;
using apps::kExitOk;

namespace {

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

/// "fz:vs,fz:vs" -> trial cuts.
std::vector<knife::TrialCut> parse_sets(const std::string& s) {
  knife::FeatureSpec tmp =
      knife::FeatureSpec::parse("trials=" + s + ";samples=200;drop=50,50;fx=abs");
  return tmp.trials;
}

std::string pct(double a) {
  char b[16];
  std::snprintf(b, sizeof b, "%.2f", a);
  return b;
}

void progress_bar(int done, int total) {
  if (total <= 0) return;
  if (isatty(fileno(stderr)) == 0) {
    // Not a terminal (a log, CI): one line per 10 %.
    if (done == total || (done * 10 / total) != ((done - 1) * 10 / total)) {
      std::fprintf(stderr, "%d/%d trial cuts\n", done, total);
    }
    return;
  }
  const int w = 40;
  const int fill = done * w / total;
  std::fprintf(stderr, "\r[%.*s%*s] %d/%d trial cuts", fill,
               "========================================", w - fill, "", done, total);
  if (done == total) std::fprintf(stderr, "\n");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"robocut-knife: trial cuts, the knife classifier (SVM) and the knife experiments"};
  app.footer(apps::kExitCodesHelp);
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("robocut-knife ") + version_string());
  apps::LibraryPaths lib;
  lib.add_options(app);

  auto* collect = app.add_subcommand("collect", "Trial cuts in lockstep on the simulated plant");
  std::string c_foods, c_params = "-5:0,-5:0.5,-5:1,-10:0,-10:0.5,-10:1", c_out;
  int c_reps = 5;
  std::uint64_t c_seed = 1;
  collect->add_option("--foods", c_foods, "Comma-separated food ids (default: all)");
  collect->add_option("--params", c_params, "Trial cuts as FZ:VS[,FZ:VS...] (N, cm/s)")
      ->capture_default_str();
  collect->add_option("--reps", c_reps, "Randomised samples per food")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  collect->add_option("--seed", c_seed, "Seed")->capture_default_str();
  collect->add_option("-o,--output", c_out, "Dataset CSV to write")->required();

  auto* train = app.add_subcommand("train", "Train the classifier on a dataset");
  std::string t_data, t_out, t_spec = knife::FeatureSpec{}.to_string();
  int t_folds = 5;
  std::uint64_t t_seed = 1;
  bool t_json = false;
  train->add_option("data", t_data, "Dataset CSV")->required();
  train->add_option("-o,--output", t_out, "Model file to write (atomically)")->required();
  train->add_option("--features", t_spec, "Feature spec")->capture_default_str();
  train->add_option("--folds", t_folds, "Cross-validation folds")
      ->check(CLI::Range(2, 50))
      ->capture_default_str();
  train->add_option("--seed", t_seed, "Fold assignment seed")->capture_default_str();
  train->add_flag("--json", t_json, "Print the result as JSON");

  auto* eval = app.add_subcommand("eval", "Accuracy of a model on a dataset");
  std::string e_model, e_data;
  bool e_json = false;
  eval->add_option("model", e_model, "Model file")->required();
  eval->add_option("data", e_data, "Dataset CSV")->required();
  eval->add_flag("--json", e_json, "Print the result as JSON");

  auto* exp = app.add_subcommand("experiment",
                                 "The paper's knife experiments and the 1001 hold-out splits");
  eval::ExperimentOptions eo;
  bool x_json = false, x_no_holdout = false, x_no_descent = false;
  std::string x_data;
  exp->add_option("--reps", eo.reps, "Trials per food and parameter set (paper: 5)")
      ->capture_default_str();
  exp->add_option("--seed", eo.seed, "Seed")->capture_default_str();
  exp->add_option("--data", x_data, "Use this dataset instead of collecting one");
  exp->add_flag("--no-holdout", x_no_holdout, "Skip the 1001 hold-out splits");
  exp->add_flag("--no-descent", x_no_descent,
                "Only the paper's features: skip (2)-(4) with the knife's descent as a third "
                "feature per trial");
  exp->add_flag("--json", x_json, "Print the results as one JSON object");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return apps::parse_exit(app, e);
  }

  try {
    if (*collect || (*exp && x_data.empty())) {
      const auto cfg = common::load_config(lib.config);
      const auto foods = sim::FoodLibrary::load(lib.foods);
      const auto knives = sim::KnifeLibrary::load(lib.knives);
      sim::Lockstep ls(foods, knives, cfg);
      const auto ids = (*collect && !c_foods.empty()) ? split_list(c_foods) : foods.ids();
      for (const auto& id : ids) (void)foods.get(id);
      const auto sets = *collect ? parse_sets(c_params) : eval::paper_parameter_sets();
      const int reps = *collect ? c_reps : eo.reps;
      const auto seed = *collect ? c_seed : eo.seed;
      const bool show = !(*exp && x_json);
      auto rows =
          eval::collect(ls, foods, ids, sets, reps, seed, knife::FeatureSpec{}, [&](int d, int t) {
            if (show) progress_bar(d, t);
          });
      if (*collect) {
        knife::Dataset d;
        d.rows = rows;
        d.save(c_out);
        std::printf("wrote %zu trial cuts (%zu foods x %zu parameter sets x %d) to %s\n",
                    rows.size(), ids.size(), sets.size(), reps, c_out.c_str());
        return kExitOk;
      }
      knife::Dataset d;
      d.rows = rows;
      x_data = "";
      (void)d;
      eo.holdout = !x_no_holdout;
      eo.descent = !x_no_descent;
      const auto r = eval::run_experiment(rows, eo, [&](const std::string& s) {
        if (x_json) return;
        if (isatty(fileno(stderr)) != 0) {
          std::fprintf(stderr, "\r%-60s", s.c_str());
        } else {
          std::fprintf(stderr, "%s\n", s.c_str());
        }
      });
      if (!x_json && isatty(fileno(stderr)) != 0) std::fprintf(stderr, "\r%-60s\r", "");
      json j;
      j["single_set"] = json::array();
      for (const auto& s : r.single_set) {
        j["single_set"].push_back({{"fz", s.set.fz_n},
                                   {"vs", s.set.vs_cm_s},
                                   {"accuracy", s.accuracy},
                                   {"paper", s.paper}});
      }
      j["pair_accuracy"] = r.pair_accuracy;
      j["unseen_foods"] = r.unseen;
      j["unseen_split_accuracy"] = r.unseen_split_accuracy;
      json hard = json::array();
      for (const auto& f : r.holdout.foods) {
        hard.push_back({{"food", f.food},
                        {"label", f.label},
                        {"error_rate", f.error_rate},
                        {"mean_margin", f.mean_margin},
                        {"min_margin", f.min_margin}});
      }
      j["holdout4"] = {{"splits", r.holdout.splits},
                       {"mean", r.holdout.mean},
                       {"worst", r.holdout.worst},
                       {"worst_split", r.holdout.worst_split},
                       {"hardest_foods", hard}};
      if (r.descent) {
        j["descent"] = {{"pair_accuracy", r.pair_descent_accuracy},
                        {"unseen_split_accuracy", r.unseen_split_descent_accuracy},
                        {"holdout4",
                         {{"splits", r.holdout_descent.splits},
                          {"mean", r.holdout_descent.mean},
                          {"worst", r.holdout_descent.worst},
                          {"worst_split", r.holdout_descent.worst_split}}}};
      } else {
        j["descent"] = nullptr;
      }
      j["trials"] = r.trials;
      if (x_json) {
        std::cout << j.dump(2) << '\n';
        return kExitOk;
      }
      std::printf("Knife selection experiments (%d simulated trial cuts, %d per food and set)\n\n",
                  r.trials, eo.reps);
      std::printf(
          "(1) single parameter set, train:validation 3:7\n\n| Fz~ [N] | Vs~ [cm/s] | accuracy | "
          "paper |\n|---|---|---|---|\n");
      for (const auto& s : r.single_set)
        std::printf("| %.0f | %.1f | %s | %s |\n", s.set.fz_n, s.set.vs_cm_s,
                    pct(s.accuracy).c_str(), pct(s.paper).c_str());
      std::printf("\n(2) the pair (-5 N, 0) + (-10 N, 0.5 cm/s): accuracy %s (paper 1.00)\n",
                  pct(r.pair_accuracy).c_str());
      std::string uf;
      for (const auto& f : r.unseen) uf += (uf.empty() ? "" : ", ") + f;
      std::printf("(3) trained on the other foods, tested on unseen %s: accuracy %s (paper 1.00)\n",
                  uf.c_str(), pct(r.unseen_split_accuracy).c_str());
      if (eo.holdout) {
        std::string ws;
        for (const auto& f : r.holdout.worst_split) ws += (ws.empty() ? "" : ", ") + f;
        std::printf(
            "(4) every way of holding out 4 foods: %d splits, mean accuracy %s, worst %s (held "
            "out: %s)\n\n",
            r.holdout.splits, pct(r.holdout.mean).c_str(), pct(r.holdout.worst).c_str(),
            ws.c_str());
        std::printf(
            "| food | knife | error rate when unseen | mean margin | min margin "
            "|\n|---|---|---|---|---|\n");
        for (const auto& f : r.holdout.foods) {
          std::printf("| %s | %s | %s | %.2f | %.2f |\n", f.food.c_str(), f.label.c_str(),
                      pct(f.error_rate).c_str(), f.mean_margin, f.min_margin);
        }
      }
      if (r.descent) {
        std::printf(
            "\nWith the knife's descent as a third feature per trial (not in the paper; "
            "--no-descent skips):\n(2) the pair: accuracy %s\n(3) unseen %s: accuracy %s\n",
            pct(r.pair_descent_accuracy).c_str(), uf.c_str(),
            pct(r.unseen_split_descent_accuracy).c_str());
        if (eo.holdout) {
          std::string ws;
          for (const auto& f : r.holdout_descent.worst_split) ws += (ws.empty() ? "" : ", ") + f;
          std::printf("(4) %d hold-out splits: mean accuracy %s, worst %s (held out: %s)\n",
                      r.holdout_descent.splits, pct(r.holdout_descent.mean).c_str(),
                      pct(r.holdout_descent.worst).c_str(), ws.c_str());
        }
      }
      return kExitOk;
    }
    if (*exp) {
      const auto d = knife::Dataset::load(x_data);
      eo.holdout = !x_no_holdout;
      // A dataset recorded before the descent feature has none: the paper's features only.
      eo.descent = !x_no_descent && std::all_of(d.rows.begin(), d.rows.end(), [](const auto& row) {
        return std::isfinite(row.descent_mm);
      });
      const auto r = eval::run_experiment(d.rows, eo);
      json j{{"pair_accuracy", r.pair_accuracy},
             {"unseen_split_accuracy", r.unseen_split_accuracy},
             {"pair_descent_accuracy", r.descent ? json(r.pair_descent_accuracy) : json(nullptr)},
             {"unseen_split_descent_accuracy",
              r.descent ? json(r.unseen_split_descent_accuracy) : json(nullptr)}};
      std::cout << j.dump(2) << '\n';
      return kExitOk;
    }
    if (*train) {
      const auto spec = knife::FeatureSpec::parse(t_spec);
      const auto d = knife::Dataset::load(t_data);
      const auto samples = d.samples(spec);
      knife::GridOptions g;
      g.folds = t_folds;
      g.seed = t_seed;
      knife::TrainReport rep;
      const auto m = knife::train_model(samples, spec, g, &rep);
      m.save(t_out);
      const double train_acc = knife::accuracy(m, samples);
      if (t_json) {
        std::cout << json{{"model", t_out},
                          {"samples", samples.size()},
                          {"c", m.c},
                          {"gamma", m.gamma},
                          {"cv_accuracy", rep.cv_accuracy},
                          {"train_accuracy", train_acc},
                          {"support_vectors", m.support_vectors()},
                          {"features", spec.to_string()}}
                         .dump(2)
                  << '\n';
      } else {
        std::printf(
            "trained on %zu samples (%s)\n  C = 2^%g, gamma = 2^%g (grid of %d, %d-fold CV "
            "accuracy %.3f)\n"
            "  %d support vectors, training accuracy %.3f\n  wrote %s\n",
            samples.size(), m.trained_on.c_str(), rep.best_log2_c, rep.best_log2_gamma,
            rep.evaluated, t_folds, rep.cv_accuracy, m.support_vectors(), train_acc, t_out.c_str());
      }
      return kExitOk;
    }
    if (*eval) {
      const auto m = knife::KnifeModel::load(e_model);
      const auto d = knife::Dataset::load(e_data);
      const auto samples = d.samples(m.spec);
      int tp = 0, tn = 0, fp = 0, fn = 0;
      for (const auto& s : samples) {
        const int p = m.predict(s.x).y;
        if (p > 0 && s.y > 0) ++tp;
        if (p < 0 && s.y < 0) ++tn;
        if (p > 0 && s.y < 0) ++fp;
        if (p < 0 && s.y > 0) ++fn;
      }
      const double acc = static_cast<double>(tp + tn) / static_cast<double>(samples.size());
      if (e_json) {
        std::cout << json{{"samples", samples.size()},  {"accuracy", acc},
                          {"serrated_as_serrated", tp}, {"fruit_as_fruit", tn},
                          {"fruit_as_serrated", fp},    {"serrated_as_fruit", fn}}
                         .dump(2)
                  << '\n';
      } else {
        std::printf(
            "%zu samples: accuracy %.3f\n  serrated->serrated %d, fruit->fruit %d, fruit->serrated "
            "%d, serrated->fruit %d\n",
            samples.size(), acc, tp, tn, fp, fn);
      }
      return kExitOk;
    }
  } catch (const std::exception& e) {
    return apps::report_error("robocut-knife", e);
  }
  return kExitOk;
}
