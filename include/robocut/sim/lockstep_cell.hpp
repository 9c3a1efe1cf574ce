// The whole control step (sequencer + safety + controller) against the plant in lockstep:
// commands executed on the simulated arm, the measurement path of the daemon (tare in free air
// at the start of every approach, task frame, Butterworth, decimation). Construction allocates;
// rt_tick() does not.
#pragma once

#include "robocut/common/config.hpp"
#include "robocut/control/sequencer.hpp"
#include "robocut/ft/butterworth.hpp"
#include "robocut/sim/plant.hpp"

namespace robocut::sim {

class LockstepCell {
 public:
  LockstepCell(const FoodLibrary& foods, const KnifeLibrary& knives, const common::Config& cfg,
               const std::string& food, std::uint64_t seed, KnifeId knife = KnifeId::kFruit);

  /// One control tick: sequencer, then the physics until the next tick. RT-safe.
  control::SequencerOutput rt_tick() noexcept;
  /// Run ticks until the sequencer is idle, done or faulted, at most `max_s` simulated seconds.
  control::SequencerOutput run_until_settled(double max_s);

  control::Sequencer& sequencer() noexcept { return seq_; }
  Plant& plant() noexcept { return plant_; }
  [[nodiscard]] double time_s() const noexcept { return common::ns_to_s(plant_.time_ns()); }
  /// Fault knob: the F/T stream stops (its stamp freezes).
  void set_sensor_silent(bool on) noexcept { sensor_silent_ = on; }
  [[nodiscard]] double fz_n() const noexcept { return fz_; }
  [[nodiscard]] double fx_n() const noexcept { return fx_; }

 private:
  Plant plant_;
  control::Sequencer seq_;
  int decim_;
  double dt_;
  Eigen::Matrix3d rot_;
  common::Vec3 tare_ = common::Vec3::Zero();
  common::Vec3 tare_sum_ = common::Vec3::Zero();
  int tare_left_ = 0;
  ft::Butterworth2 fx_filt_, fz_filt_;
  double fx_ = 0, fz_ = 0;
  std::int32_t applied_seq_ = 0;
  common::Phase last_phase_ = common::Phase::kIdle;
  bool sensor_silent_ = false;
  common::TimeNs sensor_stamp_ = 0;
  double tare_q6_ = 1e9;
  int approaches_ = 0;
};

/// The sequencer's configuration for the simulated cell: start above the food, board height from
/// the knife geometry.
control::SequencerConfig sim_sequencer_config(const Plant& plant, const common::Config& cfg);

}  // namespace robocut::sim
