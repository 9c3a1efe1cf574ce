// robocutd: the robocut real-time daemon. This build implements configuration checking; the
// daemon proper arrives with the daemon issue (see docs/architecture.md).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/version.hpp"

namespace {
constexpr int kExitOk = 0;
constexpr int kExitConfig = 2;
constexpr int kExitUsage = 64;
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"robocutd: real-time food-cutting controller daemon for a UR5e"};
  std::string check_file;
  bool show_version = false;
  app.add_option("--check-config", check_file,
                 "Load and validate FILE, print the effective configuration, exit non-zero on "
                 "error")
      ->option_text("FILE");
  app.add_flag("--version", show_version, "Print the version and exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kExitOk : kExitUsage;
  }
  if (show_version) {
    std::printf("robocutd %s (%s)\n", robocut::version_string(), robocut::git_hash());
    return kExitOk;
  }
  if (!check_file.empty()) {
    try {
      const auto cfg = robocut::common::load_config(check_file);
      std::cout << "# effective configuration from " << check_file << " (digest "
                << robocut::common::config_digest(cfg) << ")\n"
                << robocut::common::to_toml(cfg);
      return kExitOk;
    } catch (const robocut::Error& e) {
      std::cerr << "robocutd: " << e.what() << '\n';
      return kExitConfig;
    }
  }
  std::cerr << "robocutd: nothing to do; this build supports --check-config FILE and --version "
               "(see --help)\n";
  return kExitUsage;
}
