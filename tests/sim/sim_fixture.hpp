// Shared set-up for simulator tests: the shipped libraries and configuration.
#pragma once

#include "robocut/common/config.hpp"
#include "robocut/sim/food.hpp"
#include "robocut/sim/lockstep.hpp"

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
