#include "robocut/common/config.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/stat.h>
#include <toml++/toml.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <vector>

#include "common/toml_reader.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"

namespace robocut::common {
namespace {

using detail::fmt_num;
using detail::Section;

void read_thread(Section s, ThreadConfig& t) {
  s.integer("priority", t.priority, 1, 99);
  s.integer("cpu", t.cpu, -1, 1023);
  s.finish();
}

/// "file:line" of a dotted key (the line of the first key named), "file" when it is absent:
/// cross-key rules name where to look.
std::string where_key(const toml::table& root, const std::string& file, const std::string& key) {
  const toml::node* n = root.at_path(key).node();
  if (n == nullptr) return file + " (default of " + key + ")";
  return file + ":" + std::to_string(n->source().begin.line);
}

Config read_all(const toml::table& root, const std::string& file) {
  std::vector<std::string> errs;
  Config c;
  c.source = file;
  Section top(&root, "", file, errs);

  {
    Section s = top.sub("robot");
    auto& r = c.robot;
    s.string("host", r.host);
    s.integer("rtde_port", r.rtde_port, 0, 65535);
    s.integer("dashboard_port", r.dashboard_port, 0, 65535);
    s.integer("primary_port", r.primary_port, 0, 65535);
    s.number("rtde_frequency_hz", r.rtde_frequency_hz, 1.0, 500.0);
    s.number("read_timeout_ms", r.read_timeout_ms, 2.0, 10'000.0);
    s.number("watchdog_hz", r.watchdog_hz, 1.0, 100.0);
    s.string("control_script", r.control_script);
    s.finish();
  }
  {
    Section s = top.sub("sensor");
    auto& f = c.sensor;
    s.string("transport", f.transport, {"netft_udp", "can", "file"});
    s.number("filter_cutoff_hz", f.filter_cutoff_hz, 0.5, 500.0);
    s.string("gravity_file", f.gravity_file);
    s.vec3("mount_rpy_deg", f.mount_rpy_deg, -360.0, 360.0);
    s.vec3("mount_offset_m", f.mount_offset_m, -0.5, 0.5);
    s.integer("tare_samples", f.tare_samples, 1, 10000);
    s.number("rate_tolerance", f.rate_tolerance, 0.01, 0.5);
    s.number("static_check_n", f.static_check_n, 0.1, 100.0);
    s.boolean("log_raw", f.log_raw);
    {
      Section n = s.sub("netft");
      n.string("host", f.netft.host);
      n.integer("port", f.netft.port, 0, 65535);
      n.number("rate_hz", f.netft.rate_hz, 1.0, 8000.0);
      n.string("mode", f.netft.mode, {"realtime", "buffered"});
      n.number("counts_per_force", f.netft.counts_per_force, 1e-6, 1e12);
      n.number("counts_per_torque", f.netft.counts_per_torque, 1e-6, 1e12);
      n.string("family", f.netft.family, {"netft", "axia"});
      n.string("calibration", f.netft.calibration, {"device", "config"});
      n.integer("http_port", f.netft.http_port, 0, 65535);
      n.finish();
    }
    {
      Section n = s.sub("file");
      n.string("path", f.file.path);
      n.string("end", f.file.end, {"stop", "loop"});
      n.finish();
    }
    if (f.transport == "file" && f.file.path.empty()) {
      errs.push_back(where_key(root, file, "sensor.transport") +
                     ": sensor.transport = \"file\" needs sensor.file.path (the recorded F/T "
                     "file to play: a robocut session log or a ROS WrenchStamped CSV)");
    }
    {
      Section n = s.sub("can");
      n.string("interface", f.can.interface);
      n.string("protocol", f.can.protocol, {"ati_oem", "netft_basic"});
      n.integer("base_id", f.can.base_id, 0, 127);
      n.number("receive_timeout_ms", f.can.receive_timeout_ms, 1.0, 10'000.0);
      n.number("rate_hz", f.can.rate_hz, 1.0, 2000.0);
      n.finish();
    }
    s.finish();
  }
  {
    Section s = top.sub("control");
    auto& k = c.control;
    s.number("period_ms", k.period_ms, 1.0, 100.0);
    s.integer("policy_decimation", k.policy_decimation, 1, 1000);
    s.number("target_force_min_n", k.target_force_min_n, -30.0, 0.0);
    s.number("target_force_max_n", k.target_force_max_n, -30.0, 0.0);
    s.number("saw_speed_max_cm_s", k.saw_speed_max_cm_s, 0.0, 2.0);
    s.number("max_speed_z_mps", k.max_speed_z_mps, 1e-4, 0.25);
    s.number("max_accel_z_mps2", k.max_accel_z_mps2, 1e-3, 5.0);
    s.number("max_speed_x_mps", k.max_speed_x_mps, 1e-4, 0.25);
    s.number("max_accel_x_mps2", k.max_accel_x_mps2, 1e-3, 5.0);
    s.number("contact_force_n", k.contact_force_n, 0.1, 20.0);
    s.number("approach_speed_mps", k.approach_speed_mps, 1e-4, 0.05);
    s.number("stop_decel_mps2", k.stop_decel_mps2, 0.1, 10.0);
    {
      Section p = s.sub("pid");
      p.number("kp", k.pid.kp, 0.0, 1.0);
      p.number("ki", k.pid.ki, 0.0, 10.0);
      p.number("kd", k.pid.kd, 0.0, 1.0);
      p.number("derivative_cutoff_hz", k.pid.derivative_cutoff_hz, 0.1, 250.0);
      p.number("integral_limit_mps", k.pid.integral_limit_mps, 0.0, 0.25);
      p.finish();
    }
    {
      Section p = s.sub("saw");
      p.number("amplitude_m", k.saw.amplitude_m, 0.001, 0.02);
      p.number("kp_per_s", k.saw.kp_per_s, 0.1, 200.0);
      p.finish();
    }
    s.finish();
    if (c.control.target_force_min_n >= c.control.target_force_max_n) {
      errs.push_back(where_key(root, file, "control.target_force_min_n") +
                     ": control.target_force_min_n (" + fmt_num(k.target_force_min_n) +
                     ") must be below control.target_force_max_n (" +
                     fmt_num(k.target_force_max_n) + ")");
    }
    if (k.period_ms * 1e-3 * 500.0 < 0.999) {
      errs.push_back(where_key(root, file, "control.period_ms") +
                     ": control.period_ms = " + fmt_num(k.period_ms) +
                     ": the control rate may be at most 500 Hz (period >= 2 ms)");
    }
  }
  {
    Section s = top.sub("reward");
    auto& w = c.reward;
    s.number("k_energy_per_j", w.k_energy_per_j, 0.0, 1e4);
    s.number("k_progress_per_m", w.k_progress_per_m, 0.0, 1e5);
    s.number("timeout_penalty", w.timeout_penalty, 0.0, 1e4);
    s.number("gamma", w.gamma, 0.0, 1.0);
    s.finish();
  }
  {
    Section s = top.sub("learn");
    auto& l = c.learn;
    s.integer("hidden_layers", l.hidden_layers, 1, 8);
    s.integer("hidden_units", l.hidden_units, 4, 1024);
    s.integer("epochs", l.epochs, 1, 100);
    s.integer("minibatch", l.minibatch, 1, 4096);
    s.number("learning_rate", l.learning_rate, 1e-7, 1.0);
    s.number("fine_tune_learning_rate", l.fine_tune_learning_rate, 1e-7, 1.0);
    s.number("lr_decay", l.lr_decay, 0.01, 1.0);
    s.integer("lr_decay_every_epochs", l.lr_decay_every_epochs, 1, 1'000'000);
    s.number("clip", l.clip, 0.01, 1.0);
    s.number("gae_lambda", l.gae_lambda, 0.0, 1.0);
    s.number("entropy_coef", l.entropy_coef, 0.0, 1.0);
    s.number("fine_tune_entropy_coef", l.fine_tune_entropy_coef, 0.0, 1.0);
    s.number("value_coef", l.value_coef, 0.0, 10.0);
    s.number("max_grad_norm", l.max_grad_norm, 1e-3, 100.0);
    s.number("target_kl", l.target_kl, 1e-4, 10.0);
    s.number("max_importance_weight", l.max_importance_weight, 1.0, 100.0);
    s.number("obs_clip", l.obs_clip, 0.5, 100.0);
    s.integer("random_init_episodes", l.random_init_episodes, 0, 1000);
    s.number("fz_unit_n", l.fz_unit_n, 0.01, 30.0);
    s.number("vs_unit_cm_s", l.vs_unit_cm_s, 0.001, 2.0);
    s.integer("seed", l.seed, 0, 2'147'483'647);
    s.finish();
  }
  {
    Section s = top.sub("safety");
    auto& z = c.safety;
    s.number("force_limit_n", z.force_limit_n, 1.0, 200.0);
    s.number("torque_limit_nm", z.torque_limit_nm, 0.1, 50.0);
    s.number("sensor_max_age_ms", z.sensor_max_age_ms, 1.0, 1000.0);
    s.number("robot_max_age_ms", z.robot_max_age_ms, 1.0, 1000.0);
    s.number("slice_timeout_s", z.slice_timeout_s, 0.5, 120.0);
    s.vec3("workspace_min_m", z.workspace_min_m, -2.0, 2.0);
    s.vec3("workspace_max_m", z.workspace_max_m, -2.0, 2.0);
    s.number("blackbox_seconds", z.blackbox_seconds, 0.1, 60.0);
    s.boolean("allow_reduced_mode", z.allow_reduced_mode);
    s.string("protective_stop_ack", z.protective_stop_ack, {"root", "digital_input"});
    s.integer("protective_stop_ack_input", z.protective_stop_ack_input, 0, 7);
    s.finish();
    for (int i = 0; i < 3; ++i) {
      if (z.workspace_min_m[i] >= z.workspace_max_m[i]) {
        errs.push_back(where_key(root, file, "safety.workspace_min_m") +
                       ": safety.workspace_min_m[" + std::to_string(i) +
                       "] must be below safety.workspace_max_m[" + std::to_string(i) + "]");
      }
    }
    if (z.force_limit_n <= -c.control.target_force_min_n) {
      errs.push_back(where_key(root, file, "safety.force_limit_n") + ": safety.force_limit_n (" +
                     fmt_num(z.force_limit_n) +
                     ") must exceed the largest target force |control.target_force_min_n| (" +
                     fmt_num(-c.control.target_force_min_n) + ")");
    }
  }
  {
    Section s = top.sub("cell");
    auto& k = c.cell;
    s.renamed("start_m",
              "cell.start_edge_m is the position of the down knife's edge (TCP position + "
              "that knife's cell.<knife>_knife.edge_offset_m)");
    s.renamed("board_tcp_z_m",
              "cell.board_z_m is the height of the board's top; each knife's "
              "cell.<knife>_knife.edge_offset_m gives the TCP height at which it touches it");
    s.vec3("start_edge_m", k.start_edge_m, -2.0, 2.0);
    s.number("board_z_m", k.board_z_m, -1.0, 2.0);
    s.number("slice_thickness_m", k.slice_thickness_m, 0.001, 0.1);
    s.number("retract_m", k.retract_m, 0.005, 0.3);
    s.number("move_speed_mps", k.move_speed_mps, 0.001, 1.0);
    s.number("move_accel_mps2", k.move_accel_mps2, 0.01, 5.0);
    {
      Section f = s.sub("fruit_knife");
      f.vec3("edge_offset_m", k.edge_offset_m[0], -0.5, 0.5);
      f.finish();
      Section g = s.sub("serrated_knife");
      g.vec3("edge_offset_m", k.edge_offset_m[1], -0.5, 0.5);
      g.finish();
    }
    s.finish();
    if (k.board_z_m >= k.start_edge_m[2]) {
      errs.push_back(where_key(root, file, "cell.board_z_m") + ": cell.board_z_m (" +
                     fmt_num(k.board_z_m) +
                     ") must be below the start height of the edge cell.start_edge_m[2] (" +
                     fmt_num(k.start_edge_m[2]) + ")");
    }
  }
  {
    Section s = top.sub("threads");
    auto& t = c.threads;
    s.string("rt_policy", t.rt_policy, {"enforce", "best_effort"});
    read_thread(s.sub("control"), t.control);
    read_thread(s.sub("sensor"), t.sensor);
    read_thread(s.sub("rtde"), t.rtde);
    s.integer("learner_nice", t.learner_nice, 0, 19);
    s.integer("cpu_dma_latency_us", t.cpu_dma_latency_us, -1, 1000000);
    s.integer("sensor_phase_us", t.sensor_phase_us, -1, 100000);
    s.finish();
    // The offset is a point inside one sample period of the stream it locks to.
    const double rate = c.sensor.stream_rate_hz();
    if (t.sensor_phase_us >= 0 && rate > 0 && t.sensor_phase_us >= 1e6 / rate) {
      errs.push_back(where_key(root, file, "threads.sensor_phase_us") +
                     ": threads.sensor_phase_us = " + std::to_string(t.sensor_phase_us) +
                     " is not inside one sample period of the sensor stream (" +
                     fmt_num(1e6 / rate) + " us at " + fmt_num(rate) +
                     " Hz): use less, or -1 for a free-running control timer");
    }
  }
  {
    Section s = top.sub("telemetry");
    auto& t = c.telemetry;
    s.boolean("enabled", t.enabled);
    s.string("udp_host", t.udp_host);
    s.integer("udp_port", t.udp_port, 1, 65535);
    s.number("rate_hz", t.rate_hz, 1.0, 500.0);
    s.finish();
    in_addr a{};
    if (::inet_pton(AF_INET, t.udp_host.c_str(), &a) != 1) {
      errs.push_back(where_key(root, file, "telemetry.udp_host") + ": telemetry.udp_host = \"" +
                     t.udp_host + "\": an IPv4 address is expected (e.g. 127.0.0.1)");
    }
  }
  {
    Section s = top.sub("paths");
    auto& p = c.paths;
    s.string("socket", p.socket);
    s.string("log_dir", p.log_dir);
    s.string("model_dir", p.model_dir);
    s.number("log_cap_mb", p.log_cap_mb, 1.0, 1e7);
    s.number("log_min_free_mb", p.log_min_free_mb, 0.0, 1e9);
    s.boolean("log_rotate", p.log_rotate);
    s.string("command_group", p.command_group);
    s.string("knife_model", p.knife_model);
    s.string("fruit_policy", p.fruit_policy);
    s.string("serrated_policy", p.serrated_policy);
    s.finish();
    if (p.socket.size() >= 108) {
      errs.push_back(where_key(root, file, "paths.socket") + ": paths.socket is " +
                     std::to_string(p.socket.size()) +
                     " characters: a Unix socket path must be shorter than 108");
    }
  }
  top.finish();

  detail::throw_if_errors(errs);
  return c;
}

toml::array arr3(const std::array<double, 3>& a) { return toml::array{a[0], a[1], a[2]}; }

}  // namespace

Config parse_config(std::string_view text, const std::string& source_name) {
  toml::table root;
  try {
    root = toml::parse(text, std::string_view(source_name));
  } catch (const toml::parse_error& e) {
    throw ConfigError(source_name + ":" + std::to_string(e.source().begin.line) + ":" +
                      std::to_string(e.source().begin.column) +
                      ": TOML syntax error: " + std::string(e.description()));
  }
  return read_all(root, source_name);
}

Config load_config(const std::string& path) {
  // Only a regular file: a directory would read as empty (all defaults, silently), a FIFO or a
  // device would block the daemon at start-up.
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw IoError("cannot open configuration file '" + path + "': " + errno_text(errno));
  if (!S_ISREG(st.st_mode)) {
    throw ConfigError("configuration file '" + path + "' is " +
                      (S_ISDIR(st.st_mode)    ? "a directory"
                       : S_ISFIFO(st.st_mode) ? "a FIFO"
                                              : "not a regular file") +
                      ": give the path of a robocut.toml");
  }
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw IoError("cannot open configuration file '" + path + "': " + errno_text(errno));
  return parse_config(read_file(path), path);
}

std::string to_toml(const Config& c) {
  auto thread = [](const ThreadConfig& t) {
    return toml::table{{"priority", t.priority}, {"cpu", t.cpu}};
  };
  toml::table root{
      {"robot", toml::table{{"host", c.robot.host},
                            {"rtde_port", c.robot.rtde_port},
                            {"dashboard_port", c.robot.dashboard_port},
                            {"primary_port", c.robot.primary_port},
                            {"rtde_frequency_hz", c.robot.rtde_frequency_hz},
                            {"read_timeout_ms", c.robot.read_timeout_ms},
                            {"watchdog_hz", c.robot.watchdog_hz},
                            {"control_script", c.robot.control_script}}},
      {"sensor",
       toml::table{{"transport", c.sensor.transport},
                   {"filter_cutoff_hz", c.sensor.filter_cutoff_hz},
                   {"gravity_file", c.sensor.gravity_file},
                   {"mount_rpy_deg", arr3(c.sensor.mount_rpy_deg)},
                   {"mount_offset_m", arr3(c.sensor.mount_offset_m)},
                   {"tare_samples", c.sensor.tare_samples},
                   {"rate_tolerance", c.sensor.rate_tolerance},
                   {"static_check_n", c.sensor.static_check_n},
                   {"log_raw", c.sensor.log_raw},
                   {"netft", toml::table{{"host", c.sensor.netft.host},
                                         {"port", c.sensor.netft.port},
                                         {"rate_hz", c.sensor.netft.rate_hz},
                                         {"mode", c.sensor.netft.mode},
                                         {"counts_per_force", c.sensor.netft.counts_per_force},
                                         {"counts_per_torque", c.sensor.netft.counts_per_torque},
                                         {"family", c.sensor.netft.family},
                                         {"calibration", c.sensor.netft.calibration},
                                         {"http_port", c.sensor.netft.http_port}}},
                   {"file", toml::table{{"path", c.sensor.file.path}, {"end", c.sensor.file.end}}},
                   {"can", toml::table{{"interface", c.sensor.can.interface},
                                       {"protocol", c.sensor.can.protocol},
                                       {"base_id", c.sensor.can.base_id},
                                       {"receive_timeout_ms", c.sensor.can.receive_timeout_ms},
                                       {"rate_hz", c.sensor.can.rate_hz}}}}},
      {"control",
       toml::table{{"period_ms", c.control.period_ms},
                   {"policy_decimation", c.control.policy_decimation},
                   {"target_force_min_n", c.control.target_force_min_n},
                   {"target_force_max_n", c.control.target_force_max_n},
                   {"saw_speed_max_cm_s", c.control.saw_speed_max_cm_s},
                   {"max_speed_z_mps", c.control.max_speed_z_mps},
                   {"max_accel_z_mps2", c.control.max_accel_z_mps2},
                   {"max_speed_x_mps", c.control.max_speed_x_mps},
                   {"max_accel_x_mps2", c.control.max_accel_x_mps2},
                   {"contact_force_n", c.control.contact_force_n},
                   {"approach_speed_mps", c.control.approach_speed_mps},
                   {"stop_decel_mps2", c.control.stop_decel_mps2},
                   {"pid", toml::table{{"kp", c.control.pid.kp},
                                       {"ki", c.control.pid.ki},
                                       {"kd", c.control.pid.kd},
                                       {"derivative_cutoff_hz", c.control.pid.derivative_cutoff_hz},
                                       {"integral_limit_mps", c.control.pid.integral_limit_mps}}},
                   {"saw", toml::table{{"amplitude_m", c.control.saw.amplitude_m},
                                       {"kp_per_s", c.control.saw.kp_per_s}}}}},
      {"safety", toml::table{{"force_limit_n", c.safety.force_limit_n},
                             {"torque_limit_nm", c.safety.torque_limit_nm},
                             {"sensor_max_age_ms", c.safety.sensor_max_age_ms},
                             {"robot_max_age_ms", c.safety.robot_max_age_ms},
                             {"slice_timeout_s", c.safety.slice_timeout_s},
                             {"workspace_min_m", arr3(c.safety.workspace_min_m)},
                             {"workspace_max_m", arr3(c.safety.workspace_max_m)},
                             {"blackbox_seconds", c.safety.blackbox_seconds},
                             {"allow_reduced_mode", c.safety.allow_reduced_mode},
                             {"protective_stop_ack", c.safety.protective_stop_ack},
                             {"protective_stop_ack_input", c.safety.protective_stop_ack_input}}},
      {"reward", toml::table{{"k_energy_per_j", c.reward.k_energy_per_j},
                             {"k_progress_per_m", c.reward.k_progress_per_m},
                             {"timeout_penalty", c.reward.timeout_penalty},
                             {"gamma", c.reward.gamma}}},
      {"learn", toml::table{{"hidden_layers", c.learn.hidden_layers},
                            {"hidden_units", c.learn.hidden_units},
                            {"epochs", c.learn.epochs},
                            {"minibatch", c.learn.minibatch},
                            {"learning_rate", c.learn.learning_rate},
                            {"fine_tune_learning_rate", c.learn.fine_tune_learning_rate},
                            {"lr_decay", c.learn.lr_decay},
                            {"lr_decay_every_epochs", c.learn.lr_decay_every_epochs},
                            {"clip", c.learn.clip},
                            {"gae_lambda", c.learn.gae_lambda},
                            {"entropy_coef", c.learn.entropy_coef},
                            {"fine_tune_entropy_coef", c.learn.fine_tune_entropy_coef},
                            {"value_coef", c.learn.value_coef},
                            {"max_grad_norm", c.learn.max_grad_norm},
                            {"target_kl", c.learn.target_kl},
                            {"max_importance_weight", c.learn.max_importance_weight},
                            {"obs_clip", c.learn.obs_clip},
                            {"random_init_episodes", c.learn.random_init_episodes},
                            {"fz_unit_n", c.learn.fz_unit_n},
                            {"vs_unit_cm_s", c.learn.vs_unit_cm_s},
                            {"seed", c.learn.seed}}},
      {"cell",
       toml::table{
           {"start_edge_m", arr3(c.cell.start_edge_m)},
           {"board_z_m", c.cell.board_z_m},
           {"fruit_knife", toml::table{{"edge_offset_m", arr3(c.cell.edge_offset_m[0])}}},
           {"serrated_knife", toml::table{{"edge_offset_m", arr3(c.cell.edge_offset_m[1])}}},
           {"slice_thickness_m", c.cell.slice_thickness_m},
           {"retract_m", c.cell.retract_m},
           {"move_speed_mps", c.cell.move_speed_mps},
           {"move_accel_mps2", c.cell.move_accel_mps2}}},
      {"threads", toml::table{{"rt_policy", c.threads.rt_policy},
                              {"control", thread(c.threads.control)},
                              {"sensor", thread(c.threads.sensor)},
                              {"rtde", thread(c.threads.rtde)},
                              {"learner_nice", c.threads.learner_nice},
                              {"cpu_dma_latency_us", c.threads.cpu_dma_latency_us},
                              {"sensor_phase_us", c.threads.sensor_phase_us}}},
      {"telemetry", toml::table{{"enabled", c.telemetry.enabled},
                                {"udp_host", c.telemetry.udp_host},
                                {"udp_port", c.telemetry.udp_port},
                                {"rate_hz", c.telemetry.rate_hz}}},
      {"paths", toml::table{{"socket", c.paths.socket},
                            {"log_dir", c.paths.log_dir},
                            {"model_dir", c.paths.model_dir},
                            {"log_cap_mb", c.paths.log_cap_mb},
                            {"log_min_free_mb", c.paths.log_min_free_mb},
                            {"log_rotate", c.paths.log_rotate},
                            {"command_group", c.paths.command_group},
                            {"knife_model", c.paths.knife_model},
                            {"fruit_policy", c.paths.fruit_policy},
                            {"serrated_policy", c.paths.serrated_policy}}},
  };
  std::ostringstream os;
  os << root << '\n';
  return os.str();
}

namespace detail {
void throw_if_errors(const std::vector<std::string>& errs) {
  if (errs.empty()) return;
  std::string msg =
      std::to_string(errs.size()) + " configuration error" + (errs.size() == 1 ? "" : "s") + ":";
  for (const auto& e : errs) msg += "\n  " + e;
  throw ConfigError(msg);
}
}  // namespace detail

std::string config_digest(const Config& cfg) { return fnv1a64_hex(to_toml(cfg)); }

std::string config_relative(const Config& cfg, const std::string& path) {
  if (path.empty() || path.front() == '/' || cfg.source.empty()) return path;
  const auto slash = cfg.source.rfind('/');
  if (slash == std::string::npos) return path;
  return cfg.source.substr(0, slash + 1) + path;
}

}  // namespace robocut::common
