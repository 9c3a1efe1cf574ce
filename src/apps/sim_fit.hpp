// robocut-sim fit: the food model fitted to recorded cuts (src/fit, docs/simulator.md).
#pragma once

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/sim/food.hpp"

namespace robocut::apps {

struct FitArgs {
  std::string food;  ///< the template in the food library
  std::vector<std::string> logs, holdout, free;
  std::string out, id, plot;
  bool json = false;
  double huber_n = 1.0;
  int max_iterations = 60;
};

/// Register `fit` on `app`; the returned subcommand is parsed when given.
CLI::App* add_fit_command(CLI::App& app, FitArgs& a);
/// Run it; the exit code. Throws robocut::Error for bad input.
int run_fit(const FitArgs& a, const common::Config& cfg, const sim::FoodLibrary& foods,
            const sim::KnifeLibrary& knives);

}  // namespace robocut::apps
