// Cut sequencer: the state machine around the low-level controller, plus the safety supervisor.
// One call per control tick, pure and allocation-free: the same object in the daemon (with RTDE
// and the F/T source), in lockstep (with the plant) and in replay.
//
//  Idle -> Approach (move above the food, descend slowly until contact is felt)
//       -> TrialCut (fixed set-points, halted after N samples) -> Retract -> Idle
//       -> Cutting (one slice: episodes of one back-and-forth stroke; set-points may change every
//          policy_decimation-th tick) -> Retract -> Advance (slice thickness along y)
//          -> Approach (next slice) ... -> Done
//  Idle -> KnifeSwitch (wrist 3 by pi, inside the joint range, confirmed by the joint angle)
//  any  -> Fault (stop; retract when the robot itself is healthy) -> reset -> Idle
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include "robocut/common/config.hpp"
#include "robocut/common/fault.hpp"
#include "robocut/common/motion.hpp"
#include "robocut/common/phase.hpp"
#include "robocut/control/cutting_controller.hpp"
#include "robocut/control/safety.hpp"

namespace robocut::control {

/// The cell's built-in geometry (robocut.toml's [cell] when nothing is configured).
inline constexpr common::CellConfig kCellDefaults{};

/// What the sequencer needs. The fields robocut.toml also has take their defaults from the
/// configuration's structs ([cell], [control]; [safety]'s slice time-out is checked against it
/// in a test, SafetyConfig not being a literal type), so a default-built sequencer and one built
/// from a default configuration do the same thing.
struct SequencerConfig {
  /// the down knife's edge above the first slice
  double start_edge_m[3] = {kCellDefaults.start_edge_m[0], kCellDefaults.start_edge_m[1],
                            kCellDefaults.start_edge_m[2]};
  double slice_thickness_m = kCellDefaults.slice_thickness_m;  ///< advance along +y per slice
  /// Fz this far below the free-air baseline is contact ...
  double contact_force_n = kControlDefaults.contact_force_n;
  int contact_ticks = 3;    ///< ... for this many ticks in a row
  int baseline_ticks = 10;  ///< free-air ticks at the start of the descent (the baseline)
  /// Ticks from the start of an approach (where the control step requests a tare) before the
  /// baseline may begin: the tare's samples and the low-pass filter's settling after the zero
  /// steps. `from_config` derives it from [sensor] and [control] (10 at the defaults).
  int tare_settle_ticks = 10;
  double approach_speed_mps = kControlDefaults.approach_speed_mps;  ///< descent to contact
  double move_speed_mps = kCellDefaults.move_speed_mps;             ///< point-to-point moves
  double move_accel_mps2 = kCellDefaults.move_accel_mps2;
  double retract_m = kCellDefaults.retract_m;  ///< lift above the contact height after a slice
  double board_z_m = kCellDefaults.board_z_m;  ///< height of the board's top
  /// Edge of the fruit knife [0] / serrated knife [1] relative to the TCP with it down (base).
  double edge_offset_m[2][3] = {
      {kCellDefaults.edge_offset_m[0][0], kCellDefaults.edge_offset_m[0][1],
       kCellDefaults.edge_offset_m[0][2]},
      {kCellDefaults.edge_offset_m[1][0], kCellDefaults.edge_offset_m[1][1],
       kCellDefaults.edge_offset_m[1][2]}};
  double board_margin_m = 0.0005;  ///< the edge has reached the board within this of it
  /// At the board the knife presses on until the force target is met against it, at most this
  /// long: the paper's "the knife touches the cutting board", and no skin left uncut below.
  double board_dwell_s = 0.25;
  double slice_timeout_s = 20.0;    ///< a slice not through by then ends as "stuck" ([safety])
  double chop_episode_s = 2.0;      ///< episode length when Vs~ = 0 (no strokes to count)
  double episode_timeout_s = 10.0;  ///< an episode (a slow stroke) ends after this (paper: 10 s)
  int policy_decimation = kControlDefaults.policy_decimation;  ///< set-points every Nth tick
  double wrist_speed_rps = 1.0;
  double wrist_tolerance_rad = 0.01;
  double wrist_min_rad = -6.283185307179586, wrist_max_rad = 6.283185307179586;
  double stop_decel_mps2 = kControlDefaults.stop_decel_mps2;

  /// From the configuration: [cell] geometry and moves, the approach and time-out of [control]
  /// and [safety]. A simulated cell overrides the geometry from its plant.
  static SequencerConfig from_config(const common::Config& cfg);
  bool operator==(const SequencerConfig&) const = default;
  /// TCP z at which knife `k`'s edge is at height `edge_z`.
  [[nodiscard]] double tcp_z_for_edge(int k, double edge_z) const noexcept {
    return edge_z - edge_offset_m[k][2];
  }
};

using MotionCommand = common::MotionCommand;

struct SequencerInput {
  common::TimeNs now_ns = 0;
  double fx_n = 0, fz_n = 0;  ///< measured, task frame (pressing down < 0)
  double wrench[6] = {};      ///< all six measured components, task frame (the force limits)
  double tcp_m[3] = {};       ///< TCP position, base frame
  double q6_rad = 0;          ///< wrist 3
  bool motion_done = true;    ///< the last discrete command has finished
  SafetyInput safety;         ///< everything the supervisor checks (stamps, modes, ...)
};

struct SliceStats {
  bool cut = false;       ///< reached the board (false: stuck at the time-out)
  double time_s = 0;      ///< from contact to the board (or to the time-out): time to cut
  double duration_s = 0;  ///< from contact to the end of the slice (the press on the board too)
  double energy_j = 0;    ///< |sum Fx dx| + |sum Fz dz|
  double work_x_j = 0;    ///< E^x = sum Fx dx (measured force, TCP motion)
  double work_z_j = 0;    ///< E^z = sum Fz dz
  double peak_fz_n = 0, peak_fx_n = 0;
  int episodes = 0;
};

struct TrialResult {
  static constexpr int kMaxSamples = 1000;
  int samples = 0;
  std::array<double, kMaxSamples> fx{}, fz{};
  std::array<double, kMaxSamples> z{};  ///< TCP height at each sample, base frame [m]
};

struct SequencerOutput {
  MotionCommand cmd;
  common::Phase phase = common::Phase::kIdle;
  common::Fault fault = common::Fault::kNone;
  ControllerOutput ctrl;  ///< when cutting
  std::int32_t slice = -1;
  std::int32_t episode = 0;
  SetPoints sp_applied{};       ///< the set-points in force
  bool slice_finished = false;  ///< this tick ended a slice (stats in last_slice())
  bool trial_finished = false;  ///< this tick ended a trial cut (samples in trial())
};

/// What the policy sees at a policy tick: the paper's observation [v_x, v_z, f_x, f_z, Fz~, Vs~]
/// plus where in the slice it is.
struct PolicyObservation {
  double vx_mps = 0, vz_mps = 0;  ///< TCP velocity, base frame (up positive), over the last tick
  double fx_n = 0, fz_n = 0;      ///< measured force, task frame (pressing down < 0)
  SetPoints sp;                   ///< the set-points in force
  int slice = 0;                  ///< slice number (1-based)
  int episode = 0;                ///< episodes completed in this slice before this tick
  bool slice_start = false;       ///< first policy tick of the slice
  bool episode_start = false;     ///< first policy tick of an episode (the slice's first too)
};

/// The set-point source while cutting: a fixed policy or the learner. The policy is asked on the
/// first cutting tick, every `policy_decimation` ticks after, and on the first tick of each
/// episode (restarting the count), so a policy step never straddles two episodes: the same steps
/// the reward meter (learn/metrics.hpp) closes.
struct SetPointSource {
  SetPoints fixed{-30.0, 0.0};
  /// Optional: called at every policy tick; may change `sp` (clamped, with a limit flag, by the
  /// controller). Runs on the control thread: RT-safe.
  void (*policy)(void* ctx, const PolicyObservation& obs, SetPoints& sp) = nullptr;
  void* ctx = nullptr;
};

class Sequencer {
 public:
  Sequencer(const SequencerConfig& cfg, const ControllerParams& ctrl, const SafetyLimits& limits,
            double dt_s);

  // Requests (from the command thread through a ring); false if not allowed now.
  bool request_home() noexcept;
  bool request_trial_cut(SetPoints sp, int samples) noexcept;
  bool request_cut(int slices, const SetPointSource& src) noexcept;
  bool request_switch_knife() noexcept;
  void request_stop() noexcept;  ///< immediate safe stop: latches operator_stop
  /// Latch a fault found outside the supervisor's inputs (a connection dropped). RT-safe.
  void rt_latch_fault(common::Fault f) noexcept { safety_.rt_latch(f); }
  bool request_reset() noexcept;  ///< clears a latched fault; false if the cause persists
  /// New cell geometry (another food in the vise): the edge's start above it and the board
  /// height. Only when idle; false otherwise.
  bool set_cell(const double start_edge_m[3], double board_z_m) noexcept;
  [[nodiscard]] const SequencerConfig& config() const noexcept { return cfg_; }

  /// One control tick. RT-safe.
  SequencerOutput rt_tick(const SequencerInput& in) noexcept;

  [[nodiscard]] common::Phase phase() const noexcept { return phase_; }
  [[nodiscard]] const SliceStats& last_slice() const noexcept { return last_slice_; }
  [[nodiscard]] const TrialResult& trial() const noexcept { return trial_; }
  [[nodiscard]] const SafetySupervisor& safety() const noexcept { return safety_; }
  [[nodiscard]] int slices_done() const noexcept { return slices_done_; }
  /// The knife that is down (0 fruit, 1 serrated): the last one seen clearly down.
  [[nodiscard]] int knife() const noexcept { return knife_; }

 private:
  enum class Step : std::uint8_t { kNone, kMoveAbove, kDescend, kWorking, kLift, kAdvance, kTurn };
  void go(common::Phase p, Step s) noexcept {
    phase_ = p;
    step_ = s;
  }
  /// Start looking for contact: a fresh free-air baseline and no contact run (every descent).
  void begin_descent() noexcept {
    step_ = Step::kDescend;
    issued_ = false;
    contact_run_ = 0;
    baseline_n_ = 0;
    baseline_sum_ = 0;
  }
  /// A linear move that brings the down knife's edge to `edge` (base frame).
  MotionCommand move_edge_to(const double edge[3]) noexcept;
  MotionCommand move_tcp_to(const double tcp[3]) noexcept;
  MotionCommand stop_cmd() noexcept;

  SequencerConfig cfg_;
  CuttingController ctrl_;
  SafetySupervisor safety_;
  double dt_;
  common::Phase phase_ = common::Phase::kIdle;
  Step step_ = Step::kNone;
  common::Phase after_approach_ = common::Phase::kCutting;
  std::int32_t seq_ = 0;
  bool issued_ = false;  // the current discrete move was sent
  int slices_left_ = 0;
  int slice_ = -1;
  int slices_done_ = 0;
  double slice_y_ = 0;
  double contact_z_ = 0;
  common::TimeNs slice_t0_ = 0;
  std::uint64_t ticks_in_phase_ = 0;
  int ticks_since_policy_ = 0;       // cutting ticks since the policy was last asked
  int policy_episode_ = 0;           // episode at that call
  std::uint32_t ep_reversals0_ = 0;  // controller reversals when this episode began
  double ep_t0_s_ = 0;               // slice time when this episode began
  SetPoints sp_{};
  SetPointSource src_{};
  int trial_target_ = 200;
  TrialResult trial_;
  SliceStats cur_, last_slice_;
  double last_pos_[3] = {};
  double work_x_ = 0, work_z_ = 0;
  double board_t_ = -1;  // when this slice's edge reached the board
  double wrist_target_ = 0;
  bool retract_after_fault_ = false;
  int contact_run_ = 0;
  int knife_ = 0;
  double knife_q6_ = std::numeric_limits<double>::quiet_NaN();  // knife_ was found at this q6
  int baseline_n_ = 0;
  double baseline_sum_ = 0;
};

}  // namespace robocut::control
