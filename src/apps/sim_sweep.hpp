// robocut-sim sweep: constant set-points over a grid through the control step (eval::run_sweep,
// docs/metrics.md), printed as a table or JSON, optionally drawn as a heat map.
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "robocut/common/config.hpp"
#include "robocut/sim/food.hpp"
#include "robocut/sim/lockstep.hpp"

namespace robocut::apps {

struct SweepArgs {
  std::string food, knife, fz, vs, png;
  int seeds = 5;
  bool json = false;
};

/// Register `sweep` on `app`; the returned subcommand is parsed when given.
CLI::App* add_sweep_command(CLI::App& app, SweepArgs& a);
/// Run it; the exit code. Throws robocut::Error for bad input.
int run_sweep_command(const SweepArgs& a, const common::Config& cfg, const sim::FoodLibrary& foods,
                      const sim::Lockstep& ls);

}  // namespace robocut::apps
