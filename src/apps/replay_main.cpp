// robocut-replay: run the control step over a recorded session log on the virtual clock and
// report where its outputs diverge from the recorded ones (docs/operations.md, "Replay").
//
// Exit codes: 0 the replay reproduces the log within the tolerances, 1 it diverges,
// 2 the log or the configuration cannot be read, 64 usage.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>

#include "exit_codes.hpp"
#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/learn/metrics.hpp"
#include "robocut/replay/ft_replay.hpp"
#include "robocut/replay/replay.hpp"

using nlohmann::json;

int main(int argc, char** argv) {
  CLI::App app{"robocut-replay: replay a session log through the control step and compare"};
  app.footer(robocut::apps::kExitCodesHelp);
  std::string log_path, config_path = std::string(ROBOCUT_FIRMWARE_DIR) + "/robocut.toml";
  bool json_out = false;
  robocut::replay::ReplayOptions opt;
  auto* log_opt = app.add_option("log", log_path, "Session log (CSV, format v1 to v4)")
                      ->check(CLI::ExistingFile);
  std::string ft_path, pose_path;
  std::vector<double> rpy;
  bool no_tare = false;
  auto* ft_opt = app.add_option(
      "--ft", ft_path,
      "Instead of a session replay: a recorded force stream (robocut session log, or ROS "
      "rostopic echo -p of WrenchStamped) through the measurement path and the metrics");
  ft_opt->check(CLI::ExistingFile);
  app.add_option("--pose", pose_path,
                 "With --ft: the TCP positions (ROS PoseStamped export, or plain t,x,y,z in s "
                 "and m from the F/T recording's first sample)")
      ->check(CLI::ExistingFile);
  app.add_option("--sensor-rpy", rpy,
                 "With --ft: sensor-to-base rotation of a sensor-frame recording, roll,pitch,yaw "
                 "[deg] (default 180,0,0: sensor z down along the tool)")
      ->delimiter(',')
      ->expected(3);
  app.add_flag("--no-tare", no_tare, "With --ft: do not zero over the first samples");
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
    if (ft_opt->count() == 0 && log_opt->count() == 0)
      throw CLI::RequiredError("a session log or --ft FILE");
    if (ft_opt->count() > 0 && log_opt->count() > 0)
      throw CLI::ValidationError("--ft", "give either a session log or --ft FILE, not both");
  } catch (const CLI::ParseError& e) {
    return robocut::apps::parse_exit(app, e);
  }
  if (!ft_path.empty()) {
    try {
      const auto cfg = robocut::common::load_config(config_path);
      robocut::replay::FtReplayOptions fo;
      if (rpy.size() == 3) std::copy(rpy.begin(), rpy.end(), fo.sensor_rpy_deg);
      fo.tare = !no_tare;
      fo.diameter_m = diameter_cm * 0.01;
      const auto r = robocut::replay::replay_ft(ft_path, pose_path, cfg, fo);
      json j{{"ft",
              {{"path", r.ft_path},
               {"format", r.ft_format},
               {"samples", r.ft_samples},
               {"malformed_rows", r.ft_rejected_rows},
               {"out_of_order", r.ft_out_of_order},
               {"rate_hz", r.ft_rate_hz},
               {"median_dt_ms", r.ft_median_dt_ms},
               {"max_dt_ms", r.ft_max_dt_ms},
               {"gaps", r.ft_gaps},
               {"span_s", r.span_s}}},
             {"pose", r.have_motion ? json{{"path", r.pose_path},
                                           {"format", r.pose_format},
                                           {"points", r.pose_points},
                                           {"malformed_rows", r.pose_rejected_rows},
                                           {"gaps", r.pose_gaps},
                                           {"ticks_without_pose", r.ticks_without_pose}}
                                    : json(nullptr)},
             {"ticks", r.ticks},
             {"control_rate_hz", 1000.0 / cfg.control.period_ms},
             {"filter_hz", r.filter_hz},
             {"peak_fz_n", r.peak_fz_n},
             {"peak_fx_n", r.peak_fx_n},
             {"touches", r.touches},
             {"cuts", json::array()}};
      for (const auto& c : r.cuts) {
        json cj{{"start_s", c.start_s},
                {"end_s", c.end_s},
                {"mean_fz_n", c.mean_fz_n},
                {"peak_fz_n", c.peak_fz_n}};
        if (r.have_motion) {
          const auto& s = c.metrics;
          cj["metrics"] = {{"R", s.reward},        {"return", s.return_sum},
                           {"steps", s.steps},     {"time_s", s.time_s},
                           {"depth_m", s.depth_m}, {"energy_j", s.energy_j},
                           {"CE", s.ce},           {"CR_cm_s", s.cr_cm_s},
                           {"cut", s.cut},         {"outcome", robocut::learn::outcome_name(s)}};
        }
        j["cuts"].push_back(cj);
      }
      if (r.cuts.empty()) {
        j["note"] = "no contact: the push never exceeded control.contact_force_n";
      } else if (!r.have_motion) {
        j["note"] = "no motion: give --pose FILE for the reward and metrics";
      }
      if (json_out) {
        std::cout << j.dump(2) << '\n';
      } else {
        std::printf(
            "%s (%s): %zu samples, %.1f Hz from the stamps (median %.2f ms, max %.2f ms, "
            "%llu gaps > 3x median), %llu malformed rows, %llu out of order\n",
            r.ft_path.c_str(), r.ft_format.c_str(), r.ft_samples, r.ft_rate_hz, r.ft_median_dt_ms,
            r.ft_max_dt_ms, static_cast<unsigned long long>(r.ft_gaps),
            static_cast<unsigned long long>(r.ft_rejected_rows),
            static_cast<unsigned long long>(r.ft_out_of_order));
        if (r.have_motion)
          std::printf(
              "pose %s (%s): %zu points, %llu malformed rows, %llu gaps; %llu ticks "
              "outside it\n",
              r.pose_path.c_str(), r.pose_format.c_str(), r.pose_points,
              static_cast<unsigned long long>(r.pose_rejected_rows),
              static_cast<unsigned long long>(r.pose_gaps),
              static_cast<unsigned long long>(r.ticks_without_pose));
        std::printf(
            "%llu control ticks at %.0f Hz, filter %.1f Hz; peak |Fz| %.2f N, |Fx| %.2f N\n",
            static_cast<unsigned long long>(r.ticks), 1000.0 / cfg.control.period_ms, r.filter_hz,
            r.peak_fz_n, r.peak_fx_n);
        for (std::size_t i = 0; i < r.cuts.size(); ++i) {
          const auto& c = r.cuts[i];
          std::printf("cut %zu: %.2f .. %.2f s, mean Fz %.2f N, peak %.2f N", i + 1, c.start_s,
                      c.end_s, c.mean_fz_n, c.peak_fz_n);
          if (r.have_motion) {
            const auto& s = c.metrics;
            std::printf(
                "; R %.3f (%d steps), %.2f s, %.1f mm, %.3f J, CE %.2f (cm/s)/J, CR %.2f "
                "cm/s",
                s.reward, s.steps, s.time_s, s.depth_m * 1e3, s.energy_j, s.ce, s.cr_cm_s);
          }
          std::printf("\n");
        }
        if (r.touches > 0)
          std::printf("(%llu shorter contacts or contacts without descent: touches, not cuts)\n",
                      static_cast<unsigned long long>(r.touches));
        if (j.contains("note")) std::printf("%s\n", j["note"].get<std::string>().c_str());
      }
      return 0;
    } catch (const std::exception& e) {
      return robocut::apps::report_error("robocut-replay", e);
    }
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
                                 {"outcome", robocut::learn::outcome_name(s)},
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
              "  slice %d  %-5s  R %.3f (return %.2f, %d steps, %d episodes)  %.2f s  %.1f mm  "
              "%.3f J  CE %.2f (cm/s)/J  CR %.2f cm/s\n",
              s.slice + 1, robocut::learn::outcome_name(s), s.reward, s.return_sum, s.steps,
              s.episodes, s.time_s, s.depth_m * 1e3, s.energy_j, s.ce, s.cr_cm_s);
        }
        if (sum.slices > 0) {
          std::printf("  last %d: R %.3f +- %.3f, CE %.2f, CR %.2f +- %.2f cm/s\n", sum.slices,
                      sum.r, sum.r_std, sum.ce, sum.cr, sum.cr_std);
        }
      }
      return slices.empty() ? 1 : 0;
    } catch (const std::exception& e) {
      return robocut::apps::report_error("robocut-replay", e);
    }
  }
  robocut::replay::ReplayReport rep;
  try {
    const auto cfg = robocut::common::load_config(config_path);
    rep = robocut::replay::replay_session(log_path, cfg, opt);
  } catch (const std::exception& e) {
    return robocut::apps::report_error("robocut-replay", e);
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
      json js{{"slice", s.index}};  // 0-based, as the log and the other tools' JSON
      if (s.have_recorded) {
        js["recorded_outcome"] = robocut::learn::outcome_name(s.recorded);
        js["recorded_time_s"] = s.recorded.time_s;
        js["recorded_reward"] = s.recorded.reward;
        js["recorded_energy_j"] = s.recorded.energy_j;
      }
      if (s.have_replayed) {
        js["replayed_outcome"] = robocut::learn::outcome_name(s.replayed);
        js["replayed_time_s"] = s.replayed.time_s;
        js["replayed_reward"] = s.replayed.reward;
        js["replayed_energy_j"] = s.replayed.energy_j;
        if (s.sequencer.cut) js["replayed_time_to_board_s"] = s.sequencer.time_s;
        js["replayed_peak_fz_n"] = s.sequencer.peak_fz_n;
      }
      j["slices"].push_back(js);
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
    // Like with like: outcome, cutting time (contact to the end of the cutting phase, the press
    // on the board included), R and energy as docs/metrics.md defines them, replayed and
    // recorded; then the replayed sequencer's time to the board and peak force.
    for (const auto& s : rep.slices) {
      std::printf("  slice %d   ", s.index + 1);
      if (s.have_replayed) {
        std::printf("%s, %.2f s, R %.3f, %.3f J", robocut::learn::outcome_name(s.replayed),
                    s.replayed.time_s, s.replayed.reward, s.replayed.energy_j);
      } else {
        std::printf("not replayed");
      }
      if (s.have_recorded) {
        std::printf(" (recorded: %s, %.2f s, R %.3f, %.3f J)",
                    robocut::learn::outcome_name(s.recorded), s.recorded.time_s, s.recorded.reward,
                    s.recorded.energy_j);
      } else {
        std::printf(" (not in the log)");
      }
      if (s.have_replayed && s.sequencer.cut)
        std::printf("; to the board %.2f s", s.sequencer.time_s);
      if (s.have_replayed && s.sequencer.time_s > 0)
        std::printf(", peak |Fz| %.1f N", s.sequencer.peak_fz_n);
      std::printf("\n");
    }
    std::printf("  phases    %llu rows differ\n",
                static_cast<unsigned long long>(rep.phase_mismatches));
    std::printf("  commands  %llu rows beyond %.1e m/s (max difference %.2e m/s)\n",
                static_cast<unsigned long long>(rep.command_mismatches), opt.command_tolerance_mps,
                rep.max_cmd_diff_mps);
    std::printf("  set-points %llu rows differ\n",
                static_cast<unsigned long long>(rep.target_mismatches));
    std::printf("  outcomes  %llu slices differ\n",
                static_cast<unsigned long long>(rep.outcome_mismatches));
    for (const auto& d : rep.divergences) {
      if (d.row == 0) {
        std::printf("  %s\n", d.what.c_str());
      } else {
        std::printf("  row %llu (t = %.3f s): %s\n", static_cast<unsigned long long>(d.row), d.t_s,
                    d.what.c_str());
      }
    }
    std::printf("%s\n", rep.diverged() ? "DIVERGED" : "reproduced");
  }
  return rep.diverged() ? 1 : 0;
}
