// Shared set-up for simulator tests: the shipped libraries and configuration.
#pragma once

#include <stdexcept>
#include <string>

#include "robocut/common/config.hpp"
#include "robocut/common/files.hpp"
#include "robocut/sim/food.hpp"
#include "robocut/sim/lockstep.hpp"
#include "robocut/sim/program_model.hpp"
#include "robocut/ur/command_map.hpp"

namespace robocut::test {

inline const sim::FoodLibrary& foods() {
  static const auto kLib = sim::FoodLibrary::load(ROBOCUT_SOURCE_DIR "/firmware_cfg/foods.toml");
  return kLib;
}
inline const sim::KnifeLibrary& knives() {
  static const auto kLib = sim::KnifeLibrary::load(ROBOCUT_SOURCE_DIR "/firmware_cfg/knives.toml");
  return kLib;
}
inline const common::Config& config() {
  static const auto kCfg = common::load_config(ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut.toml");
  return kCfg;
}
/// The shipped control program's text with `token` written in (as robocutd uploads it).
inline std::string shipped_program_text(std::int32_t token,
                                        double watchdog_hz = ur::regs::kDefaultWatchdogHz) {
  const std::string path = ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut_control.script";
  return ur::prepare_control_program(common::read_file(path), path, token,
                                     config().control.stop_decel_mps2, watchdog_hz);
}
/// ... and its model, as the simulated controller compiles it.
inline sim::ProgramModel shipped_program(std::int32_t token,
                                         double watchdog_hz = ur::regs::kDefaultWatchdogHz) {
  const auto p = sim::parse_program(shipped_program_text(token, watchdog_hz));
  if (!p.complete || p.error)
    throw std::runtime_error("the shipped control program does not compile");
  return p.model;
}

inline sim::Lockstep lockstep() { return sim::Lockstep(foods(), knives(), config()); }

inline sim::SliceSpec spec(const std::string& food, sim::KnifeId k, double fz, double vs,
                           std::uint64_t seed = 1, bool randomise = false) {
  sim::SliceSpec s;
  s.food = food;
  s.knife = k;
  s.fz_n = fz;
  s.vs_cm_s = vs;
  s.seed = seed;
  s.randomise = randomise;
  return s;
}

}  // namespace robocut::test
