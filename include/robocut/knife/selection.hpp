// Knife selection, the paper's knife module, written once for every driver: the daemon's learner
// thread (motion through the control loop's rings) and lockstep sessions (robocut-sim session,
// the evaluation), each behind a small motion interface.
//
//   1. Turn the fruit knife down if it is not (the trial cuts are made with it).
//   2. The model's trial cuts (the paper: (-5 N, 0) and (-10 N, 0.5 cm/s), 200 samples each),
//      each on a fresh cross-section.
//   3. Features (mean Fx and Fz over the middle samples), the SVM decision.
//   4. Switch when the other knife is called for.
#pragma once

#include <string>
#include <vector>

#include "robocut/common/knife.hpp"
#include "robocut/knife/classifier.hpp"
#include "robocut/knife/features.hpp"

namespace robocut::knife {

/// What the selection needs of the cell. Each call returns once the motion has finished; a
/// motion that fails throws (robocut::Error, the daemon's FaultError for a fault) and the
/// selection stops there.
class KnifeMotion {
 public:
  virtual ~KnifeMotion() = default;
  /// The knife that is down now.
  virtual common::Knife knife_down() = 0;
  /// Turn wrist 3 by pi: the other knife down.
  virtual void switch_knife() = 0;
  /// One trial cut with fixed set-points: approach, contact, `samples` control ticks, retract.
  /// The measured Fx and Fz of those ticks (task frame) into `fx`, `fz`, the TCP height (base
  /// frame) into `z`.
  virtual void trial_cut(double fz_n, double vs_cm_s, int samples, std::vector<double>& fx,
                         std::vector<double>& fz, std::vector<double>& z) = 0;
};

struct TrialOutcome {
  TrialCut set;
  int samples = 0;
  TrialFeatures features;
};

struct Selection {
  std::vector<TrialOutcome> trials;
  std::vector<double> features;  ///< fx, fz (and descent) of each trial, in the model's order
  Prediction prediction;
  common::Knife knife = common::Knife::kFruit;  ///< the knife chosen (now down)
  bool switched = false;                        ///< a switch after the trials
  bool fruit_turned_down_for_trials = false;    ///< a switch before them
};

/// Run the selection with `model` through `motion`.
Selection select_knife(KnifeMotion& motion, const KnifeModel& model);

}  // namespace robocut::knife
