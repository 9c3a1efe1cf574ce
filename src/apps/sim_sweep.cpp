#include "sim_sweep.hpp"

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <vector>

#include "exit_codes.hpp"
#include "plot_script.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/eval/sweep.hpp"
#include "robocut/learn/ppo.hpp"

namespace robocut::apps {

using nlohmann::json;

namespace {

json cell_json(const eval::SweepCell& c) {
  return json{{"fz_n", c.fz_n},
              {"vs_cm_s", c.vs_cm_s},
              {"runs", c.runs},
              {"cuts", c.cuts},
              {"cut_share", c.cut_share},
              {"time_s", c.time_s},
              {"energy_j", c.energy_j},
              {"peak_fz_n", c.peak_fz_n},
              {"peak_fx_n", c.peak_fx_n},
              {"R", c.reward},
              {"discounted_return", c.discounted_return},
              {"CE", c.ce},
              {"CR_cm_s", c.cr_cm_s}};
}

std::vector<double> parse_list(const std::string& s, const char* what, double lo, double hi,
                               const char* unit) {
  const auto num = [](double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", x);
    return std::string(b);
  };
  std::vector<double> v;
  std::size_t at = 0;
  while (at <= s.size()) {
    const auto comma = s.find(',', at);
    const std::string item =
        s.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(x)) {
      throw UsageError(std::string(what) + ": '" + item +
                       "' is not a number (a comma-separated list is expected, e.g. " + num(lo) +
                       "," + num(hi) + ")");
    }
    if (x < lo || x > hi) {
      throw UsageError(std::string(what) + ": " + item + " " + unit +
                       " is outside the set-point "
                       "box [" +
                       num(lo) + ", " + num(hi) + "] " + unit);
    }
    v.push_back(x);
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  return v;
}

}  // namespace

CLI::App* add_sweep_command(CLI::App& app, SweepArgs& a) {
  auto* sweep = app.add_subcommand(
      "sweep",
      "Constant set-points over a grid through the control step: per cell the outcome share, "
      "time, energy, peak forces, R, CE and CR ([reward] of the configuration), the paper's "
      "fixed policy and the best cell that always cuts");
  sweep->add_option("--food", a.food, "Food id (see foods.toml)")->required();
  sweep->add_option("--knife", a.knife, "fruit or serrated (default: the food's right knife)")
      ->check(CLI::IsMember({"fruit", "serrated"}));
  sweep->add_option("--fz", a.fz, "Target forces Fz~ [N], comma-separated (default -30:2.5:-2.5)");
  sweep->add_option("--vs", a.vs, "Sawing speeds Vs~ [cm/s], comma-separated (default 0:0.25:2)");
  sweep->add_option("--seeds", a.seeds, "Food samples per cell")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  sweep->add_flag("--json", a.json, "Print the grid as JSON");
  sweep->add_option("--png", a.png, "Also draw the R heat map (tools/plot_sweep.py, matplotlib)");
  return sweep;
}

int run_sweep_command(const SweepArgs& a, const common::Config& cfg, const sim::FoodLibrary& foods,
                      const sim::Lockstep& ls) {
  const auto& food = foods.get(a.food);
  eval::SweepSpec sp;
  sp.food = a.food;
  sp.knife = a.knife.empty()
                 ? (food.label == "serrated" ? sim::KnifeId::kSerrated : sim::KnifeId::kFruit)
                 : sim::parse_knife(a.knife);
  // The set-points the controller accepts: the box of [learn] (the paper's [-30, 0] N, [0, 2]
  // cm/s).
  const auto box = learn::SetPointBox::from_config(cfg);
  sp.fz_n = a.fz.empty() ? eval::default_sweep_forces()
                         : parse_list(a.fz, "--fz", box.fz_min_n, box.fz_max_n, "N");
  sp.vs_cm_s = a.vs.empty() ? eval::default_sweep_speeds()
                            : parse_list(a.vs, "--vs", 0, box.vs_max_cm_s, "cm/s");
  sp.seeds = a.seeds;
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  const auto res = eval::run_sweep(ls, sp, [&](int done, int total) {
    if (done == total || done % std::max(1, total / 20) == 0) {
      std::fprintf(
          stderr,
          tty ? "\rrobocut-sim sweep %s: %d/%d slices" : "robocut-sim sweep %s: %d/%d slices\n",
          a.food.c_str(), done, total);
      if (tty && done == total) std::fputc('\n', stderr);
    }
  });
  const char* kname = sp.knife == sim::KnifeId::kSerrated ? "serrated" : "fruit";
  json j{{"food", a.food},
         {"knife", kname},
         {"seeds", sp.seeds},
         {"reward",
          {{"k_energy_per_j", cfg.reward.k_energy_per_j},
           {"k_progress_per_m", cfg.reward.k_progress_per_m},
           {"timeout_penalty", cfg.reward.timeout_penalty},
           {"gamma", cfg.reward.gamma}}},
         {"fz_n", sp.fz_n},
         {"vs_cm_s", sp.vs_cm_s}};
  j["cells"] = json::array();
  for (const auto& cl : res.cells) j["cells"].push_back(cell_json(cl));
  j["fixed_policy"] = cell_json(res.fixed_policy);
  j["best"] = res.best >= 0 ? cell_json(res.cells[static_cast<std::size_t>(res.best)]) : json();
  if (!a.png.empty()) {
    const std::string tmp = a.png + ".json";
    common::write_file_atomic(tmp, j.dump());
    const std::string cmd = apps::plot_command("plot_sweep.py", "'" + tmp + "' -o '" + a.png + "'");
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr,
                   "robocut-sim: drawing %s failed (needs python3-matplotlib: apt-get install "
                   "python3-matplotlib, or set ROBOCUT_PYTHON); the grid is in %s\n",
                   a.png.c_str(), tmp.c_str());
      return kExitFailure;
    }
    std::filesystem::remove(tmp);
    j["png"] = a.png;
  }
  if (a.json) {
    std::cout << j.dump(2) << '\n';
  } else {
    std::printf(
        "%s, %s knife, %d seeds per cell: R, mean step reward (cells that did not always cut "
        "in brackets)\n  Fz~ \\ Vs~",
        a.food.c_str(), kname, sp.seeds);
    for (const double v : sp.vs_cm_s) std::printf(" %7.2f", v);
    std::printf("\n");
    for (std::size_t i = 0; i < sp.fz_n.size(); ++i) {
      std::printf("  %8.1f  ", sp.fz_n[i]);
      for (std::size_t k = 0; k < sp.vs_cm_s.size(); ++k) {
        const auto& cl = res.cells[i * sp.vs_cm_s.size() + k];
        std::printf(cl.cuts == cl.runs ? " %7.3f" : " (%5.2f)", cl.reward);
      }
      std::printf("\n");
    }
    const auto& fp = res.fixed_policy;
    std::printf("  fixed policy (%.0f N, %.1f cm/s): R %.3f, CE %.2f, CR %.2f cm/s, %d/%d cut\n",
                fp.fz_n, fp.vs_cm_s, fp.reward, fp.ce, fp.cr_cm_s, fp.cuts, fp.runs);
    if (res.best >= 0) {
      const auto& b = res.cells[static_cast<std::size_t>(res.best)];
      std::printf(
          "  best cell (%.1f N, %.2f cm/s): R %.3f (%+.0f %% over the fixed policy), "
          "CE %.2f, CR %.2f cm/s\n",
          b.fz_n, b.vs_cm_s, b.reward,
          fp.reward != 0 ? (b.reward - fp.reward) / std::abs(fp.reward) * 100 : 0.0, b.ce,
          b.cr_cm_s);
    } else {
      std::printf("  no cell always cut\n");
    }
  }
  return kExitOk;
}

}  // namespace robocut::apps
