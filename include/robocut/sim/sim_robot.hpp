// The simulated UR5e behind the RTDE server: the plant's arm, the controller's fields, and what
// the control program (firmware_cfg/robocut_control.script) does with the register map, executed
// directly (the simulator does not interpret URScript). Runs in the RTDE server's thread.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>

#include "robocut/rt/latest_slot.hpp"
#include "robocut/sim/plant.hpp"
#include "robocut/sim/rtde_server.hpp"

namespace robocut::sim {

class SimRobot final : public RtdeBackend {
 public:
  explicit SimRobot(Plant& plant);

  bool output_type(std::string_view name, ur::rtde::FieldType& t) const override;
  void output_value(std::string_view name, std::uint8_t* out) const override;
  bool input_type(std::string_view name, ur::rtde::FieldType& t) const override;
  void input_value(std::string_view name, const std::uint8_t* in) override;
  void cycle(double t_s, bool inputs_seen) override;

  /// Fault knob: a protective stop (arm halted, safety mode 3) at controller time `t_s`.
  void protective_stop_at(double t_s) noexcept { pstop_at_.store(t_s); }
  /// Dashboard side: clear the protective stop (after the 5 s rule was checked there).
  void unlock_protective_stop() noexcept { unlock_.store(true); }
  void set_program_running(bool on) noexcept { program_running_.store(on); }
  [[nodiscard]] bool program_running() const noexcept { return program_running_.load(); }
  /// Times the program's input watchdog stopped the program.
  [[nodiscard]] std::uint64_t watchdog_stops() const noexcept { return watchdog_stops_.load(); }
  [[nodiscard]] std::int32_t safety_mode() const noexcept { return safety_mode_.load(); }
  [[nodiscard]] double protective_stop_time() const noexcept { return pstop_time_.load(); }
  [[nodiscard]] double time_s() const noexcept { return t_.load(); }
  /// Robot mode as RTDE reports it (3 POWER_OFF, 5 IDLE, 7 RUNNING); the dashboard changes it.
  void set_robot_mode(std::int32_t m) noexcept { robot_mode_.store(m); }
  [[nodiscard]] std::int32_t robot_mode() const noexcept { return robot_mode_.load(); }
  /// Put another food in the vise (sample `seed`), applied at the next cycle on the server
  /// thread; the knife is placed `gap_m` above it.
  void request_food(const std::string& food, std::uint64_t seed, double gap_m = 0.02);
  /// Cell geometry for the sequencer, published by the server thread (construction and every
  /// food change): height of the top of the food and the TCP height at which the down knife's edge
  /// touches the board.
  [[nodiscard]] double food_top_z_m() const noexcept { return food_top_.load(); }
  [[nodiscard]] double board_tcp_z_m() const noexcept { return board_tcp_.load(); }
  /// Number of foods loaded by request_food() so far.
  [[nodiscard]] int foods_loaded() const noexcept { return foods_loaded_.load(); }
  /// The sensor reading in counts, for the Net F/T server (written every cycle).
  [[nodiscard]] const rt::LatestSlot<std::array<std::int32_t, 6>>& sensor_counts() const noexcept {
    return counts_;
  }

 private:
  Plant& plant_;
  std::array<std::int32_t, 48> in_int_{};
  std::array<double, 48> in_double_{};
  std::array<std::int32_t, 48> out_int_{};
  std::array<double, 48> out_double_{};
  std::int32_t last_seq_ = 0;
  double last_input_t_ = 0;
  bool watchdog_armed_ = false;
  std::atomic<double> pstop_at_{-1};
  std::atomic<double> pstop_time_{-1};
  std::atomic<bool> unlock_{false};
  std::atomic<bool> program_running_{true};
  std::atomic<std::uint64_t> watchdog_stops_{0};
  std::atomic<std::int32_t> safety_mode_{1};
  std::atomic<double> t_{0};
  std::atomic<std::int32_t> robot_mode_{7};
  rt::LatestSlot<std::array<std::int32_t, 6>> counts_;
  // A move to another position along the food (y) meets a fresh cross-section: the plant is 2-D.
  double slice_y_ = 0;
  int cross_sections_ = 0;
  std::mutex food_mu_;  // request_food() vs cycle(); cycle() only try-locks
  std::string pending_food_;
  std::uint64_t pending_seed_ = 0;
  double pending_gap_ = 0.02;
  std::atomic<int> foods_loaded_{0};
  std::atomic<double> food_top_{0}, board_tcp_{0};
  void publish_geometry() noexcept;
};

}  // namespace robocut::sim
