// Exit codes of the offline tools (robocut-sim, robocut-knife, robocut-learn, robocut-eval,
// robocut-replay, robocut-human, robocut-ft-calib, robocut-jitter): one table, from sysexits(3)
// where one fits, so a script can tell a typo from a corrupt file from a full disk.
// robocutd and robocutctl keep their own tables (docs/operations.md): the daemon's clients and
// scripts around the service depend on those.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <ios>

#include "robocut/common/error.hpp"

namespace robocut::apps {

inline constexpr int kExitOk = 0;
/// The work ran and its answer is no: a cut ended in a fault, nothing converged, a check failed,
/// a replay diverged. The message says which.
inline constexpr int kExitFailure = 1;
inline constexpr int kExitUsage = 64;  ///< EX_USAGE: the command line (option, value, subcommand)
inline constexpr int kExitData = 65;   ///< EX_DATAERR: an input file is malformed (FormatError)
inline constexpr int kExitSoftware = 70;  ///< EX_SOFTWARE: an unexpected exception, i.e. a bug
inline constexpr int kExitIo = 74;        ///< EX_IOERR: a file could not be read or written
inline constexpr int kExitConfig = 78;    ///< EX_CONFIG: robocut.toml, foods.toml or knives.toml

/// For --help: the same table, in one line per code.
inline constexpr const char* kExitCodesHelp =
    "Exit codes: 0 done; 1 the run failed or its answer is no (the message says which); 64 bad "
    "command line; 65 an input file is malformed; 70 internal error (a bug: please report it); "
    "74 a file could not be read or written; 78 bad configuration (robocut.toml, foods.toml, "
    "knives.toml). docs/operations.md";

/// The code for an exception that ended a tool, by its type.
inline int exit_code_for(const std::exception& e) noexcept {
  if (dynamic_cast<const UsageError*>(&e) != nullptr) return kExitUsage;
  if (dynamic_cast<const ConfigError*>(&e) != nullptr) return kExitConfig;
  if (dynamic_cast<const FormatError*>(&e) != nullptr) return kExitData;
  if (dynamic_cast<const IoError*>(&e) != nullptr) return kExitIo;
  if (dynamic_cast<const std::filesystem::filesystem_error*>(&e) != nullptr) return kExitIo;
  if (dynamic_cast<const std::ios_base::failure*>(&e) != nullptr) return kExitIo;
  if (dynamic_cast<const CLI::ParseError*>(&e) != nullptr) return kExitUsage;
  if (dynamic_cast<const Error*>(&e) != nullptr) return kExitFailure;
  return kExitSoftware;
}

/// Print "tool: what" on stderr (an unexpected exception says so) and return its exit code.
inline int report_error(const char* tool, const std::exception& e) noexcept {
  const int code = exit_code_for(e);
  if (code == kExitSoftware) {
    std::fprintf(stderr, "%s: internal error: %s (a bug: please report it with the command line)\n",
                 tool, e.what());
  } else {
    std::fprintf(stderr, "%s: %s\n", tool, e.what());
  }
  return code;
}

/// A command-line parse error (or --help, --version): CLI11 prints it; the code is 0 for help and
/// version, kExitUsage otherwise (CLI11's own codes, 105-114, are not a stable interface).
inline int parse_exit(const CLI::App& app, const CLI::ParseError& e) {
  return app.exit(e) == 0 ? kExitOk : kExitUsage;
}

}  // namespace robocut::apps
