#include "robocut/sim/sim_robot.hpp"

#include <charconv>
#include <cmath>
#include <string>

#include "robocut/ur/register_map.hpp"

namespace robocut::sim {

namespace rtde = ur::rtde;
using rtde::FieldType;
namespace regs = ur::regs;

namespace {
bool reg_index(std::string_view name, std::string_view prefix, int& idx) {
  if (name.rfind(prefix, 0) != 0) return false;
  const auto rest = name.substr(prefix.size());
  auto r = std::from_chars(rest.data(), rest.data() + rest.size(), idx);
  return r.ec == std::errc{} && r.ptr == rest.data() + rest.size() && idx >= 0 && idx < 48;
}
void put_vec6(std::uint8_t* out, const double* v) {
  for (int i = 0; i < 6; ++i) rtde::put_f64(out + 8 * i, v[i]);
}
}  // namespace

SimRobot::SimRobot(Plant& plant) : plant_(plant), slice_y_(plant.arm().position().y()) {
  publish_geometry();
}

void SimRobot::publish_geometry() noexcept {
  food_top_.store(plant_.food_top_z_m());
  board_tcp_.store(plant_.arm().position().z() - plant_.edge_position().z());
}

bool SimRobot::output_type(std::string_view n, FieldType& t) const {
  int i;
  if (n == "timestamp" || n == "speed_scaling" || n == "target_speed_fraction" ||
      n == "actual_execution_time") {
    t = FieldType::kDouble;
  } else if (n == "actual_TCP_pose" || n == "actual_TCP_speed" || n == "actual_q" ||
             n == "target_q" || n == "actual_qd" || n == "actual_TCP_force" ||
             n == "ft_raw_wrench" || n == "target_TCP_pose") {
    t = FieldType::kVector6d;
  } else if (n == "robot_mode" || n == "safety_mode" || n == "safety_status") {
    t = FieldType::kInt32;
  } else if (n == "robot_status_bits" || n == "safety_status_bits" || n == "runtime_state" ||
             n == "output_bit_registers0_to_31" || n == "output_bit_registers32_to_63") {
    t = FieldType::kUint32;
  } else if (reg_index(n, "output_int_register_", i) || reg_index(n, "input_int_register_", i)) {
    t = FieldType::kInt32;
  } else if (reg_index(n, "output_double_register_", i) ||
             reg_index(n, "input_double_register_", i)) {
    t = FieldType::kDouble;
  } else {
    return false;
  }
  return true;
}

void SimRobot::output_value(std::string_view n, std::uint8_t* out) const {
  const auto& arm = plant_.arm();
  const std::int32_t smode = safety_mode_.load();
  int i;
  if (n == "speed_scaling" || n == "target_speed_fraction") {
    rtde::put_f64(out, 1.0);
  } else if (n == "actual_execution_time") {
    rtde::put_f64(out, 0.0002);
  } else if (n == "actual_TCP_pose" || n == "target_TCP_pose") {
    const auto p = arm.pose();
    const double v[6] = {p.position_m.x(), p.position_m.y(), p.position_m.z(),
                         p.rotvec_rad.x(), p.rotvec_rad.y(), p.rotvec_rad.z()};
    put_vec6(out, v);
  } else if (n == "actual_TCP_speed") {
    const double v[6] = {arm.velocity().x(), arm.velocity().y(), arm.velocity().z(), 0, 0,
                         arm.wrist_speed()};
    put_vec6(out, v);
  } else if (n == "actual_q" || n == "target_q") {
    const auto q = arm.joints();
    put_vec6(out, q.data());
  } else if (n == "actual_qd") {
    const double v[6] = {0, 0, 0, 0, 0, arm.wrist_speed()};
    put_vec6(out, v);
  } else if (n == "actual_TCP_force" || n == "ft_raw_wrench") {
    const auto w = plant_.sensor_reading().as_vector();
    put_vec6(out, w.data());
  } else if (n == "robot_mode") {
    rtde::put_u32(out, static_cast<std::uint32_t>(robot_mode_.load()));
  } else if (n == "safety_mode" || n == "safety_status") {
    rtde::put_u32(out, static_cast<std::uint32_t>(smode));
  } else if (n == "safety_status_bits") {
    rtde::put_u32(out, smode == 3 ? (1U << 2) : 1U);
  } else if (n == "robot_status_bits") {
    rtde::put_u32(out, 1U | (program_running_.load() ? 2U : 0U));
  } else if (n == "runtime_state") {
    rtde::put_u32(out, program_running_.load() ? 2U : 1U);
  } else if (n == "output_bit_registers0_to_31" || n == "output_bit_registers32_to_63") {
    rtde::put_u32(out, 0);
  } else if (reg_index(n, "output_int_register_", i)) {
    rtde::put_u32(out, static_cast<std::uint32_t>(out_int_[static_cast<std::size_t>(i)]));
  } else if (reg_index(n, "output_double_register_", i)) {
    rtde::put_f64(out, out_double_[static_cast<std::size_t>(i)]);
  } else if (reg_index(n, "input_int_register_", i)) {
    rtde::put_u32(out, static_cast<std::uint32_t>(in_int_[static_cast<std::size_t>(i)]));
  } else if (reg_index(n, "input_double_register_", i)) {
    rtde::put_f64(out, in_double_[static_cast<std::size_t>(i)]);
  } else {
    rtde::put_f64(out, 0.0);
  }
}

bool SimRobot::input_type(std::string_view n, FieldType& t) const {
  int i;
  if (reg_index(n, "input_int_register_", i)) {
    t = FieldType::kInt32;
  } else if (reg_index(n, "input_double_register_", i) || n == "speed_slider_fraction") {
    t = FieldType::kDouble;
  } else if (n == "speed_slider_mask" || n == "input_bit_registers0_to_31" ||
             n == "input_bit_registers32_to_63") {
    t = FieldType::kUint32;
  } else if (n == "standard_digital_output_mask" || n == "standard_digital_output") {
    t = FieldType::kUint8;
  } else {
    return false;
  }
  return true;
}

void SimRobot::input_value(std::string_view n, const std::uint8_t* in) {
  int i;
  if (reg_index(n, "input_int_register_", i)) {
    in_int_[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(rtde::get_u32(in));
  } else if (reg_index(n, "input_double_register_", i)) {
    in_double_[static_cast<std::size_t>(i)] = rtde::get_f64(in);
  }
}

void SimRobot::request_food(const std::string& food, std::uint64_t seed, double gap_m) {
  const std::lock_guard<std::mutex> lock(food_mu_);
  pending_food_ = food;
  pending_seed_ = seed;
  pending_gap_ = gap_m;
}

void SimRobot::cycle(double t, bool inputs_seen) {
  t_.store(t);
  auto& arm = plant_.arm();
  if (std::unique_lock<std::mutex> lock(food_mu_, std::try_to_lock);
      lock.owns_lock() && !pending_food_.empty()) {
    plant_.load_food(pending_food_, pending_seed_, true);
    arm.command_stop(10.0);
    plant_.place_edge_above_food(pending_gap_);
    pending_food_.clear();
    slice_y_ = arm.position().y();
    cross_sections_ = 0;
    publish_geometry();
    foods_loaded_.fetch_add(1);
  }
  // Protective stop: injected, then held until unlocked.
  const double ps = pstop_at_.load();
  if (ps >= 0 && t >= ps && safety_mode_.load() != 3) {
    safety_mode_.store(3);
    pstop_time_.store(t);
    pstop_at_.store(-1);
    arm.command_stop(10.0);
  }
  if (unlock_.exchange(false) && safety_mode_.load() == 3) safety_mode_.store(1);
  const bool moving_allowed =
      safety_mode_.load() == 1 && program_running_.load() && robot_mode_.load() == 7;
  if (robot_mode_.load() != 7) arm.command_stop(10.0);

  if (program_running_.load()) {
    if (inputs_seen) {
      last_input_t_ = t;
      watchdog_armed_ = true;
    }
    // The program's RTDE input watchdog (action "stop"): a silent client stops the program,
    // and with it the arm. The program must be sent again (robocutd's reset does).
    if (watchdog_armed_ && t - last_input_t_ > regs::kWatchdogS) {
      watchdog_armed_ = false;
      program_running_.store(false);
      out_int_[regs::kState] = regs::kStateNotRunning;
      arm.command_stop(10.0);
      watchdog_stops_.fetch_add(1);
    }
  }
  if (program_running_.load()) {
    const std::int32_t seq = in_int_[regs::kCommandSeq];
    const std::int32_t cmd = in_int_[regs::kCommand];
    const double* p = &in_double_[regs::kParam0];
    if (moving_allowed) {
      if (cmd == regs::kCmdSpeedL) {
        // speedl is re-sent every tick: always follow the newest value.
        arm.command_velocity(common::Vec3(p[0], p[1], p[2]), p[3]);
        out_int_[regs::kState] = regs::kStateMoving;
      } else if (seq != last_seq_) {
        if (cmd == regs::kCmdStop) {
          arm.command_stop(p[0] > 0 ? p[0] : 10.0);
          out_int_[regs::kState] = regs::kStateStopped;
        } else if (cmd == regs::kCmdMoveL) {
          if (std::abs(p[1] - slice_y_) > 5e-4) {
            // Another position along the food: a fresh cross-section (new heterogeneity, no crack).
            plant_.start_slice(++cross_sections_);
            slice_y_ = p[1];
          }
          arm.command_move(common::Vec3(p[0], p[1], p[2]), p[3], p[4]);
          out_int_[regs::kState] = regs::kStateMoving;
        } else if (cmd == regs::kCmdMoveWrist) {
          arm.command_wrist(p[0]);
          out_int_[regs::kState] = regs::kStateMoving;
        }
      }
    }
    if (seq != last_seq_) {
      last_seq_ = seq;
      out_int_[regs::kAckSeq] = seq;
    }
    out_int_[regs::kMotionDone] = arm.motion_done() ? 1 : 0;
    if (out_int_[regs::kState] == regs::kStateNotRunning)
      out_int_[regs::kState] = regs::kStateReady;
  } else {
    out_int_[regs::kState] = regs::kStateNotRunning;
    arm.command_stop(10.0);
  }
  // Two 1 kHz physics steps per 2 ms controller cycle.
  plant_.step();
  plant_.step();
  std::array<std::int32_t, 6> c{};
  bool sat = false;
  plant_.sensor().to_counts(plant_.sensor_reading(), c.data(), sat);
  counts_.write(c);
}

}  // namespace robocut::sim
