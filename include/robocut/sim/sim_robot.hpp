// The simulated UR5e behind the RTDE server: the plant's arm, the controller's fields, its safety
// states, and what the uploaded control program does with the register map. The program is not
// interpreted: its model (sim/program_model.hpp, read from its text) says how it treats the
// registers, and cycle() executes exactly that contract with the program's own timing
// (docs/protocols.md, "the control program's contract"):
//  - input registers keep their values when a client dies (as on the controller);
//  - a program with the token rule waits, moving nothing, until input_int_register_26 holds its
//    SESSION_TOKEN; it arms its RTDE input watchdog then; another token stops the arm and ends
//    the program; a program without the rule obeys whatever the registers hold and its watchdog
//    runs from its start;
//  - a new command sequence number is a new command: it kills a move in progress (then stops
//    with STOP_DECEL) when moves run in a thread, and waits for the move to end when they run in
//    the main loop; stopl blocks the loop until the arm is at rest; speedl returns after its t;
//  - the watchdog (action "stop") ends the program and stops the arm.
// Runs in the RTDE server's thread; the knobs and the primary/dashboard side come from others.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

#include "robocut/rt/latest_slot.hpp"
#include "robocut/sim/plant.hpp"
#include "robocut/sim/program_model.hpp"
#include "robocut/sim/rtde_server.hpp"
#include "robocut/ur/robot_state.hpp"

namespace robocut::sim {

/// Safety events the simulated controller can be put through (tests, sim_fault).
enum class SafetyEvent {
  kProtectiveStop,  ///< safety mode 3: the dashboard unlocks it after 5 s
  kSafeguardStop,   ///< 5: held until the safeguard is reset (clear)
  kReducedMode,     ///< 2: motion allowed, reduced limits; held until cleared
  kEmergencyStop,   ///< 7: arm powered off; clear = button released (robot then POWER_OFF)
  kSafetyFault,     ///< 9: held until "restart safety" (robot then POWER_OFF)
};

class SimRobot final : public RtdeBackend {
 public:
  explicit SimRobot(Plant& plant);

  bool output_type(std::string_view name, ur::rtde::FieldType& t) const override;
  void output_value(std::string_view name, std::uint8_t* out) const override;
  bool input_type(std::string_view name, ur::rtde::FieldType& t) const override;
  void input_value(std::string_view name, const std::uint8_t* in) override;
  void cycle(double t_s, bool inputs_seen) override;

  // ---- lockstep fast path (the same registers and fields as over RTDE, without the names)
  /// What an RTDE client's command package writes: command, sequence, token, parameters.
  void write_command(std::int32_t cmd, std::int32_t seq, std::int32_t token,
                     const double p[8]) noexcept;
  /// What the default output recipe would carry, into `s` (received_ns left to the caller).
  void fill_state(ur::RobotState& s) const noexcept;
  /// The raw sensor readings of the last cycle's two 1 kHz physics steps (oldest first).
  [[nodiscard]] const common::Wrench& step_reading(int i) const noexcept { return readings_[i]; }

  // ---- program (primary interface / dashboard side)
  /// A program that compiled arrived: it replaces the running one at the next cycle, as on the
  /// controller. Returns the reason it cannot start ("" if it will): robot not RUNNING, a safety
  /// stop.
  std::string request_program(const ProgramModel& m);
  /// Dashboard `play`: the last program again (false if none or the robot cannot run it).
  bool replay_program();
  /// Dashboard `stop` / `pause`, pendant, power off.
  void stop_program() noexcept { stop_req_.store(true); }
  [[nodiscard]] bool program_running() const noexcept { return program_running_.load(); }
  /// Program starts and stops so far (the primary server turns them into key messages), and the
  /// name of the program.
  [[nodiscard]] std::uint64_t program_starts() const noexcept { return starts_.load(); }
  [[nodiscard]] std::uint64_t program_stops() const noexcept { return stops_.load(); }
  [[nodiscard]] std::string program_name() const;
  /// Times the program's input watchdog stopped the program.
  [[nodiscard]] std::uint64_t watchdog_stops() const noexcept { return watchdog_stops_.load(); }
  /// The running program obeys its token (it has read it): commands are executed.
  [[nodiscard]] bool token_seen() const noexcept { return token_seen_.load(); }

  // ---- safety
  /// Fault knob: a protective stop (arm halted, safety mode 3) at controller time `t_s`.
  void protective_stop_at(double t_s) noexcept { pstop_at_.store(t_s); }
  /// Dashboard side: clear the protective stop (after the 5 s rule was checked there).
  void unlock_protective_stop() noexcept { unlock_.store(true); }
  /// Put the controller in a safety state now (the arm stops and the program ends, except in
  /// reduced mode); clear_safety() leaves it (e-stop and fault leave the arm POWER_OFF).
  void inject_safety(SafetyEvent e) noexcept;
  void clear_safety(SafetyEvent e) noexcept;
  [[nodiscard]] std::int32_t safety_mode() const noexcept { return safety_mode_.load(); }
  [[nodiscard]] double protective_stop_time() const noexcept { return pstop_time_.load(); }
  [[nodiscard]] double time_s() const noexcept { return t_.load(); }
  /// Robot mode as RTDE reports it (3 POWER_OFF, 5 IDLE, 7 RUNNING); the dashboard changes it.
  void set_robot_mode(std::int32_t m) noexcept { robot_mode_.store(m); }
  [[nodiscard]] std::int32_t robot_mode() const noexcept { return robot_mode_.load(); }
  /// Digital input bits (actual_digital_input_bits): a button wired to the controller.
  void set_digital_input(int bit, bool on) noexcept;
  /// A lateral push on the blade along the base y axis [N] (0: none), in the sensor's readings
  /// from the next cycle: what a hand or a jammed food does to the knife.
  void set_lateral_push(double fy_n) noexcept { push_fy_.store(fy_n, std::memory_order_relaxed); }
  /// The operator turns the tool by hand in freedrive: the tool orientation becomes
  /// rotvec(tilt) * the arm's, in the reported pose and in the load on the sensor, from the next
  /// cycle; a zero vector puts it back. Refused (false) while a program runs: freedrive needs
  /// the arm released, as on the real controller.
  bool set_freedrive_tilt(const common::Vec3& rotvec_rad) noexcept;

  // ---- cell
  /// Put another food in the vise (sample `seed`), applied at the next cycle on the server
  /// thread; the knife is placed `gap_m` above it.
  void request_food(const std::string& food, std::uint64_t seed, double gap_m = 0.02);
  /// Cell geometry, published by the server thread (construction and every food change): the
  /// height of the top of the food, and each knife's edge offset from the TCP (base frame, that
  /// knife down). The board top is z = 0.
  [[nodiscard]] double food_top_z_m() const noexcept { return food_top_.load(); }
  [[nodiscard]] common::Vec3 edge_offset(KnifeId k) const noexcept;
  /// TCP height at which the down knife's edge touches the board.
  [[nodiscard]] double board_tcp_z_m() const noexcept { return board_tcp_.load(); }
  /// Number of foods loaded by request_food() so far.
  [[nodiscard]] int foods_loaded() const noexcept { return foods_loaded_.load(); }
  /// The RTDE input watchdog period of the last program started [s] (its rtde_set_watchdog).
  [[nodiscard]] double watchdog_period_s() const noexcept {
    return watchdog_s_.load(std::memory_order_relaxed);
  }
  /// The sensor reading in counts, for the Net F/T server (written every cycle unless turned off).
  [[nodiscard]] const rt::LatestSlot<std::array<std::int32_t, 6>>& sensor_counts() const noexcept {
    return counts_;
  }
  /// Whether cycle() converts the reading to counts for sensor_counts() (on by default). The
  /// lockstep I/O takes the readings directly (step_reading) and turns it off: set it before the
  /// first cycle, from the thread that runs them.
  void set_publish_counts(bool on) noexcept { publish_counts_ = on; }

 private:
  void end_program(bool by_watchdog) noexcept;
  void run_program(double t) noexcept;
  bool can_run() const noexcept;
  void publish_geometry() noexcept;

  Plant& plant_;
  // Input integer registers: also read by tests from their own thread (relaxed atomics).
  std::array<std::atomic<std::int32_t>, 48> in_int_{};
  std::array<double, 48> in_double_{};
  std::array<std::int32_t, 48> out_int_{};
  std::array<double, 48> out_double_{};

  // The running program (server thread).
  ProgramModel prog_;
  std::int32_t last_seq_ = 0;
  double last_input_t_ = 0;
  bool watchdog_armed_ = false;
  double busy_until_ = -1;           // the main loop is inside a blocking call until then
  bool stopping_ = false;            // ... which is a stop: busy until the arm is at rest
  bool move_active_ = false;         // a move runs (in the motion thread or the main loop)
  bool pending_after_stop_ = false;  // a new command waits for the killed move's stop
  std::atomic<bool> token_seen_{false};

  // Handed over from other threads.
  std::mutex prog_mu_;  // request_program()/replay_program() vs cycle(); cycle() only try-locks
  std::optional<ProgramModel> pending_prog_;
  std::atomic<bool> prog_pending_{false};
  ProgramModel last_prog_;
  bool have_last_prog_ = false;
  std::atomic<bool> stop_req_{false};
  std::atomic<bool> program_running_{false};
  std::atomic<std::uint64_t> starts_{0}, stops_{0}, watchdog_stops_{0};

  std::atomic<double> pstop_at_{-1};
  std::atomic<double> pstop_time_{-1};
  std::atomic<bool> unlock_{false};
  std::atomic<std::int32_t> safety_mode_{1};
  std::atomic<double> t_{0};
  std::atomic<double> watchdog_s_{1.0 / ur::regs::kDefaultWatchdogHz};  // the program's period
  std::atomic<std::int32_t> robot_mode_{7};
  std::atomic<std::uint32_t> digital_in_{0};
  rt::LatestSlot<std::array<std::int32_t, 6>> counts_;
  bool publish_counts_ = true;
  common::Wrench readings_[2];
  // A move to another position along the food (y) meets a fresh cross-section: the plant is 2-D.
  double slice_y_ = 0;
  int cross_sections_ = 0;
  std::mutex food_mu_;  // request_food() vs cycle(); cycle() only try-locks
  std::string pending_food_;
  std::atomic<bool> food_pending_{false};
  std::uint64_t pending_seed_ = 0;
  double pending_gap_ = 0.02;
  std::atomic<int> foods_loaded_{0};
  std::atomic<double> push_fy_{0.0};
  // Freedrive tilt (rotation vector) behind a sequence counter: odd while it is being written.
  std::atomic<std::uint32_t> tilt_seq_{0};
  std::atomic<double> tilt_[3]{};
  [[nodiscard]] Eigen::Matrix3d tilt() const noexcept;
  /// The arm's TCP pose with the freedrive tilt (what RTDE reports).
  [[nodiscard]] common::Pose reported_pose() const noexcept;
  std::atomic<double> food_top_{0}, board_tcp_{0};
  std::atomic<double> edge_[2][3]{};
};

}  // namespace robocut::sim
