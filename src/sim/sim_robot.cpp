#include "robocut/sim/sim_robot.hpp"

#include <Eigen/Geometry>
#include <charconv>
#include <cmath>
#include <string>

#include "robocut/sim/sensor.hpp"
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
constexpr std::int32_t kSafetyNormal = 1, kSafetyReduced = 2, kSafetyProtective = 3,
                       kSafetySafeguard = 5, kSafetyEstop = 7, kSafetyFault = 9;
constexpr std::int32_t kModePowerOff = 3, kModeRunning = 7;
}  // namespace

SimRobot::SimRobot(Plant& plant) : plant_(plant), slice_y_(plant.arm().position().y()) {
  out_int_[regs::kState] = regs::kStateNotRunning;
  out_int_[regs::kMotionDone] = 1;
  publish_geometry();
}

void SimRobot::publish_geometry() noexcept {
  food_top_.store(plant_.food_top_z_m());
  board_tcp_.store(plant_.arm().position().z() - plant_.edge_position().z());
  for (KnifeId k : {KnifeId::kFruit, KnifeId::kSerrated}) {
    const auto e = plant_.edge_offset(k);
    for (int i = 0; i < 3; ++i) edge_[static_cast<int>(k)][i].store(e[i]);
  }
}

common::Vec3 SimRobot::edge_offset(KnifeId k) const noexcept {
  const int i = static_cast<int>(k);
  return {edge_[i][0].load(), edge_[i][1].load(), edge_[i][2].load()};
}

bool SimRobot::output_type(std::string_view n, FieldType& t) const {
  int i;
  if (n == "timestamp" || n == "speed_scaling" || n == "target_speed_fraction" ||
      n == "actual_execution_time") {
    t = FieldType::kDouble;
  } else if (n == "actual_TCP_pose" || n == "actual_TCP_speed" || n == "actual_q" ||
             n == "target_q" || n == "actual_qd" || n == "actual_TCP_force" ||
             n == "ft_raw_wrench" || n == "target_TCP_pose" || n == "tcp_offset") {
    t = FieldType::kVector6d;
  } else if (n == "robot_mode" || n == "safety_mode" || n == "safety_status") {
    t = FieldType::kInt32;
  } else if (n == "robot_status_bits" || n == "safety_status_bits" || n == "runtime_state" ||
             n == "output_bit_registers0_to_31" || n == "output_bit_registers32_to_63") {
    t = FieldType::kUint32;
  } else if (n == "actual_digital_input_bits") {
    t = FieldType::kUint64;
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
    rtde::put_f64(out, smode == kSafetyReduced ? 0.5 : 1.0);
  } else if (n == "actual_execution_time") {
    rtde::put_f64(out, 0.0002);
  } else if (n == "actual_TCP_pose" || n == "target_TCP_pose") {
    const auto p = reported_pose();
    const double v[6] = {p.position_m.x(), p.position_m.y(), p.position_m.z(),
                         p.rotvec_rad.x(), p.rotvec_rad.y(), p.rotvec_rad.z()};
    put_vec6(out, v);
  } else if (n == "tcp_offset") {
    // The simulated arm's TCP is its flange (the sensor frame at an identity mount).
    const double v[6] = {0, 0, 0, 0, 0, 0};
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
    // bit 0 normal, 1 reduced, 2 protective stop, 5 safeguard stop, 7 robot e-stop, 9 fault.
    std::uint32_t b = 0;
    if (smode == kSafetyNormal) b = 1U;
    if (smode == kSafetyReduced) b = 1U << 1;
    if (smode == kSafetyProtective) b = 1U << 2;
    if (smode == kSafetySafeguard) b = 1U << 5;
    if (smode == kSafetyEstop) b = 1U << 7;
    if (smode == kSafetyFault) b = 1U << 9;
    rtde::put_u32(out, b);
  } else if (n == "robot_status_bits") {
    rtde::put_u32(out, (robot_mode_.load() >= 4 ? 1U : 0U) | (program_running_.load() ? 2U : 0U));
  } else if (n == "runtime_state") {
    rtde::put_u32(out, program_running_.load() ? 2U : 1U);
  } else if (n == "actual_digital_input_bits") {
    rtde::put_u64(out, digital_in_.load());
  } else if (n == "output_bit_registers0_to_31" || n == "output_bit_registers32_to_63") {
    rtde::put_u32(out, 0);
  } else if (reg_index(n, "output_int_register_", i)) {
    rtde::put_u32(out, static_cast<std::uint32_t>(out_int_[static_cast<std::size_t>(i)]));
  } else if (reg_index(n, "output_double_register_", i)) {
    rtde::put_f64(out, out_double_[static_cast<std::size_t>(i)]);
  } else if (reg_index(n, "input_int_register_", i)) {
    rtde::put_u32(out, static_cast<std::uint32_t>(
                           in_int_[static_cast<std::size_t>(i)].load(std::memory_order_relaxed)));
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
    in_int_[static_cast<std::size_t>(i)].store(static_cast<std::int32_t>(rtde::get_u32(in)),
                                               std::memory_order_relaxed);
  } else if (reg_index(n, "input_double_register_", i)) {
    in_double_[static_cast<std::size_t>(i)] = rtde::get_f64(in);
  }
}

void SimRobot::write_command(std::int32_t cmd, std::int32_t seq, std::int32_t token,
                             const double p[8]) noexcept {
  in_int_[regs::kCommand].store(cmd, std::memory_order_relaxed);
  in_int_[regs::kCommandSeq].store(seq, std::memory_order_relaxed);
  in_int_[regs::kSessionToken].store(token, std::memory_order_relaxed);
  for (int i = 0; i < regs::kParamCount; ++i) in_double_[regs::kParam0 + i] = p[i];
}

bool SimRobot::set_freedrive_tilt(const common::Vec3& rv) noexcept {
  if (program_running_.load()) return false;
  tilt_seq_.fetch_add(1, std::memory_order_acq_rel);
  for (int i = 0; i < 3; ++i) tilt_[i].store(rv[i], std::memory_order_relaxed);
  tilt_seq_.fetch_add(1, std::memory_order_acq_rel);
  return true;
}

Eigen::Matrix3d SimRobot::tilt() const noexcept {
  common::Vec3 rv;
  for (;;) {
    const std::uint32_t a = tilt_seq_.load(std::memory_order_acquire);
    for (int i = 0; i < 3; ++i) rv[i] = tilt_[i].load(std::memory_order_relaxed);
    if ((a & 1U) == 0 && tilt_seq_.load(std::memory_order_acquire) == a) break;
  }
  const double angle = rv.norm();
  if (angle < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rv / angle).toRotationMatrix();
}

common::Pose SimRobot::reported_pose() const noexcept {
  auto pose = plant_.arm().pose();
  if (tilt_seq_.load(std::memory_order_acquire) != 0) {
    const Eigen::AngleAxisd aa(tilt() * tool_rotation(plant_.arm().wrist()));
    pose.rotvec_rad = aa.axis() * aa.angle();
  }
  return pose;
}

void SimRobot::fill_state(ur::RobotState& s) const noexcept {
  const auto& arm = plant_.arm();
  s.timestamp = t_.load();
  const auto pose = reported_pose();
  for (int i = 0; i < 3; ++i) {
    s.tcp_pose[i] = pose.position_m[i];
    s.tcp_pose[i + 3] = pose.rotvec_rad[i];
    s.tcp_speed[i] = arm.velocity()[i];
    s.tcp_speed[i + 3] = 0;
  }
  s.tcp_speed[5] = arm.wrist_speed();
  const auto q = arm.joints();
  for (int i = 0; i < 6; ++i) s.q[i] = q[i];
  s.robot_mode = robot_mode_.load();
  s.safety_mode = safety_mode_.load();
  s.robot_status_bits = (s.robot_mode >= 4 ? 1U : 0U) | (program_running_.load() ? 2U : 0U);
  s.runtime_state = program_running_.load() ? 2U : 1U;
  for (int i = 0; i < 8; ++i) {
    s.out_int[i] = out_int_[24 + static_cast<std::size_t>(i)];
    s.out_double[i] = out_double_[24 + static_cast<std::size_t>(i)];
  }
  s.in_token = in_int_[regs::kSessionToken].load(std::memory_order_relaxed);
  s.digital_in = digital_in_.load();
  ++s.packages;
}

void SimRobot::request_food(const std::string& food, std::uint64_t seed, double gap_m) {
  const std::lock_guard<std::mutex> lock(food_mu_);
  pending_food_ = food;
  pending_seed_ = seed;
  pending_gap_ = gap_m;
  food_pending_.store(true, std::memory_order_release);
}

bool SimRobot::can_run() const noexcept {
  const auto s = safety_mode_.load();
  return robot_mode_.load() == kModeRunning && (s == kSafetyNormal || s == kSafetyReduced);
}

std::string SimRobot::request_program(const ProgramModel& m) {
  if (robot_mode_.load() != kModeRunning) {
    return "the robot is not RUNNING (robot mode " + std::to_string(robot_mode_.load()) +
           "): power it on and release the brakes";
  }
  if (!can_run()) return "safety mode " + std::to_string(safety_mode_.load()) + ": not NORMAL";
  const std::lock_guard<std::mutex> lock(prog_mu_);
  pending_prog_ = m;
  last_prog_ = m;
  have_last_prog_ = true;
  prog_pending_.store(true, std::memory_order_release);
  return "";
}

bool SimRobot::replay_program() {
  const std::lock_guard<std::mutex> lock(prog_mu_);
  if (!have_last_prog_ || !can_run()) return false;
  pending_prog_ = last_prog_;
  prog_pending_.store(true, std::memory_order_release);
  return true;
}

std::string SimRobot::program_name() const {
  auto& mu = const_cast<std::mutex&>(prog_mu_);
  const std::lock_guard<std::mutex> lock(mu);
  return last_prog_.name;
}

void SimRobot::set_digital_input(int bit, bool on) noexcept {
  if (bit < 0 || bit > 31) return;
  if (on) {
    digital_in_.fetch_or(1U << bit);
  } else {
    digital_in_.fetch_and(~(1U << bit));
  }
}

void SimRobot::inject_safety(SafetyEvent e) noexcept {
  switch (e) {
    case SafetyEvent::kProtectiveStop:
      pstop_at_.store(t_.load());
      return;  // applied by cycle(), with its time stamp
    case SafetyEvent::kSafeguardStop:
      safety_mode_.store(kSafetySafeguard);
      break;
    case SafetyEvent::kReducedMode:
      safety_mode_.store(kSafetyReduced);
      return;  // motion continues under reduced limits
    case SafetyEvent::kEmergencyStop:
      safety_mode_.store(kSafetyEstop);
      break;
    case SafetyEvent::kSafetyFault:
      safety_mode_.store(kSafetyFault);
      break;
  }
  stop_req_.store(true);
}

void SimRobot::clear_safety(SafetyEvent e) noexcept {
  const auto s = safety_mode_.load();
  switch (e) {
    case SafetyEvent::kProtectiveStop:
      unlock_.store(true);
      break;
    case SafetyEvent::kSafeguardStop:
      if (s == kSafetySafeguard) safety_mode_.store(kSafetyNormal);
      break;
    case SafetyEvent::kReducedMode:
      if (s == kSafetyReduced) safety_mode_.store(kSafetyNormal);
      break;
    case SafetyEvent::kEmergencyStop:
      if (s == kSafetyEstop) {
        safety_mode_.store(kSafetyNormal);
        robot_mode_.store(kModePowerOff);  // released: power on and brake release again
      }
      break;
    case SafetyEvent::kSafetyFault:
      if (s == kSafetyFault) {
        safety_mode_.store(kSafetyNormal);
        robot_mode_.store(kModePowerOff);  // "restart safety" leaves the arm powered off
      }
      break;
  }
}

void SimRobot::end_program(bool by_watchdog) noexcept {
  if (!program_running_.load()) return;
  program_running_.store(false);
  token_seen_.store(false);
  watchdog_armed_ = false;
  move_active_ = false;
  pending_after_stop_ = false;
  busy_until_ = -1;
  stopping_ = false;
  out_int_[regs::kState] = regs::kStateNotRunning;
  plant_.arm().command_stop(10.0);
  if (by_watchdog) watchdog_stops_.fetch_add(1);
  stops_.fetch_add(1);
}

void SimRobot::run_program(double t) noexcept {
  auto& arm = plant_.arm();
  const std::int32_t seq = in_int_[regs::kCommandSeq].load(std::memory_order_relaxed);
  const std::int32_t cmd = in_int_[regs::kCommand].load(std::memory_order_relaxed);
  const double* p = &in_double_[regs::kParam0];

  if (prog_.token_rule) {
    const std::int32_t token = in_int_[regs::kSessionToken].load(std::memory_order_relaxed);
    if (!token_seen_.load()) {
      if (token != prog_.token) {
        out_int_[regs::kState] = regs::kStateWaiting;  // nothing moves before the token
        return;
      }
      // The token: arm the watchdog (inputs are streaming), take the current sequence as seen.
      token_seen_.store(true);
      watchdog_armed_ = true;
      last_input_t_ = t;
      last_seq_ = seq;
      out_int_[regs::kAckSeq] = seq;
      out_int_[regs::kState] = regs::kStateReady;
      return;
    }
    if (token != prog_.token) {
      end_program(false);  // another session took the registers: stop and end
      return;
    }
  }

  // Inside a blocking call of the main loop: registers are not read.
  if (stopping_) {
    if (arm.velocity().norm() > 1e-6 || arm.wrist_speed() != 0.0) return;
    stopping_ = false;
  }
  if (t < busy_until_) return;
  if (move_active_ && prog_.moves_block) {
    if (!arm.motion_done()) return;  // movel/movej in the main loop: it ends first
  }

  if (seq != last_seq_ || pending_after_stop_) {
    if (move_active_ && !prog_.moves_block) {
      // kill the motion thread, then stop (stopl with the command's deceleration for a stop).
      move_active_ = false;
      arm.command_stop(cmd == regs::kCmdStop && p[0] > 0 ? p[0] : prog_.stop_decel_mps2);
      stopping_ = true;
      if (cmd != regs::kCmdStop) {
        pending_after_stop_ = true;  // executed once the arm is at rest
        return;
      }
    }
    pending_after_stop_ = false;
    last_seq_ = seq;
    switch (cmd) {
      case regs::kCmdStop:
        arm.command_stop(p[0] > 0 ? p[0] : 10.0);
        stopping_ = true;
        move_active_ = false;
        out_int_[regs::kState] = regs::kStateStopped;
        break;
      case regs::kCmdMoveL:
        if (std::abs(p[1] - slice_y_) > 5e-4) {
          // Another position along the food: a fresh cross-section (new heterogeneity, no crack).
          plant_.start_slice(++cross_sections_);
          slice_y_ = p[1];
        }
        arm.command_move(common::Vec3(p[0], p[1], p[2]), p[3], p[4]);
        move_active_ = true;
        out_int_[regs::kMotionDone] = 0;
        out_int_[regs::kState] = regs::kStateMoving;
        break;
      case regs::kCmdMoveWrist:
        if (arm.command_wrist(p[0])) {
          move_active_ = true;
          out_int_[regs::kMotionDone] = 0;
          out_int_[regs::kState] = regs::kStateMoving;
        }
        break;
      default:
        break;
    }
    out_int_[regs::kAckSeq] = seq;
  }
  if (cmd == regs::kCmdSpeedL && !move_active_ && !stopping_) {
    // speedl(v, a, t): follows the newest value; returns after t.
    arm.command_velocity(common::Vec3(p[0], p[1], p[2]), p[3]);
    out_int_[regs::kState] = regs::kStateMoving;
    busy_until_ = t + prog_.speedl_block_s - 1e-9;
  }
  if (move_active_ && arm.motion_done()) {
    move_active_ = false;
    out_int_[regs::kMotionDone] = 1;
    out_int_[regs::kState] = regs::kStateReady;
  }
}

void SimRobot::cycle(double t, bool inputs_seen) {
  // Release, not sequentially consistent: a locked exchange per cycle for a clock that readers
  // only need to see whole. The request flags below are read before they are exchanged, so a
  // cycle without a request executes no locked instruction.
  t_.store(t, std::memory_order_release);
  auto& arm = plant_.arm();
  // Requests from other threads: the flag first, so a cycle without one touches no mutex.
  if (food_pending_.load(std::memory_order_acquire)) {
    std::unique_lock<std::mutex> lock(food_mu_, std::try_to_lock);
    if (lock.owns_lock() && !pending_food_.empty()) {
      plant_.load_food(pending_food_, pending_seed_, true);
      arm.command_stop(10.0);
      plant_.place_edge_above_food(pending_gap_);
      pending_food_.clear();
      slice_y_ = arm.position().y();
      cross_sections_ = 0;
      publish_geometry();
      foods_loaded_.fetch_add(1);
      food_pending_.store(false, std::memory_order_release);
    }
  }
  // Protective stop: injected, then held until unlocked.
  const double ps = pstop_at_.load();
  if (ps >= 0 && t >= ps && safety_mode_.load() != kSafetyProtective) {
    safety_mode_.store(kSafetyProtective);
    pstop_time_.store(t);
    pstop_at_.store(-1);
    stop_req_.store(true);
  }
  if (unlock_.load() && unlock_.exchange(false) && safety_mode_.load() == kSafetyProtective)
    safety_mode_.store(kSafetyNormal);
  if (robot_mode_.load() != kModeRunning) stop_req_.store(true);
  if (stop_req_.load() && stop_req_.exchange(false)) end_program(false);

  // A new program replaces the running one.
  if (prog_pending_.load(std::memory_order_acquire)) {
    std::unique_lock<std::mutex> lock(prog_mu_, std::try_to_lock);
    if (lock.owns_lock() && pending_prog_) {
      end_program(false);
      if (can_run()) {
        prog_ = *pending_prog_;
        watchdog_s_.store(prog_.watchdog_s, std::memory_order_relaxed);
        program_running_.store(true);
        token_seen_.store(false);
        // A program without the token rule arms its watchdog at its first line.
        watchdog_armed_ = !prog_.token_rule;
        last_input_t_ = t;
        last_seq_ =
            prog_.token_rule ? 0 : in_int_[regs::kCommandSeq].load(std::memory_order_relaxed);
        move_active_ = false;
        busy_until_ = -1;
        stopping_ = false;
        pending_after_stop_ = false;
        out_int_[regs::kState] = prog_.token_rule ? regs::kStateWaiting : regs::kStateReady;
        out_int_[regs::kAckSeq] = 0;
        out_int_[regs::kMotionDone] = 1;
        out_int_[regs::kProgramToken] = prog_.token;
        starts_.fetch_add(1);
      }
      pending_prog_.reset();
      prog_pending_.store(false, std::memory_order_release);
    }
  }

  if (program_running_.load()) {
    if (inputs_seen) last_input_t_ = t;
    // The program's RTDE input watchdog (action "stop"): a silent client stops the program,
    // and with it the arm. The program must be sent again (robocutd's reset does).
    if (watchdog_armed_ && t - last_input_t_ > prog_.watchdog_s) {
      end_program(true);
    } else {
      run_program(t);
    }
  } else {
    out_int_[regs::kState] = regs::kStateNotRunning;
    arm.command_stop(10.0);
  }
  if (safety_mode_.load() != kSafetyNormal && safety_mode_.load() != kSafetyReduced)
    arm.command_stop(10.0);
  // Two 1 kHz physics steps per 2 ms controller cycle.
  plant_.step();
  readings_[0] = plant_.sensor_reading();
  plant_.step();
  readings_[1] = plant_.sensor_reading();
  if (const double push = push_fy_.load(std::memory_order_relaxed); push != 0) {
    // A lateral push on the blade (base frame), seen by the sensor in its own frame.
    const common::Vec3 f =
        tool_rotation(plant_.arm().wrist()).transpose() * common::Vec3(0, -push, 0);
    for (auto& r : readings_) r.force_n += f;
  }
  if (tilt_seq_.load(std::memory_order_acquire) != 0) {
    // Tilted in freedrive: the load hangs at the new orientation (the reading's gravity part
    // swapped; nothing touches the knife while the operator holds it up).
    const auto& sen = plant_.sensor();
    const Eigen::Matrix3d r = tool_rotation(plant_.arm().wrist());
    const common::Wrench now = sen.to_sensor_axes(sen.gravity_wrench_at(tilt() * r));
    const common::Wrench was = sen.to_sensor_axes(sen.gravity_wrench_at(r));
    for (auto& rd : readings_) {
      rd.force_n += now.force_n - was.force_n;
      rd.torque_nm += now.torque_nm - was.torque_nm;
    }
  }
  if (publish_counts_) {
    std::array<std::int32_t, 6> c{};
    bool sat = false;
    plant_.sensor().to_counts(readings_[1], c.data(), sat);
    counts_.write(c);
  }
}

}  // namespace robocut::sim
