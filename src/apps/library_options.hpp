// The three files every lockstep tool reads (robocut.toml, the food library, the knife library)
// as --config, --foods and --knives, defaulting to the installed firmware_cfg.
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "robocut/sim/food.hpp"

namespace robocut::apps {

struct LibraryPaths {
  std::string config = sim::firmware_path("robocut.toml");
  std::string foods = sim::firmware_path("foods.toml");
  std::string knives = sim::firmware_path("knives.toml");

  /// The three options on `app`, their defaults shown in --help.
  void add_options(CLI::App& app, const std::string& config_help = "robocut.toml") {
    app.add_option("--config", config, config_help)->capture_default_str();
    app.add_option("--foods", foods, "Food library")->capture_default_str();
    app.add_option("--knives", knives, "Knife library")->capture_default_str();
  }
};

}  // namespace robocut::apps
