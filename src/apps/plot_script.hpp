#pragma once
// The shell command that runs one of the plotting scripts (tools/plot_*.py) for the apps that
// draw figures (robocut-sim sweep --png, robocut-sim fit --plot, robocut-eval).
//
// The interpreter: $ROBOCUT_PYTHON, else `python3` (needs python3-matplotlib). The script: from
// $ROBOCUT_TOOLS_DIR, else the source tree's tools/ when this binary runs from its build tree,
// else the installed copies (ROBOCUT_INSTALLED_TOOLS_DIR, /usr/share/robocut/tools in the
// Debian package).
#include <sys/stat.h>

#include <cstdlib>
#include <string>

#ifndef ROBOCUT_TOOLS_DIR
#error "ROBOCUT_TOOLS_DIR must name the source tree's tools/ (src/apps/CMakeLists.txt)"
#endif
#ifndef ROBOCUT_INSTALLED_TOOLS_DIR
#error "ROBOCUT_INSTALLED_TOOLS_DIR must name the installed scripts (src/apps/CMakeLists.txt)"
#endif

namespace robocut::apps {

/// `python3 '<dir>/<script>' <args>`; args are passed as given (quote them yourself).
inline std::string plot_command(const std::string& script, const std::string& args) {
  std::string dir;
  if (const char* env = std::getenv("ROBOCUT_TOOLS_DIR"); env != nullptr && *env != '\0') {
    dir = env;
  } else {
    struct stat st {};
    const std::string src = std::string(ROBOCUT_TOOLS_DIR) + "/" + script;
    dir = ::stat(src.c_str(), &st) == 0 ? ROBOCUT_TOOLS_DIR : ROBOCUT_INSTALLED_TOOLS_DIR;
  }
  const char* py = std::getenv("ROBOCUT_PYTHON");
  return std::string(py != nullptr && *py != '\0' ? py : "python3") + " '" + dir + "/" + script +
         "' " + args;
}

}  // namespace robocut::apps
