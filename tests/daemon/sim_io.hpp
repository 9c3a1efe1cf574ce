// The control loop's tests drive it against the lockstep I/O (sim/lockstep_io.hpp) with the
// shipped libraries and configuration.
#pragma once

#include <string>

#include "../sim/sim_fixture.hpp"
#include "robocut/sim/lockstep_io.hpp"

namespace robocut::test {

class SimIo : public sim::LockstepIo {
 public:
  explicit SimIo(const std::string& food, std::uint64_t seed = 1)
      : LockstepIo(foods(), knives(), config(), food, options(seed)) {}
  void set_silent(bool on) noexcept { set_sensor_silent(on); }
  [[nodiscard]] control::SequencerConfig sequencer_config() const {
    return LockstepIo::sequencer_config(config());
  }

 private:
  static sim::LockstepOptions options(std::uint64_t seed) {
    sim::LockstepOptions o;
    o.seed = seed;
    o.start_gap_m = 0.02;
    return o;
  }
};

}  // namespace robocut::test
