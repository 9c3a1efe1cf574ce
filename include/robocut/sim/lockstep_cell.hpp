// The control step (control::ControlStep: measurement, sequencer, safety, controller) against
// the simulated cell in lockstep: the same object the daemon's control thread runs, driven
// through the lockstep I/O (sim/lockstep_io.hpp) on a virtual clock. Construction uploads the
// control program, streams the first stop until the program reports in, and arms the step, as
// the daemon's start-up does. rt_tick() allocates nothing.
#pragma once

#include "robocut/common/config.hpp"
#include "robocut/control/control_step.hpp"
#include "robocut/sim/lockstep_io.hpp"

namespace robocut::sim {

class LockstepCell {
 public:
  LockstepCell(const FoodLibrary& foods, const KnifeLibrary& knives, const common::Config& cfg,
               const std::string& food, const LockstepOptions& opt = {});
  /// Same, with the seed and the knife down at the start.
  LockstepCell(const FoodLibrary& foods, const KnifeLibrary& knives, const common::Config& cfg,
               const std::string& food, std::uint64_t seed, KnifeId knife = KnifeId::kFruit);

  /// One control tick (the step reads, computes and sends), then the controller's cycles until
  /// the next tick. RT-safe.
  control::StepOutput rt_tick() noexcept;
  /// Tick until the sequencer, once it has left idle, is idle, done or faulted again, at most
  /// `max_s` simulated seconds.
  control::SequencerOutput run_until_settled(double max_s);

  control::Sequencer& sequencer() noexcept { return step_.sequencer(); }
  control::ControlStep& step() noexcept { return step_; }
  LockstepIo& io() noexcept { return io_; }
  Plant& plant() noexcept { return io_.plant(); }
  [[nodiscard]] double time_s() const noexcept { return common::ns_to_s(io_.now_ns()); }
  [[nodiscard]] double fz_n() const noexcept { return last_.wrench[2]; }
  [[nodiscard]] double fx_n() const noexcept { return last_.wrench[0]; }
  [[nodiscard]] const control::StepOutput& last() const noexcept { return last_; }

 private:
  LockstepIo io_;
  control::ControlStep step_;
  control::StepOutput last_{};
};

}  // namespace robocut::sim
