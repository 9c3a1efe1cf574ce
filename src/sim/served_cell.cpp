#include "robocut/sim/served_cell.hpp"

#include <sys/mman.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>

#include "robocut/common/error.hpp"
#include "robocut/sim/cell_geometry.hpp"

namespace robocut::sim {

using nlohmann::json;

namespace {
json vec(const common::Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }
}  // namespace

ServedCell::ServedCell(const FoodLibrary& foods, const KnifeLibrary& knives,
                       const ServedCellOptions& o)
    : foods_(foods), food_(o.food), rt_priority_(o.rt_priority) {
  (void)foods.get(o.food);  // unknown food: UsageError naming the known ones
  PlantConfig pc;
  pc.sensor.mount_rpy_deg = o.sensor_mount_rpy_deg;
  plant_ = std::make_unique<Plant>(foods, knives, pc, o.seed);
  plant_->load_food(o.food, o.seed, true);
  plant_->arm().set_wrist(o.knife == KnifeId::kFruit ? 0.0 : M_PI);
  plant_->place_edge_above_food(0.02);
  robot_ = std::make_unique<SimRobot>(*plant_);
  RtdeServerOptions ro;
  ro.port = o.rtde_port;
  ro.rt_priority = o.rt_priority;  // the controller's 500 Hz cycle is hard real time
  rtde_ = std::make_unique<RtdeServer>(ro, *robot_);
  NetFtServerOptions no = o.netft;
  no.port = o.netft_port;
  no.seed = o.seed;
  no.rt_priority = o.rt_priority;
  no.http_port = o.netft_http_port;
  netft_ = std::make_unique<NetFtServer>(
      no, [r = robot_.get(), v = std::array<std::int32_t, 6>{}](std::int32_t out[6]) mutable {
        (void)r->sensor_counts().read(v);  // a missed read repeats the last counts
        std::copy(v.begin(), v.end(), out);
      });
  dash_ = std::make_unique<DashboardServer>(*robot_, o.dashboard_port, o.primary_port);
}

ServedCell::~ServedCell() { stop(); }

void ServedCell::start() {
  // A stand-in keeps time like the hardware: with real-time threads, no page faults either
  // (robocutd's own memory is locked by its control thread; this is another process).
  if (rt_priority_ > 0) memory_locked_ = ::mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  rtde_->start();
  netft_->start();
  dash_->start();
  started_ = true;
}

void ServedCell::stop() {
  if (!started_) return;
  started_ = false;
  dash_->stop();
  netft_->stop();
  rtde_->stop();
}

std::string ServedCell::realtime_warning() const {
  if (rt_priority_ <= 0) return "";
  // The server threads report once they ran: wait for the controller's first cycles.
  for (int i = 0; i < 200 && (rtde_->realtime() < 0 || netft_->realtime() < 0); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  if (!memory_locked_) {
    return "the simulated cell's memory is not locked (mlockall refused: run as root or raise "
           "LimitMEMLOCK); page faults may delay the simulated controller and sensor";
  }
  if (rtde_->realtime() == 0 || netft_->realtime() == 0) {
    return "the simulated controller and sensor run at SCHED_OTHER (SCHED_FIFO was refused: run "
           "as root or grant CAP_SYS_NICE / LimitRTPRIO); under load they may keep time worse "
           "than the hardware they stand in for";
  }
  return "";
}

json ServedCell::describe() const {
  control::SequencerConfig sc;
  apply_cell_geometry(geometry_of(*robot_), sc);
  return json{{"rtde_port", rtde_->port()},
              {"netft_port", netft_->port()},
              {"dashboard_port", dash_->dashboard_port()},
              {"primary_port", dash_->primary_port()},
              {"food", food_},
              {"food_top_z_m", robot_->food_top_z_m()},
              {"netft_rate_hz", netft_->rate_hz()},
              {"netft_http_port", netft_->http_port()},
              {"start_edge_m", {sc.start_edge_m[0], sc.start_edge_m[1], sc.start_edge_m[2]}},
              {"board_z_m", sc.board_z_m},
              {"edge_offset_fruit_m", vec(robot_->edge_offset(KnifeId::kFruit))},
              {"edge_offset_serrated_m", vec(robot_->edge_offset(KnifeId::kSerrated))}};
}

common::Config ServedCell::live_config(const common::Config& base) const {
  auto live = base;
  live.robot.host = "127.0.0.1";
  live.robot.rtde_port = rtde_->port();
  live.robot.dashboard_port = dash_->dashboard_port();
  live.robot.primary_port = dash_->primary_port();
  live.sensor.transport = "netft_udp";
  live.sensor.netft.host = "127.0.0.1";
  live.sensor.netft.port = netft_->port();
  live.sensor.netft.counts_per_force = 1e6;
  live.sensor.netft.counts_per_torque = 1e6;
  live.sensor.netft.mode = "realtime";
  live.sensor.netft.rate_hz = netft_->rate_hz();
  live.sensor.netft.http_port = netft_->http_port();
  control::SequencerConfig sc;
  apply_cell_geometry(geometry_of(*robot_), sc);
  live.cell.start_edge_m = {sc.start_edge_m[0], sc.start_edge_m[1], sc.start_edge_m[2]};
  live.cell.board_z_m = sc.board_z_m;
  for (KnifeId k : {KnifeId::kFruit, KnifeId::kSerrated}) {
    const auto e = robot_->edge_offset(k);
    live.cell.edge_offset_m[static_cast<std::size_t>(k)] = {e.x(), e.y(), e.z()};
  }
  live.robot.control_script =
      std::filesystem::absolute(common::config_relative(base, base.robot.control_script)).string();
  for (std::string* f :
       {&live.paths.knife_model, &live.paths.fruit_policy, &live.paths.serrated_policy})
    *f = std::filesystem::absolute(common::config_relative(base, *f)).string();
  return live;
}

const std::vector<std::string>& ServedCell::fault_names() {
  static const std::vector<std::string> k{
      "sensor_silent",  "sensor_resume",     "rtde_drop",      "protective_stop",
      "safeguard_stop", "safeguard_reset",   "reduced_mode",   "reduced_mode_end",
      "emergency_stop", "emergency_release", "safety_fault",   "restart_safety",
      "ack_button",     "local_control",     "remote_control", "power_on",
      "lateral_push",   "lateral_release"};
  return k;
}

json ServedCell::control(const json& q) {
  try {
    if (!q.is_object() || !q.contains("cmd") || !q["cmd"].is_string())
      return {{"ok", false}, {"error", "a request is {\"cmd\": ...}"}};
    const std::string cmd = q["cmd"];
    if (cmd == "describe") {
      json j = describe();
      j["ok"] = true;
      return j;
    }
    if (cmd == "load_food") {
      const std::string food = q.value("food", "");
      (void)foods_.get(food);  // unknown: UsageError naming the known ones (caught below)
      const auto seed = q.value("seed", std::uint64_t{1});
      const int before = robot_->foods_loaded();
      robot_->request_food(food, seed);
      for (int i = 0; i < 2000 && robot_->foods_loaded() == before; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      if (robot_->foods_loaded() == before)
        return {{"ok", false}, {"error", "the controller did not take the food (not cycling?)"}};
      food_ = food;
      json j = describe();
      j["ok"] = true;
      return j;
    }
    if (cmd == "freedrive") {
      // The operator turns the tool by hand to a static pose (robocut-ft-calib record).
      const auto& rv = q.at("tilt_rotvec");
      if (!rv.is_array() || rv.size() != 3 || !rv[0].is_number() || !rv[1].is_number() ||
          !rv[2].is_number())
        return {{"ok", false}, {"error", "freedrive needs tilt_rotvec: [rx, ry, rz] in rad"}};
      const common::Vec3 v(rv[0].get<double>(), rv[1].get<double>(), rv[2].get<double>());
      if (!v.allFinite() || v.norm() > M_PI)
        return {{"ok", false}, {"error", "tilt_rotvec must be finite, at most pi rad"}};
      if (!robot_->set_freedrive_tilt(v))
        return {{"ok", false}, {"error", "freedrive refused: a program is running (stop it)"}};
      return {{"ok", true}};
    }
    if (cmd != "fault") return {{"ok", false}, {"error", "unknown command '" + cmd + "'"}};
    const std::string f = q.value("fault", "");
    auto& r = *robot_;
    if (f == "sensor_silent") {
      netft_->set_silent(true);
    } else if (f == "sensor_resume") {
      netft_->set_silent(false);
    } else if (f == "rtde_drop") {
      rtde_->drop_connections();
    } else if (f == "protective_stop") {
      r.inject_safety(SafetyEvent::kProtectiveStop);
    } else if (f == "safeguard_stop") {
      r.inject_safety(SafetyEvent::kSafeguardStop);
    } else if (f == "safeguard_reset") {
      r.clear_safety(SafetyEvent::kSafeguardStop);
    } else if (f == "reduced_mode") {
      r.inject_safety(SafetyEvent::kReducedMode);
    } else if (f == "reduced_mode_end") {
      r.clear_safety(SafetyEvent::kReducedMode);
    } else if (f == "emergency_stop") {
      r.inject_safety(SafetyEvent::kEmergencyStop);
    } else if (f == "emergency_release") {
      r.clear_safety(SafetyEvent::kEmergencyStop);
    } else if (f == "safety_fault") {
      r.inject_safety(SafetyEvent::kSafetyFault);
    } else if (f == "restart_safety") {
      r.clear_safety(SafetyEvent::kSafetyFault);
    } else if (f == "ack_button") {
      r.set_digital_input(q.value("input", 0), true);
    } else if (f == "local_control") {
      dash_->set_local_control(true);
    } else if (f == "remote_control") {
      dash_->set_local_control(false);
    } else if (f == "lateral_push") {
      const double n = q.value("force_n", 100.0);
      if (!std::isfinite(n) || std::abs(n) > 1000.0)
        return {{"ok", false}, {"error", "lateral_push force_n must be within +-1000 N"}};
      r.set_lateral_push(n);
    } else if (f == "lateral_release") {
      r.set_lateral_push(0.0);
    } else if (f == "power_on") {
      r.set_robot_mode(7);  // a person at the pendant: power on, brakes released
    } else {
      return {{"ok", false}, {"error", "unknown fault '" + f + "'"}};
    }
    return {{"ok", true}, {"injected", f}};
  } catch (const std::exception& e) {
    return {{"ok", false}, {"error", e.what()}};
  }
}

}  // namespace robocut::sim
