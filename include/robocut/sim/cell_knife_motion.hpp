// Knife selection's motion interface over a lockstep cell: the same sequencer requests the
// daemon's learner sends through its rings, ticked on the virtual clock.
#pragma once

#include "robocut/knife/selection.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/sim/lockstep_cell.hpp"

namespace robocut::sim {

class CellKnifeMotion final : public knife::KnifeMotion {
 public:
  /// `log` (optional) gets every control tick.
  explicit CellKnifeMotion(LockstepCell& cell, log::SessionLogWriter* log = nullptr)
      : cell_(cell), log_(log) {}
  common::Knife knife_down() override;
  void switch_knife() override;
  void trial_cut(double fz_n, double vs_cm_s, int samples, std::vector<double>& fx,
                 std::vector<double>& fz, std::vector<double>& z) override;
  /// Tick until the sequencer settles again (at most `max_s`); throws on a fault or time-out.
  void run(double max_s);

 private:
  LockstepCell& cell_;
  log::SessionLogWriter* log_;
};

}  // namespace robocut::sim
