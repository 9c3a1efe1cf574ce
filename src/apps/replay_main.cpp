// robocut-replay: run the control step over a recorded session log on the virtual clock and
// report where its outputs diverge from the recorded ones (docs/operations.md, "Replay").
//
// Exit codes: 0 the replay reproduces the log within the tolerances, 1 it diverges,
// 2 the log or the configuration cannot be read, 64 usage.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/learn/metrics.hpp"
#include "robocut/replay/replay.hpp"

using nlohmann::json;

int main(int argc, char** argv) {
  CLI::App app{"robocut-replay: replay a session log through the control step and compare"};
  std::string log_path, config_path = std::string(ROBOCUT_FIRMWARE_DIR) + "/robocut.toml";
  bool json_out = false;
  robocut::replay::ReplayOptions opt;
  app.add_option("log", log_path, "Session log (CSV, format v1 to v3)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("-c,--config", config_path,
                 "Configuration whose controller, safety and cell settings replay the log")
      ->capture_default_str();
  app.add_option("--tolerance", opt.command_tolerance_mps,
                 "Command velocity difference that counts as a divergence [m/s]")
      ->capture_default_str();
  app.add_flag("--json", json_out, "Print the report as JSON");
  bool metrics = false;
  double diameter_cm = 0;
  app.add_flag("--metrics", metrics,
               "Instead of replaying: the reward and metrics of every slice in the log and over "
               "its last 3 (R, CE, CR; [reward] of the configuration; docs/metrics.md)");
  app.add_option("--diameter-cm", diameter_cm,
                 "With --metrics: the food's size across the cut for CR (default: the measured "
                 "descent of each slice)")
      ->check(CLI::Range(0.0, 100.0));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 64;
  }
  if (metrics) {
    try {
      const auto cfg = robocut::common::load_config(config_path);
      const auto p = robocut::learn::RewardParams::from_config(cfg);
      const auto slices = robocut::learn::metrics_from_log(log_path, p, diameter_cm * 0.01);
      const auto sum = robocut::learn::summarise(slices, 3);
      if (json_out) {
        json j{{"log", log_path},
               {"reward",
                {{"k_energy_per_j", p.k_energy_per_j},
                 {"k_progress_per_m", p.k_progress_per_m},
                 {"timeout_penalty", p.timeout_penalty},
                 {"gamma", p.gamma},
                 {"ticks_per_step", p.ticks_per_step}}},
               {"slices", json::array()},
               {"last3",
                {{"slices", sum.slices},
                 {"R", sum.r},
                 {"R_std", sum.r_std},
                 {"CE", sum.ce},
                 {"CR_cm_s", sum.cr},
                 {"CR_std", sum.cr_std},
                 {"discounted_return", sum.discounted_return}}}};
        for (const auto& s : slices) {
          j["slices"].push_back({{"slice", s.slice},
                                 {"outcome", s.faulted ? "fault" : (s.cut ? "cut" : "stuck")},
                                 {"R", s.reward},
                                 {"return", s.return_sum},
                                 {"discounted_return", s.discounted_return},
                                 {"steps", s.steps},
                                 {"episodes", s.episodes},
                                 {"time_s", s.time_s},
                                 {"depth_m", s.depth_m},
                                 {"energy_j", s.energy_j},
                                 {"CE", s.ce},
                                 {"CR_cm_s", s.cr_cm_s}});
        }
        std::cout << j.dump(2) << '\n';
      } else {
        std::printf("%s: %zu slices\n", log_path.c_str(), slices.size());
        for (const auto& s : slices) {
          std::printf(
              "  slice %d  %s  R %.3f (return %.2f, %d steps, %d episodes)  %.2f s  %.1f mm  "
              "%.3f J  CE %.2f (cm/s)/J  CR %.2f cm/s\n",
              s.slice + 1, s.faulted ? "fault" : (s.cut ? "cut  " : "stuck"), s.reward,
              s.return_sum, s.steps, s.episodes, s.time_s, s.depth_m * 1e3, s.energy_j, s.ce,
              s.cr_cm_s);
        }
        if (sum.slices > 0) {
          std::printf("  last %d: R %.3f +- %.3f, CE %.2f, CR %.2f +- %.2f cm/s\n", sum.slices,
                      sum.r, sum.r_std, sum.ce, sum.cr, sum.cr_std);
        }
      }
      return slices.empty() ? 1 : 0;
    } catch (const robocut::Error& e) {
      std::fprintf(stderr, "robocut-replay: %s\n", e.what());
      return 2;
    }
  }
  robocut::replay::ReplayReport rep;
  try {
    const auto cfg = robocut::common::load_config(config_path);
    rep = robocut::replay::replay_session(log_path, cfg, opt);
  } catch (const robocut::Error& e) {
    std::fprintf(stderr, "robocut-replay: %s\n", e.what());
    return 2;
  }
  if (json_out) {
    json j{{"log", rep.path},
           {"rows", rep.rows},
           {"diverged", rep.diverged()},
           {"phase_mismatches", rep.phase_mismatches},
           {"command_mismatches", rep.command_mismatches},
           {"target_mismatches", rep.target_mismatches},
           {"max_command_diff_mps", rep.max_cmd_diff_mps},
           {"max_target_diff", rep.max_target_diff_n},
           {"requests", rep.requests},
           {"injected_faults", rep.injected_faults},
           {"slices", json::array()},
           {"divergences", json::array()}};
    for (const auto& s : rep.slices) {
      j["slices"].push_back({{"slice", s.index},
                             {"recorded_time_s", s.recorded_time_s},
                             {"replayed_time_s", s.replayed.time_s},
                             {"replayed_outcome", s.replayed.cut ? "cut" : "stuck"},
                             {"replayed_energy_j", s.replayed.energy_j},
                             {"replayed_peak_fz_n", s.replayed.peak_fz_n}});
    }
    for (const auto& d : rep.divergences)
      j["divergences"].push_back({{"row", d.row}, {"t_s", d.t_s}, {"what", d.what}});
    std::cout << j.dump(2) << '\n';
  } else {
    std::printf("%s: %llu rows replayed\n", rep.path.c_str(),
                static_cast<unsigned long long>(rep.rows));
    for (const auto& r : rep.requests) std::printf("  request   %s\n", r.c_str());
    for (const auto& f : rep.injected_faults)
      std::printf("  injected  %s (its inputs are not in the log)\n", f.c_str());
    for (const auto& s : rep.slices)
      std::printf("  slice %d   %s, replayed %.2f s (recorded %.2f s), %.3f J, peak |Fz| %.1f N\n",
                  s.index + 1, s.replayed.cut ? "cut" : "stuck", s.replayed.time_s,
                  s.recorded_time_s, s.replayed.energy_j, s.replayed.peak_fz_n);
    std::printf("  phases    %llu rows differ\n",
                static_cast<unsigned long long>(rep.phase_mismatches));
    std::printf("  commands  %llu rows beyond %.1e m/s (max difference %.2e m/s)\n",
                static_cast<unsigned long long>(rep.command_mismatches), opt.command_tolerance_mps,
                rep.max_cmd_diff_mps);
    std::printf("  set-points %llu rows differ\n",
                static_cast<unsigned long long>(rep.target_mismatches));
    for (const auto& d : rep.divergences)
      std::printf("  row %llu (t = %.3f s): %s\n", static_cast<unsigned long long>(d.row), d.t_s,
                  d.what.c_str());
    std::printf("%s\n", rep.diverged() ? "DIVERGED" : "reproduced");
  }
  return rep.diverged() ? 1 : 0;
}
