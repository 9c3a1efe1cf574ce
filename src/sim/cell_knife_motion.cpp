#include "robocut/sim/cell_knife_motion.hpp"

#include "robocut/common/error.hpp"
#include "robocut/sim/lockstep.hpp"

namespace robocut::sim {

common::Knife CellKnifeMotion::knife_down() {
  return common::knife_down(cell_.plant().arm().wrist()).value_or(common::Knife::kFruit);
}

void CellKnifeMotion::run(double max_s) {
  const double t_end = cell_.time_s() + max_s;
  bool started = false;
  while (cell_.time_s() < t_end) {
    const auto& o = cell_.rt_tick();
    if (log_ != nullptr) log_->write(log_record(o, cell_.time_s()));
    const auto ph = o.seq.phase;
    if (ph == common::Phase::kFault) {
      throw Error(std::string("fault ") + std::string(common::fault_name(o.seq.fault)) + ": " +
                  std::string(common::fault_description(o.seq.fault)));
    }
    if (ph != common::Phase::kIdle && ph != common::Phase::kDone) started = true;
    if (started && (ph == common::Phase::kIdle || ph == common::Phase::kDone)) return;
  }
  throw Error("the motion did not finish within " + std::to_string(max_s) + " simulated s");
}

void CellKnifeMotion::switch_knife() {
  if (!cell_.sequencer().request_switch_knife()) throw Error("knife switch refused: not idle");
  run(30);
}

void CellKnifeMotion::trial_cut(double fz_n, double vs_cm_s, int samples, std::vector<double>& fx,
                                std::vector<double>& fz, std::vector<double>& z) {
  if (!cell_.sequencer().request_trial_cut({fz_n, vs_cm_s * 0.01}, samples))
    throw Error("trial cut refused: not idle");
  run(60);
  const auto& t = cell_.sequencer().trial();
  fx.assign(t.fx.begin(), t.fx.begin() + t.samples);
  fz.assign(t.fz.begin(), t.fz.begin() + t.samples);
  z.assign(t.z.begin(), t.z.begin() + t.samples);
}

}  // namespace robocut::sim
