#include "robocut/sim/lockstep_cell.hpp"

#include "robocut/common/error.hpp"

namespace robocut::sim {

namespace {
LockstepOptions with(std::uint64_t seed, KnifeId knife) {
  LockstepOptions o;
  o.seed = seed;
  o.knife = knife;
  o.start_gap_m = 0.03;
  return o;
}
}  // namespace

LockstepCell::LockstepCell(const FoodLibrary& foods, const KnifeLibrary& knives,
                           const common::Config& cfg, const std::string& food, std::uint64_t seed,
                           KnifeId knife)
    : LockstepCell(foods, knives, cfg, food, with(seed, knife)) {}

LockstepCell::LockstepCell(const FoodLibrary& foods, const KnifeLibrary& knives,
                           const common::Config& cfg, const std::string& food,
                           const LockstepOptions& opt)
    : io_(foods, knives, cfg, food, opt), step_(cfg, io_.sequencer_config(cfg), io_.ft_rate_hz()) {
  // Start-up as the daemon's: the first stop streams until the program reports in, then the
  // step runs. A tare in free air before anything moves.
  io_.rt_tare(cfg.sensor.tare_samples);
  for (int i = 0; i < 200 && !last_.robot.program_running; ++i) (void)rt_tick();
  if (!last_.robot.program_running)
    throw Error("the simulated control program did not report in (lockstep start-up)");
  step_.arm();
}

control::StepOutput LockstepCell::rt_tick() noexcept {
  last_ = step_.rt_tick(io_.now_ns(), io_);
  io_.advance(step_.dt_s());
  return last_;
}

control::SequencerOutput LockstepCell::run_until_settled(double max_s) {
  control::SequencerOutput out;
  const double t_end = time_s() + max_s;
  bool started = false;
  while (time_s() < t_end) {
    out = rt_tick().seq;
    const auto ph = out.phase;
    if (ph != common::Phase::kIdle && ph != common::Phase::kDone) started = true;
    if (ph == common::Phase::kFault) return out;
    if (started && (ph == common::Phase::kIdle || ph == common::Phase::kDone)) return out;
  }
  return out;
}

}  // namespace robocut::sim
