// The control step's I/O against the simulated UR5e on a virtual clock: the lockstep driver of
// training, evaluation, the tools and the tests. The command goes into the simulated
// controller's registers exactly as over RTDE (the same packing, the session token), the
// controller runs the shipped control program's contract with that program's own timing
// (sim::SimRobot, sim/program_model.hpp), and the state comes back through the same decoding as
// the daemon's (ur/command_map.hpp). The sensor's raw readings (1 kHz, two per 2 ms cycle) pass
// the conditioning stage every F/T source uses (ft/conditioner.hpp). No sockets, no sleeps.
//
// advance() runs between control ticks, outside any real-time section; the ControlIo members
// allocate nothing.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>

#include "robocut/common/config.hpp"
#include "robocut/control/control_io.hpp"
#include "robocut/control/sequencer.hpp"
#include "robocut/ft/conditioner.hpp"
#include "robocut/sim/plant.hpp"
#include "robocut/sim/sim_robot.hpp"
#include "robocut/ur/command_map.hpp"

namespace robocut::sim {

struct LockstepOptions {
  std::uint64_t seed = 1;           ///< food sample, heterogeneity, sensor noise
  bool randomise = true;            ///< per-sample variability
  KnifeId knife = KnifeId::kFruit;  ///< the knife down at the start
  double start_gap_m = 0.02;        ///< the edge this far above the food at the start
  PlantConfig plant;
};

class LockstepIo : public control::ControlIo {
 public:
  LockstepIo(const FoodLibrary& foods, const KnifeLibrary& knives, const common::Config& cfg,
             const std::string& food, const LockstepOptions& opt = {});

  // ---- ControlIo (the control step's side)
  bool rt_robot(common::RobotFeedback& f) noexcept override;
  [[nodiscard]] bool rt_robot_connected() const noexcept override { return connected_; }
  bool rt_command(const common::MotionCommand& c) noexcept override;
  bool rt_safe_stop(double decel_mps2) noexcept override;
  bool rt_next_ft(ft::FtSample& s) noexcept override;
  void rt_tare(int samples) noexcept override { cond_.request_tare(samples); }

  // ---- the driver's side
  /// Run the controller for `dt_s` of controller time (whole 2 ms cycles).
  void advance(double dt_s) noexcept;
  [[nodiscard]] common::TimeNs now_ns() const noexcept { return now_ns_; }
  /// Upload the shipped control program with this I/O's session token (what the daemon does at
  /// start-up and in recovery; the simulated controller compiles it as the real one does).
  void start_program();
  /// The sequencer's cell geometry for this food and mount.
  [[nodiscard]] control::SequencerConfig sequencer_config(const common::Config& cfg) const;
  [[nodiscard]] double ft_rate_hz() const noexcept { return 1.0 / plant_.dt(); }
  [[nodiscard]] std::int32_t session_token() const noexcept { return token_; }
  Plant& plant() noexcept { return plant_; }
  [[nodiscard]] const Plant& plant() const noexcept { return plant_; }
  SimRobot& robot() noexcept { return robot_; }

  // ---- fault knobs
  void set_connected(bool on) noexcept { connected_ = on; }
  /// The F/T stream stops (no samples).
  void set_sensor_silent(bool on) noexcept { silent_ = on; }
  /// The controller gets no input packages (a stalled control loop, as the controller sees it).
  void set_inputs_silent(bool on) noexcept { inputs_silent_ = on; }
  /// Every n-th robot read fails as a torn latest-value read does (0: never).
  void set_robot_read_miss_every(int n) noexcept { miss_every_ = n; }
  /// The robot keeps moving but no new state is published (a stalled receive thread).
  void set_robot_state_frozen(bool on) noexcept { frozen_ = on; }
  /// A lateral push on the knife (base frame, [N]) added to the contact force.
  void set_lateral_push(double fy_n) noexcept { robot_.set_lateral_push(fy_n); }

  /// Commands the I/O passed to the controller (test and tool statistics).
  [[nodiscard]] std::uint64_t sent() const noexcept { return sent_; }
  [[nodiscard]] std::int32_t last_command() const noexcept { return reg_.cmd; }
  [[nodiscard]] const double* last_params() const noexcept { return reg_.p; }

 private:
  void read_state() noexcept;

  Plant plant_;
  SimRobot robot_;
  ft::Conditioner cond_;
  std::int32_t token_;
  double stop_decel_;
  double watchdog_hz_;
  ur::RegisterCommand reg_;
  std::int32_t seq_ = 0;
  bool written_ = false;  // a package reached the registers at least once
  ur::RobotState state_{};
  bool have_ = false;
  bool connected_ = true, silent_ = false, frozen_ = false, inputs_silent_ = false;
  int miss_every_ = 0;
  std::uint64_t reads_ = 0, sent_ = 0;
  common::TimeNs now_ns_ = 1'000'000'000;
  // The sensor's orientation, recomputed only when wrist 3 turns (it does so for a knife switch).
  double r_q6_ = std::numeric_limits<double>::quiet_NaN();
  Eigen::Matrix3d r_bs_ = Eigen::Matrix3d::Identity();
  std::array<ft::FtSample, 64> ring_{};
  std::size_t head_ = 0, tail_ = 0;
  std::uint32_t ft_seq_ = 0;
};

}  // namespace robocut::sim
