#include "robocut/knife/selection.hpp"

namespace robocut::knife {

Selection select_knife(KnifeMotion& motion, const KnifeModel& model) {
  Selection sel;
  const auto& spec = model.spec;
  if (motion.knife_down() != common::Knife::kFruit) {
    motion.switch_knife();
    sel.fruit_turned_down_for_trials = true;
  }
  for (const auto& t : spec.trials) {
    std::vector<double> fx, fz, z;
    motion.trial_cut(t.fz_n, t.vs_cm_s, spec.samples, fx, fz, z);
    TrialOutcome o;
    o.set = t;
    o.samples = static_cast<int>(fz.size());
    o.features = trial_features(fx, fz, z, spec);  // throws naming a short trial
    sel.features.push_back(o.features.fx_n);
    sel.features.push_back(o.features.fz_n);
    if (spec.descent) sel.features.push_back(o.features.descent_mm);
    sel.trials.push_back(o);
  }
  sel.prediction = model.predict(sel.features);
  sel.knife = sel.prediction.y > 0 ? common::Knife::kSerrated : common::Knife::kFruit;
  if (motion.knife_down() != sel.knife) {
    motion.switch_knife();
    sel.switched = true;
  }
  return sel;
}

}  // namespace robocut::knife
