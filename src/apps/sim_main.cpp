// robocut-sim: the simulated cell. Lockstep experiments through the one control step (cut,
// table, session, min-force) and the cell behind the real device protocols (serve).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <unistd.h>
#include <array>
#include <atomic>
#include <cmath>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include "exit_codes.hpp"
#include "plot_script.hpp"
#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/common/knife.hpp"
#include "robocut/common/version.hpp"
#include "robocut/eval/sweep.hpp"
#include "robocut/knife/classifier.hpp"
#include "robocut/knife/selection.hpp"
#include "robocut/rt/latest_slot.hpp"
#include "robocut/rt/periodic_timer.hpp"
#include "robocut/sim/cell_knife_motion.hpp"
#include "robocut/sim/dashboard_server.hpp"
#include "robocut/sim/experiments.hpp"
#include "robocut/sim/lockstep.hpp"
#include "robocut/sim/lockstep_cell.hpp"
#include "robocut/sim/netft_server.hpp"
#include "robocut/sim/rtde_server.hpp"
#include "robocut/sim/served_cell.hpp"
#include "robocut/sim/sim_robot.hpp"
#include "sim_fit.hpp"
#include "sim_sweep.hpp"

using namespace robocut;
using nlohmann::json;

using apps::kExitFailure;
using apps::kExitOk;

namespace {

struct Common {
  std::string config;
  std::string foods;
  std::string knives;
};

std::string policy_text(double fz, double vs) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "fixed Fz~=%.1f N Vs~=%.2f cm/s", fz, vs);
  return buf;
}

json metrics_json(const learn::SliceMetrics& m) {
  return json{
      {"R", m.reward},      {"return", m.return_sum}, {"discounted_return", m.discounted_return},
      {"steps", m.steps},   {"episodes", m.episodes}, {"energy_j", m.energy_j},
      {"time_s", m.time_s}, {"depth_m", m.depth_m},   {"mean_vz_cm_s", m.mean_vz_cm_s},
      {"CE", m.ce},         {"CR_cm_s", m.cr_cm_s}};
}

json result_json(const sim::SliceResult& r) {
  return json{{"outcome", r.cut ? "cut" : (r.fault != common::Fault::kNone ? "fault" : "stuck")},
              {"time_s", r.time_s},
              // One energy everywhere: the metric's, sum over steps of |E^x| + |E^z|
              // (docs/metrics.md); E^x and E^z over the slice beside it.
              {"energy_j", r.metrics.energy_j},
              {"work_x_j", r.work_x_j},
              {"work_z_j", r.work_z_j},
              {"peak_fz_n", r.peak_fz_n},
              {"peak_fx_n", r.peak_fx_n},
              {"crack_m", r.crack_m},
              {"fault", common::fault_name(r.fault)},
              {"height_m", r.height_m},
              {"control_ticks", r.control_ticks},
              {"metrics", metrics_json(r.metrics)}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"robocut-sim: simulated UR5e, F/T sensor and food (lockstep experiments)"};
  app.footer(apps::kExitCodesHelp);
  app.require_subcommand(1);
  Common c;
  c.config = sim::firmware_path("robocut.toml");
  c.foods = sim::firmware_path("foods.toml");
  c.knives = sim::firmware_path("knives.toml");
  app.add_option("--config", c.config, "robocut.toml (control gains and limits)")
      ->capture_default_str();
  app.add_option("--foods", c.foods, "Food library")->capture_default_str();
  app.add_option("--knives", c.knives, "Knife library")->capture_default_str();
  app.set_version_flag("--version", std::string("robocut-sim ") + version_string());

  // cut
  auto* cut = app.add_subcommand("cut", "Cut one slice in lockstep with a fixed policy");
  sim::SliceSpec spec;
  std::string knife = "fruit";
  std::string log_path;
  bool json_out = false, nominal = false;
  cut->add_option("--food", spec.food, "Food id (see foods.toml)")->required();
  cut->add_option("--knife", knife, "fruit or serrated")
      ->check(CLI::IsMember({"fruit", "serrated"}))
      ->capture_default_str();
  cut->add_option("--fz", spec.fz_n, "Target force Fz~ [N], in [-30, 0]")
      ->check(CLI::Range(-30.0, 0.0))
      ->capture_default_str();
  cut->add_option("--vs", spec.vs_cm_s, "Sawing speed Vs~ [cm/s], in [0, 2]")
      ->check(CLI::Range(0.0, 2.0))
      ->capture_default_str();
  cut->add_option("--seed", spec.seed, "Seed of the food sample and the sensor noise")
      ->capture_default_str();
  cut->add_flag("--nominal", nominal, "Use the library's nominal food (no per-sample variation)");
  cut->add_option("--timeout", spec.timeout_s, "Slice time-out [s]")->capture_default_str();
  cut->add_option("--log", log_path, "Write the session log (CSV) here");
  cut->add_flag("--json", json_out, "Print the result as JSON");

  // table
  auto* table = app.add_subcommand("table", "Outcome of every food x knife x paper policy");
  std::uint64_t table_seed = 1;
  bool table_json = false;
  table->add_option("--seed", table_seed, "Seed (sensor noise and heterogeneity)")
      ->capture_default_str();
  table->add_flag("--json", table_json, "Print as JSON");

  // serve
  auto* serve =
      app.add_subcommand("serve",
                         "Run the simulated cell in real time behind the device protocols: "
                         "RTDE (robot) and Net F/T (sensor); the dashboard server follows");
  std::string s_food = "cucumber", s_knife = "fruit";
  int s_netft_port = 49152;
  double s_rate = 1000, s_seconds = 0;
  robocut::sim::NetFtServerOptions so;
  serve->add_option("--food", s_food, "Food in the vise")->capture_default_str();
  serve->add_option("--knife", s_knife, "Knife pointing down at start (fruit, serrated)")
      ->check(CLI::IsMember({"fruit", "serrated"}))
      ->capture_default_str();
  serve->add_option("--netft-port", s_netft_port, "Net F/T RDT UDP port (0 = kernel-assigned)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  int s_netft_http_port = 0;
  serve
      ->add_option("--netft-http-port", s_netft_http_port,
                   "The sensor's web server (netftapi2.xml) on this TCP port (0 = "
                   "kernel-assigned, -1 = none)")
      ->check(CLI::Range(-1, 65535))
      ->capture_default_str();
  serve->add_option("--netft-rate", s_rate, "RDT rate [Hz]")
      ->check(CLI::Range(1.0, 7000.0))
      ->capture_default_str();
  serve->add_option("--netft-loss", so.loss_probability, "Fault: random datagram loss probability")
      ->check(CLI::Range(0.0, 1.0));
  serve->add_option("--netft-drop-every", so.drop_every, "Fault: drop every Nth datagram");
  serve->add_option("--netft-burst", so.burst_length,
                    "Fault: burst length (with --netft-burst-every)");
  serve->add_option("--netft-burst-every", so.burst_every, "Fault: a burst every N datagrams");
  serve->add_option("--netft-delay-ms", so.delay_ms, "Fault: delay every datagram");
  serve->add_flag("--netft-stuck", so.stuck, "Fault: frozen values and device counter");
  serve->add_flag("--netft-saturate", so.saturate, "Fault: saturation status");
  serve->add_option("--netft-silence-after", so.silence_after_s,
                    "Fault: stop sending N s after the start");
  serve->add_option("--seconds", s_seconds, "Exit after N s (0 = until SIGINT/SIGTERM)");
  std::string s_write_config;
  serve->add_option("--write-config", s_write_config,
                    "Write a robocut.toml for robocutd (live mode) that reaches this cell: the "
                    "--config file with the ports, the cell geometry and absolute paths");
  int s_rtde_port = 30004, s_dash_port = 29999, s_primary_port = 30001;
  serve->add_option("--dashboard-port", s_dash_port, "Dashboard port (0 = kernel-assigned)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  serve
      ->add_option("--primary-port", s_primary_port, "Primary interface port (0 = kernel-assigned)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  double s_pstop_at = -1, s_drop_at = -1, s_skip_at = -1;
  int s_skip_n = 0;
  serve->add_option("--rtde-port", s_rtde_port, "RTDE port (0 = kernel-assigned)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  serve->add_option("--protective-stop-at", s_pstop_at,
                    "Fault: protective stop at controller time S");
  serve->add_option("--drop-rtde-at", s_drop_at,
                    "Fault: drop every RTDE connection at controller time S");
  serve->add_option("--skip-cycles-at", s_skip_at,
                    "Fault: skip output cycles from controller time S ...");
  serve->add_option("--skip-cycles", s_skip_n, "... this many 2 ms cycles");
  std::uint64_t s_seed = 1;
  int s_rt_priority = 70;
  bool s_control_stdin = false;
  std::vector<double> s_mount{0, 0, 0};
  serve
      ->add_option("--sensor-mount-rpy", s_mount,
                   "The simulated sensor's adapter: roll pitch yaw [deg] about the flange (its "
                   "readings are in its own axes; robocutd needs sensor.mount_rpy_deg to match)")
      ->expected(3);
  serve->add_option("--seed", s_seed, "Seed of the food sample and the sensor noise")
      ->capture_default_str();
  serve
      ->add_option("--rt-priority", s_rt_priority,
                   "SCHED_FIFO priority of the controller and sensor threads (0: SCHED_OTHER)")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  serve->add_flag("--control-stdin", s_control_stdin,
                  "Take control requests as JSON lines on stdin (fault, load_food, describe), "
                  "reply on stdout, and exit when stdin ends (robocutd --sim runs it so)");

  // session
  auto* session =
      app.add_subcommand("session",
                         "A full session in lockstep: home, trial cuts, knife selection "
                         "by the SVM, knife switch, slices with the paper's fixed policy");
  std::string ss_food = "cucumber", ss_model = sim::firmware_path("models/knife_default.model"),
              ss_log;
  int ss_slices = 3;
  std::uint64_t ss_seed = 7;
  bool ss_json = false;
  session->add_option("--food", ss_food, "Food in the vise")->capture_default_str();
  session->add_option("--slices", ss_slices, "Slices to cut")
      ->check(CLI::Range(1, 50))
      ->capture_default_str();
  session->add_option("--model", ss_model, "Knife classifier model")->capture_default_str();
  session->add_option("--seed", ss_seed, "Seed of the food sample")->capture_default_str();
  session->add_option("--log", ss_log, "Write the session log (CSV) here");
  session->add_flag("--json", ss_json, "Print the result as JSON");

  // gravity
  auto* grav = app.add_subcommand(
      "gravity",
      "Write the simulated sensor's true load model (mass, centre of mass, bias at start-up) as "
      "a sensor.gravity_file: what a perfect robocut-ft-calib run would find on this cell");
  std::uint64_t g_seed = 1;
  std::string g_out;
  std::vector<double> g_mount{0, 0, 0};
  grav->add_option("--seed", g_seed, "Seed of the cell (as robocut-sim serve --seed)")
      ->capture_default_str();
  grav->add_option("--sensor-mount-rpy", g_mount, "The sensor's adapter: roll pitch yaw [deg]")
      ->expected(3);
  grav->add_option("-o,--output", g_out, "File to write")->required();

  // sweep (sim_sweep.cpp)
  apps::SweepArgs sweep_args;
  auto* sweep = apps::add_sweep_command(app, sweep_args);

  // min-force
  auto* minf = app.add_subcommand("min-force",
                                  "Smallest |Fz~| that cuts within 10 s, at Vs~ = 0 and 2 cm/s");
  bool minf_json = false;
  minf->add_flag("--json", minf_json, "Print as JSON");

  // fit (sim_fit.cpp)
  apps::FitArgs fit_args;
  auto* fitc = apps::add_fit_command(app, fit_args);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return apps::parse_exit(app, e);
  }

  try {
    const auto cfg = common::load_config(c.config);
    const auto foods = sim::FoodLibrary::load(c.foods);
    const auto knives = sim::KnifeLibrary::load(c.knives);
    sim::Lockstep ls(foods, knives, cfg);

    if (*fitc) return apps::run_fit(fit_args, cfg, foods, knives);

    if (*cut) {
      (void)foods.get(spec.food);  // unknown food: a clear error before anything runs
      spec.knife = sim::parse_knife(knife);
      spec.randomise = !nominal;
      std::unique_ptr<log::SessionLogWriter> writer;
      if (!log_path.empty()) {
        log::Metadata m{{"food", spec.food},
                        {"knife", knife},
                        {"policy", policy_text(spec.fz_n, spec.vs_cm_s)},
                        {"seed", std::to_string(spec.seed)},
                        {"source", "robocut-sim cut (lockstep)"}};
        log::add_standard_metadata(m, cfg);
        writer = std::make_unique<log::SessionLogWriter>(log_path, m);
      }
      sim::SliceOptions opt;
      opt.log = writer.get();
      const auto r = ls.run_slice(spec, opt);
      if (writer) writer->close();
      if (!r.log_error.empty()) {
        std::fprintf(stderr, "robocut-sim: the session log is incomplete: %s\n",
                     r.log_error.c_str());
        return kExitFailure;
      }
      if (json_out) {
        json j = result_json(r);
        j["food"] = spec.food;
        j["knife"] = knife;
        j["fz_n"] = spec.fz_n;
        j["vs_cm_s"] = spec.vs_cm_s;
        j["seed"] = spec.seed;
        if (!log_path.empty()) j["log"] = log_path;
        std::cout << j.dump(2) << '\n';
      } else {
        std::printf("%s with the %s knife at Fz~ = %.1f N, Vs~ = %.2f cm/s (seed %llu):\n",
                    spec.food.c_str(), knife.c_str(), spec.fz_n, spec.vs_cm_s,
                    static_cast<unsigned long long>(spec.seed));
        std::printf("  outcome   %s\n", r.cut ? "cut" : "stuck");
        std::printf("  time      %.2f s%s\n", r.time_s, r.cut ? "" : " (time-out)");
        std::printf(
            "  energy    %.3f J (sum over steps of |Ex| + |Ez|; work Ex %.3f J, Ez %.3f J)\n",
            r.metrics.energy_j, r.work_x_j, r.work_z_j);
        std::printf("  peak |Fz| %.1f N, peak |Fx| %.1f N\n", r.peak_fz_n, r.peak_fx_n);
        std::printf("  crack     %.1f of %.1f mm\n", r.crack_m * 1e3, r.height_m * 1e3);
        std::printf(
            "  R %.3f per step (return %.2f over %d steps; discounted per episode %.3f), CE %.2f "
            "(cm/s)/J, CR %.2f cm/s\n",
            r.metrics.reward, r.metrics.return_sum, r.metrics.steps, r.metrics.discounted_return,
            r.metrics.ce, r.metrics.cr_cm_s);
        if (!log_path.empty()) std::printf("  log       %s\n", log_path.c_str());
      }
      return kExitOk;
    }

    if (*table) {
      const auto rows = sim::outcome_table(ls, foods, table_seed);
      if (table_json) {
        json j = json::array();
        for (const auto& r : rows) {
          json o = result_json(r.result);
          o["food"] = r.food;
          o["label"] = r.label;
          o["knife"] = sim::knife_name(r.knife);
          o["policy"] = r.policy;
          j.push_back(o);
        }
        std::cout << j.dump(2) << '\n';
      } else {
        std::printf("Outcome (time to cut [s] or STUCK) per food, knife and paper policy\n");
        std::printf("chop = (-30 N, 0 cm/s), saw = (-30 N, 2 cm/s), label = (-15 N, 1 cm/s)\n\n");
        std::printf(
            "| food | label | fruit chop | fruit saw | fruit label | serrated chop | "
            "serrated saw | serrated label |\n|---|---|---|---|---|---|---|---|\n");
        for (std::size_t i = 0; i < rows.size(); i += 6) {
          std::printf("| %s | %s |", rows[i].food.c_str(), rows[i].label.c_str());
          for (std::size_t k = 0; k < 6; ++k) {
            const auto& r = rows[i + k].result;
            if (r.cut) {
              std::printf(" %.1f |", r.time_s);
            } else {
              std::printf(" STUCK |");
            }
          }
          std::printf("\n");
        }
      }
      return kExitOk;
    }

    if (*serve) {
      static std::atomic<bool> stop{false};
      std::signal(SIGINT, [](int) { stop = true; });
      std::signal(SIGTERM, [](int) { stop = true; });
      sim::ServedCellOptions o;
      o.food = s_food;
      o.seed = s_seed;
      o.knife = sim::parse_knife(s_knife);
      o.rtde_port = s_rtde_port;
      o.dashboard_port = s_dash_port;
      o.primary_port = s_primary_port;
      o.netft_port = s_netft_port;
      o.netft_http_port = s_netft_http_port;
      o.netft = so;
      o.netft.rate_hz = s_rate;
      o.rt_priority = s_rt_priority;
      o.sensor_mount_rpy_deg = {s_mount[0], s_mount[1], s_mount[2]};
      // The RTDE server's 500 Hz cycle drives the plant; the Net F/T server samples it.
      sim::ServedCell cell(foods, knives, o);
      if (s_pstop_at >= 0) cell.robot().protective_stop_at(s_pstop_at);
      cell.start();
      if (const auto w = cell.realtime_warning(); !w.empty())
        std::fprintf(stderr, "robocut-sim: warning: %s\n", w.c_str());
      if (!s_write_config.empty()) {
        // The configuration robocutd needs for this cell, from the --config file.
        common::write_file_atomic(s_write_config,
                                  "# robocut.toml for robocut-sim serve (" + s_food +
                                      "), written by robocut-sim serve --write-config\n" +
                                      common::to_toml(cell.live_config(cfg)));
      }
      // Ports and geometry as one JSON line, so a test or the daemon finds kernel-assigned ports.
      json hello = cell.describe();
      hello["config"] = s_write_config;
      std::printf("%s\n", hello.dump().c_str());
      std::fflush(stdout);
      // The control channel: one JSON request per line on stdin, one reply per line on stdout;
      // end of input (the parent went away) ends the cell.
      std::thread control;
      if (s_control_stdin) {
        control = std::thread([&cell] {
          std::string line;
          while (!stop.load() && std::getline(std::cin, line)) {
            if (line.empty()) continue;
            json reply;
            try {
              reply = cell.control(json::parse(line));
            } catch (const json::exception& e) {
              reply = {{"ok", false}, {"error", std::string("not JSON: ") + e.what()}};
            }
            std::printf("%s\n", reply.dump(-1, ' ', false, json::error_handler_t::replace).c_str());
            std::fflush(stdout);
          }
          stop = true;
        });
      }
      common::MonotonicClock clock;
      rt::PeriodicTimer timer(clock, 10 * common::kNsPerMs);
      timer.start();
      const common::TimeNs t_end =
          s_seconds > 0 ? clock.now_ns() + static_cast<common::TimeNs>(s_seconds * 1e9) : 0;
      bool dropped = false, skipped = false;
      while (!stop.load() && (t_end == 0 || clock.now_ns() < t_end)) {
        const double t = cell.robot().time_s();
        if (!dropped && s_drop_at >= 0 && t >= s_drop_at) {
          cell.rtde().drop_connections();
          dropped = true;
        }
        if (!skipped && s_skip_at >= 0 && t >= s_skip_at) {
          cell.rtde().skip_cycles(s_skip_n);
          skipped = true;
        }
        timer.rt_wait_next();
      }
      stop = true;
      cell.stop();
      // The control thread blocks in getline until its input ends; it holds only the cell,
      // which outlives it only if we wait, so detach it after the cell is stopped and exit.
      if (control.joinable()) control.detach();
      const auto st = cell.netft().stats();
      const auto rs = cell.rtde().stats();
      std::fprintf(stderr,
                   "robocut-sim: %llu RTDE cycles, %llu data packages sent, %llu input packages; "
                   "%llu Net F/T records in %llu datagrams (%llu dropped by fault knobs)\n",
                   static_cast<unsigned long long>(rs.cycles),
                   static_cast<unsigned long long>(rs.data_packages_sent),
                   static_cast<unsigned long long>(rs.inputs_received),
                   static_cast<unsigned long long>(st.records_sent),
                   static_cast<unsigned long long>(st.datagrams_sent),
                   static_cast<unsigned long long>(st.dropped));
      std::fflush(stderr);
      std::_Exit(kExitOk);  // the detached control thread may still be in getline
    }

    if (*session) {
      const auto model = knife::KnifeModel::load(ss_model);
      (void)foods.get(ss_food);
      sim::LockstepCell cell(foods, knives, cfg, ss_food, ss_seed, sim::KnifeId::kFruit);
      std::unique_ptr<log::SessionLogWriter> writer;
      if (!ss_log.empty()) {
        log::Metadata m{{"food", ss_food},
                        {"knife", "selected by the SVM"},
                        {"policy", "paper fixed policy"},
                        {"seed", std::to_string(ss_seed)},
                        {"source", "robocut-sim session (lockstep)"}};
        log::add_standard_metadata(m, cfg);
        writer = std::make_unique<log::SessionLogWriter>(ss_log, m);
      }
      // The same steps as robocutd: home, knife selection (knife::select_knife), the slices.
      sim::CellKnifeMotion motion(cell, writer.get());
      if (!cell.sequencer().request_home()) throw Error("home refused");
      motion.run(30);
      const auto sel = knife::select_knife(motion, model);
      const bool serrated = sel.knife == common::Knife::kSerrated;
      const auto fp = common::paper_fixed_policy(sel.knife);
      control::SetPointSource src;
      src.fixed = {fp.fz_n, fp.vs_cm_s * 0.01};
      std::vector<control::SliceStats> slices;
      std::vector<learn::SliceMetrics> measured;  // the paper's metrics of each, as robocutd's
      learn::SliceMeter meter(learn::RewardParams::from_config(cfg));
      if (!cell.sequencer().request_cut(ss_slices, src)) throw Error("cut refused");
      const double t_end = cell.time_s() + ss_slices * 30.0;
      bool started = false;
      while (cell.time_s() < t_end) {
        const auto& o = cell.rt_tick();
        const auto row = sim::log_record(o, cell.time_s());
        if (writer) writer->write(row);
        if (meter.rt_add(row)) measured.push_back(meter.last());
        if (o.seq.slice_finished) slices.push_back(cell.sequencer().last_slice());
        if (o.seq.phase == common::Phase::kFault)
          throw Error("fault during the session: " + std::string(common::fault_name(o.seq.fault)));
        if (o.seq.phase != common::Phase::kIdle && o.seq.phase != common::Phase::kDone)
          started = true;
        if (started && o.seq.phase == common::Phase::kDone) break;
      }
      if (writer) writer->close();
      const std::string label = foods.get(ss_food).label;
      const auto& x = sel.features;
      if (ss_json) {
        json j{{"food", ss_food},
               {"features", x},
               {"decision", sel.prediction.decision},
               {"knife", serrated ? "serrated" : "fruit"},
               {"switched", sel.switched},
               {"library_label", label},
               {"slices", json::array()}};
        for (std::size_t i = 0; i < slices.size(); ++i) {
          const auto& sl = slices[i];
          json js{{"outcome", sl.cut ? "cut" : "stuck"},
                  {"time_s", sl.time_s},
                  {"peak_fz_n", sl.peak_fz_n},
                  {"peak_fx_n", sl.peak_fx_n}};
          if (i < measured.size()) {
            js["energy_j"] = measured[i].energy_j;
            js["episodes"] = measured[i].episodes;  // the learner's, as robocutd's
            js["metrics"] = metrics_json(measured[i]);
          }
          j["slices"].push_back(js);
        }
        if (!ss_log.empty()) j["log"] = ss_log;
        std::cout << j.dump(2) << '\n';
      } else {
        std::string feats;
        for (double v : x) feats += (feats.empty() ? "" : ", ") + std::to_string(v).substr(0, 6);
        std::printf(
            "%s: trial cuts -> features [%s] -> SVM decision %+.2f -> %s knife (library: %s)\n",
            ss_food.c_str(), feats.c_str(), sel.prediction.decision,
            serrated ? "serrated" : "fruit", label.c_str());
        std::printf("  policy: %s\n",
                    serrated ? "saw, Fz~ = -30 N, Vs~ = 2 cm/s" : "chop, Fz~ = -30 N, Vs~ = 0");
        std::printf(
            "  | slice | outcome | time [s] | energy [J] | R | CE [(cm/s)/J] | CR [cm/s] | "
            "peak |Fz| [N] | peak |Fx| [N] | episodes |\n"
            "  |---|---|---|---|---|---|---|---|---|---|\n");
        for (std::size_t i = 0; i < slices.size(); ++i) {
          const auto& sl = slices[i];
          const learn::SliceMetrics m = i < measured.size() ? measured[i] : learn::SliceMetrics{};
          std::printf("  | %zu | %s | %.2f | %.3f | %.3f | %.2f | %.2f | %.1f | %.1f | %d |\n",
                      i + 1, sl.cut ? "cut" : "stuck", sl.time_s, m.energy_j, m.reward, m.ce,
                      m.cr_cm_s, sl.peak_fz_n, sl.peak_fx_n, m.episodes);
        }
        if (!ss_log.empty()) std::printf("  log: %s\n", ss_log.c_str());
      }
      return kExitOk;
    }

    if (*grav) {
      sim::PlantConfig pc;
      pc.sensor.mount_rpy_deg = {g_mount[0], g_mount[1], g_mount[2]};
      const sim::Plant plant(foods, knives, pc, g_seed);
      common::write_file_atomic(g_out, plant.sensor().true_gravity_model().to_toml(0.0, 0.0, 0));
      std::printf("%s\n", g_out.c_str());
      return kExitOk;
    }

    if (*sweep) return apps::run_sweep_command(sweep_args, cfg, foods, ls);

    if (*minf) {
      json j = json::array();
      if (!minf_json) {
        std::printf(
            "Smallest |Fz~| [N] that cuts within 10 s (0 = none up to 30 N)\n\n"
            "| food | knife | Vs~ = 0 | Vs~ = 2 cm/s |\n|---|---|---|---|\n");
      }
      for (const auto& id : foods.ids()) {
        const auto k = sim::parse_knife(foods.get(id).label);
        const int f0 = sim::min_cutting_force(ls, id, k, 0.0, 1);
        const int f2 = sim::min_cutting_force(ls, id, k, 2.0, 1);
        if (minf_json) {
          j.push_back({{"food", id}, {"knife", sim::knife_name(k)}, {"vs0_n", f0}, {"vs2_n", f2}});
        } else {
          auto cell = [](int f) { return f == 0 ? std::string(">30") : std::to_string(f); };
          std::printf("| %s | %s | %s | %s |\n", id.c_str(), sim::knife_name(k), cell(f0).c_str(),
                      cell(f2).c_str());
        }
      }
      if (minf_json) std::cout << j.dump(2) << '\n';
      return kExitOk;
    }
  } catch (const std::exception& e) {
    return apps::report_error("robocut-sim", e);
  }
  return kExitOk;
}
