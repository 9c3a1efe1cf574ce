// robocut-learn: the PPO set-point tuner in lockstep (train, run), through the daemon's control
// step and the same agent/learner hand-off (docs/learning.md).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "exit_codes.hpp"
#include "library_options.hpp"
#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/common/version.hpp"
#include "robocut/eval/ppo_training.hpp"
#include "robocut/learn/model_file.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/sim/food.hpp"

using namespace robocut;
using nlohmann::json;

using apps::kExitFailure;
using apps::kExitOk;

namespace {

void progress_bar(int done, int total, const learn::SliceMetrics& m) {
  if (isatty(fileno(stderr)) == 0) {
    std::fprintf(stderr, "slice %d/%d: R %.3f, %s in %.2f s\n", done, total, m.reward,
                 learn::outcome_name(m), m.time_s);
    return;
  }
  const int w = 30, fill = done * w / total;
  std::fprintf(stderr, "\r[%.*s%*s] slice %d/%d  R %.3f  %s %.2f s   ", fill,
               "==============================", w - fill, "", done, total, m.reward,
               learn::outcome_name(m), m.time_s);
  if (done == total) std::fprintf(stderr, "\n");
}

json slice_json(const learn::SliceMetrics& m, double entropy) {
  return {{"slice", m.slice},
          {"cut", m.cut},
          {"faulted", m.faulted},
          {"outcome", learn::outcome_name(m)},
          {"reward", m.reward},
          {"return", m.return_sum},
          {"discounted_return", m.discounted_return},
          {"time_s", m.time_s},
          {"energy_j", m.energy_j},
          {"ce", m.ce},
          {"cr_cm_s", m.cr_cm_s},
          {"episodes", m.episodes},
          {"steps", m.steps},
          {"entropy", entropy}};
}

// Built whole, then written atomically: a full disk is reported, not left as a short file (the
// ofstream it replaced could lose its last buffer on close without a word).
void write_curve(const std::string& path, const eval::TrainResult& r) {
  std::ostringstream f;
  f << "slice,episode,steps,return,entropy,terminal,updated,epochs,kl_stop,approx_kl,"
       "policy_loss,value_loss,update_entropy,explained_variance,lr,update_ms,next_fz_n,"
       "next_vs_cm_s,stale_kl,max_weight,gradient_steps\n";
  for (const auto& e : r.episodes) {
    const auto& u = e.update;
    f << e.slice << ',' << e.episode << ',' << e.steps << ',' << e.episode_return << ','
      << e.entropy << ',' << (e.terminal ? 1 : 0) << ',' << (e.updated ? 1 : 0) << ',' << u.epochs
      << ',' << (u.kl_stop ? 1 : 0) << ',' << u.approx_kl << ',' << u.policy_loss << ','
      << u.value_loss << ',' << u.entropy << ',' << u.explained_variance << ',' << u.lr << ','
      << u.update_ms << ',' << e.next_fz_n << ',' << e.next_vs_cm_s << ',' << u.stale_kl << ','
      << u.max_weight << ',' << u.gradient_steps << '\n';
  }
  common::write_file_atomic(path, f.str());
}

struct PretrainOptions {
  std::string food, knife = "fruit", out;
  int slices = 20, first_seed = 1, candidates = 10;
  bool slim = false, json_out = false;
};

/// Train `o.candidates` seeds from scratch, pick the one to ship by eval::pick_pretrained (the
/// training runs alone decide) and write it: trained again from its seed, so the file is exactly
/// what `train --seed S` writes.
int pretrain(const apps::LibraryPaths& lib, const PretrainOptions& o) {
  const auto base = common::load_config(lib.config);
  const auto foods = sim::FoodLibrary::load(lib.foods);
  const auto knives = sim::KnifeLibrary::load(lib.knives);
  (void)foods.get(o.food);
  eval::TrainSpec spec;
  spec.food = o.food;
  spec.knife = o.knife == "serrated" ? sim::KnifeId::kSerrated : sim::KnifeId::kFruit;
  spec.slices = o.slices;
  // `bytes`: the model as `train` writes it, at the end of the last slice (the daemon's save
  // point; the learner may still be updating on that slice's last episode when run_ppo returns).
  auto train_seed = [&](int seed, std::string* bytes) {
    auto cfg = base;
    cfg.learn.seed = seed;
    spec.seed = static_cast<std::uint64_t>(seed);
    sim::Lockstep ls(foods, knives, cfg);
    learn::Ppo ppo(cfg.learn, cfg.reward.gamma);
    auto r = eval::run_ppo(ls, ppo, spec, [&](int done, const learn::SliceMetrics&) {
      if (bytes != nullptr && done == spec.slices)
        *bytes = learn::serialize_model(ppo, learn::ModelInfo{o.knife, o.food, done}, !o.slim);
    });
    if (r.fault != common::Fault::kNone) {
      throw RobotError("seed " + std::to_string(seed) + ": the run ended in fault " +
                       std::string(common::fault_name(r.fault)) + "; nothing written");
    }
    return r;
  };
  std::vector<eval::PretrainCandidate> cands;
  for (int i = 0; i < o.candidates; ++i) {
    const int seed = o.first_seed + i;
    const auto r = train_seed(seed, nullptr);
    cands.push_back(eval::pretrain_candidate(seed, r));
    const auto& c = cands.back();
    std::fprintf(stderr,
                 "candidate %d/%d (seed %d): R %.3f, entropy %.2f nats over the last 3, %s\n",
                 i + 1, o.candidates, seed, c.r_last3, c.entropy_last3,
                 c.converged_at_end ? "converged at the end" : "not converged at the end");
  }
  const int pick = eval::pick_pretrained(cands);
  json j;
  j["food"] = o.food;
  j["knife"] = o.knife;
  j["slices"] = o.slices;
  j["candidates"] = json::array();
  for (const auto& c : cands) {
    j["candidates"].push_back(
        {{"seed", c.seed},
         {"converged_at_end", c.converged_at_end},
         {"entropy_last3", c.entropy_last3},
         {"r_last3", c.r_last3},
         {"converged_at_slice",
          c.converged_at_slice < 0 ? json(nullptr) : json(c.converged_at_slice)}});
  }
  if (pick < 0) {
    if (o.json_out) std::cout << j.dump(2) << "\n";
    std::fprintf(stderr,
                 "robocut-learn: none of seeds %d-%d ends its %d slices converged (R within 10 %% "
                 "over the last 3 slices, entropy < %.2f); %s not written: train longer "
                 "(--slices) or try more seeds (--candidates)\n",
                 o.first_seed, o.first_seed + o.candidates - 1, o.slices,
                 eval::Convergence::kEntropy, o.out.c_str());
    return kExitFailure;
  }
  const auto& chosen = cands[static_cast<std::size_t>(pick)];
  // Trained again from its seed, the model taken at its last slice: byte for byte what `train
  // --seed` writes. Written (atomically) only if the second run repeats the first.
  std::string bytes;
  const auto again = train_seed(chosen.seed, &bytes);
  if (again.last3.r != chosen.r_last3) {
    throw Error("seed " + std::to_string(chosen.seed) + " trained twice gave two results (R " +
                std::to_string(chosen.r_last3) + " and " + std::to_string(again.last3.r) +
                "): training is not deterministic; " + o.out + " not written");
  }
  common::write_file_atomic(o.out, bytes);
  j["chosen_seed"] = chosen.seed;
  j["out"] = o.out;
  if (o.json_out) {
    std::cout << j.dump(2) << "\n";
    return kExitOk;
  }
  std::printf("%s, %s knife, %d slices per candidate, seeds %d-%d\n", o.food.c_str(),
              o.knife.c_str(), o.slices, o.first_seed, o.first_seed + o.candidates - 1);
  std::printf("| seed | R last 3 | entropy last 3 [nats] | converged at slice | at the end |\n");
  std::printf("|---|---|---|---|---|\n");
  for (const auto& c : cands) {
    std::printf("| %d%s | %.3f | %.2f | %s | %s |\n", c.seed,
                c.seed == chosen.seed ? " (chosen)" : "", c.r_last3, c.entropy_last3,
                c.converged_at_slice < 0 ? "-" : std::to_string(c.converged_at_slice).c_str(),
                c.converged_at_end ? "converged" : "no");
  }
  std::printf(
      "chosen: seed %d, the lowest entropy of the runs that end converged within %.0f %% of "
      "their best R\nmodel: %s\n",
      chosen.seed, eval::kPretrainRWithin * 100, o.out.c_str());
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"robocut-learn: PPO tunes the cutting set-points, in lockstep simulation"};
  app.footer(apps::kExitCodesHelp);
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("robocut-learn ") + version_string());
  apps::LibraryPaths lib;
  lib.add_options(app, "robocut.toml ([learn], [reward], control limits)");

  eval::TrainSpec spec;
  std::string knife = "fruit", init, out, model, curve, log_path;
  bool json_out = false, slim = false;
  int seed = 1;
  auto add_common = [&](CLI::App* c) {
    c->add_option("--food", spec.food, "Food id (foods.toml)")->required();
    c->add_option("--knife", knife, "fruit or serrated")
        ->check(CLI::IsMember({"fruit", "serrated"}))
        ->capture_default_str();
    c->add_option("--slices", spec.slices, "Slices to cut")
        ->check(CLI::Range(1, 10000))
        ->capture_default_str();
    c->add_option("--seed", seed, "Seed of the food sample, noise and sampling (0..2^31-1)")
        ->check(CLI::Range(0, 2147483647))
        ->capture_default_str();
    c->add_flag("--json", json_out, "Print the result as JSON on stdout");
    c->add_option("--curve", curve, "Write the per-episode learning curve (CSV) here");
    c->add_option("--log", log_path,
                  "Write the session log (CSV, every control tick) here: plot it with "
                  "tools/plot_session.py, measure it with robocut-replay LOG --metrics, replay "
                  "it with robocut-replay LOG");
  };
  auto* train = app.add_subcommand("train", "Train a policy (from scratch or --init MODEL)");
  add_common(train);
  train->add_option("--init", init, "Start from this model (fine-tuning: the schedule restarts)");
  train->add_option("--out", out, "Model file to write (atomically, after every slice)")
      ->required();
  train->add_flag("--slim", slim,
                  "Leave the optimiser state out of the model (a third of the size; for shipping "
                  "pre-trained models: fine-tuning restarts the optimiser anyway)");
  auto* run = app.add_subcommand("run", "Cut with a trained policy (learning on unless --frozen)");
  add_common(run);
  run->add_option("--model", model, "Model file")->required();
  run->add_flag("--frozen", spec.frozen, "Run the policy without learning");
  run->add_flag("--greedy", spec.greedy, "Take the most probable action instead of sampling");

  PretrainOptions pre;
  auto* pt = app.add_subcommand(
      "pretrain",
      "Train seeded candidates from scratch and write the one to ship: of those whose last 3 "
      "slices meet the convergence criterion with an R within " +
          std::to_string(static_cast<int>(std::lround(eval::kPretrainRWithin * 100))) +
          " % of the best of them, the lowest entropy");
  pt->add_option("--food", pre.food, "Food id (foods.toml)")->required();
  pt->add_option("--knife", pre.knife, "fruit or serrated")
      ->check(CLI::IsMember({"fruit", "serrated"}))
      ->capture_default_str();
  pt->add_option("--slices", pre.slices, "Slices per candidate")
      ->check(CLI::Range(3, 10000))
      ->capture_default_str();
  pt->add_option("--first-seed", pre.first_seed, "Seed of the first candidate")
      ->check(CLI::Range(0, 2147483000))
      ->capture_default_str();
  pt->add_option("--candidates", pre.candidates, "Candidates (seeds first-seed, first-seed+1, ...)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  pt->add_option("--out", pre.out, "Model file to write (atomically; only if one is chosen)")
      ->required();
  pt->add_flag("--slim", pre.slim, "Leave the optimiser state out of the model");
  pt->add_flag("--json", pre.json_out, "Print the candidates and the choice as JSON on stdout");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return apps::parse_exit(app, e);
  }

  try {
    if (*pt) return pretrain(lib, pre);
    auto cfg = common::load_config(lib.config);
    cfg.learn.seed = seed;
    const auto foods = sim::FoodLibrary::load(lib.foods);
    const auto knives = sim::KnifeLibrary::load(lib.knives);
    (void)foods.get(spec.food);
    spec.knife = knife == "serrated" ? sim::KnifeId::kSerrated : sim::KnifeId::kFruit;
    spec.seed = static_cast<std::uint64_t>(seed);
    sim::Lockstep ls(foods, knives, cfg);
    learn::Ppo ppo(cfg.learn, cfg.reward.gamma);
    learn::ModelInfo info{knife, spec.food, 0};
    const std::string from = *train ? init : model;
    if (!from.empty()) {
      info = learn::load_model_to_train(from, ppo);
      if (info.knife != "-" && info.knife != knife) {
        std::fprintf(stderr,
                     "robocut-learn: warning: %s was trained with the %s knife, cutting with the "
                     "%s knife\n",
                     from.c_str(), info.knife.c_str(), knife.c_str());
      }
      if (*train) ppo.restart_schedule();
    }
    const std::string save_to = *train ? out : "";
    std::unique_ptr<log::SessionLogWriter> writer;
    if (!log_path.empty()) {
      const json policy{{"policy", "ppo"},
                        {"learning", !spec.frozen},
                        {"greedy", spec.greedy},
                        {"model", from.empty() ? "from scratch" : from},
                        {"slices", spec.slices}};
      log::Metadata m{
          {"food", spec.food},
          {"knife", knife},
          {"policy", policy.dump()},
          {"request", "cut"},
          {"slices", std::to_string(spec.slices)},
          {"seed", std::to_string(seed)},
          {"source", std::string("robocut-learn ") + (*train ? "train" : "run") + " (lockstep)"}};
      log::add_standard_metadata(m, cfg);
      writer = std::make_unique<log::SessionLogWriter>(log_path, m);
      spec.log = writer.get();
    }
    const auto r = eval::run_ppo(ls, ppo, spec, [&](int done, const learn::SliceMetrics& m) {
      if (!json_out) progress_bar(done, spec.slices, m);
      if (!save_to.empty()) {
        learn::ModelInfo i = info;
        i.knife = knife;
        i.trained_on =
            info.trained_on == "-" || info.trained_on.empty() || info.trained_on == spec.food
                ? spec.food
                : info.trained_on + "," + spec.food;
        i.slices = info.slices + done;
        learn::save_model(save_to, ppo, i, !slim);  // after every slice, as the daemon does
      }
    });
    if (writer) writer->close();
    if (!curve.empty()) write_curve(curve, r);
    json j;
    j["food"] = spec.food;
    j["knife"] = knife;
    j["seed"] = seed;
    j["frozen"] = spec.frozen;
    j["slices"] = json::array();
    for (std::size_t i = 0; i < r.slices.size(); ++i)
      j["slices"].push_back(slice_json(r.slices[i], r.slice_entropy[i]));
    j["last3"] = {{"slices", r.last3.slices}, {"r", r.last3.r},   {"r_std", r.last3.r_std},
                  {"ce", r.last3.ce},         {"cr", r.last3.cr}, {"cr_std", r.last3.cr_std}};
    j["converged_at_slice"] = r.convergence.slice < 0 ? json(nullptr) : json(r.convergence.slice);
    j["episodes"] = r.episodes.size();
    j["updates"] = ppo.episodes;
    j["dropped_transitions"] = r.dropped;
    j["sim_s"] = r.sim_s;
    j["wall_s"] = r.wall_s;
    if (r.fault != common::Fault::kNone) j["fault"] = common::fault_name(r.fault);
    if (!log_path.empty()) j["log"] = log_path;
    if (json_out) {
      std::cout << j.dump(2) << "\n";
    } else {
      std::printf("%s, %s knife, %d slices (seed %d)%s\n", spec.food.c_str(), knife.c_str(),
                  spec.slices, seed, spec.frozen ? ", frozen" : "");
      std::printf("| slice | R | time [s] | energy [J] | CR [cm/s] | episodes | entropy |\n");
      std::printf("|---|---|---|---|---|---|---|\n");
      for (std::size_t i = 0; i < r.slices.size(); ++i) {
        const auto& m = r.slices[i];
        std::printf("| %zu | %.3f | %.2f%s | %.3f | %.2f | %d | %.2f |\n", i + 1, m.reward,
                    m.time_s, m.cut ? "" : " (stuck)", m.energy_j, m.cr_cm_s, m.episodes,
                    r.slice_entropy[i]);
      }
      std::printf("last 3 slices: R %.3f +- %.3f, CE %.3f, CR %.2f +- %.2f\n", r.last3.r,
                  r.last3.r_std, r.last3.ce, r.last3.cr, r.last3.cr_std);
      if (r.convergence.slice > 0) {
        std::printf("converged at slice %d (R within 10 %% over 3 slices, entropy < %.2f)\n",
                    r.convergence.slice, eval::Convergence::kEntropy);
      } else {
        std::printf("not converged (criterion: R within 10 %% over 3 slices, entropy < %.2f)\n",
                    eval::Convergence::kEntropy);
      }
      std::printf("%zu episodes, %lld updates in all, %.1f s simulated in %.2f s\n",
                  r.episodes.size(), static_cast<long long>(ppo.episodes), r.sim_s, r.wall_s);
      if (!save_to.empty()) std::printf("model: %s\n", save_to.c_str());
      if (!log_path.empty()) std::printf("log: %s\n", log_path.c_str());
    }
    if (r.fault != common::Fault::kNone) {
      std::fprintf(stderr, "robocut-learn: the run ended in fault %s\n",
                   std::string(common::fault_name(r.fault)).c_str());
      return kExitFailure;
    }
    return kExitOk;
  } catch (const std::exception& e) {
    return apps::report_error("robocut-learn", e);
  }
}
