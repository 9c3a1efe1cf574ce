#pragma once
// The shell command that runs one of the plotting scripts (tools/plot_*.py) for the apps that
// draw figures (robocut-sim sweep --png, robocut-sim fit --plot, robocut-eval).
//
// The interpreter: $ROBOCUT_PYTHON, else the first of `python3` (PATH) and /usr/bin/python3 that
// imports matplotlib (a pyenv or venv python3 ahead on PATH often lacks the python3-matplotlib
// that apt installed for /usr/bin/python3), else `python3`, whose failure the caller reports.
// The script: from $ROBOCUT_TOOLS_DIR, else the source tree's tools/ when this binary runs from
// its build tree, else the installed copies (ROBOCUT_INSTALLED_TOOLS_DIR, /usr/share/robocut/tools
// in the Debian package).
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

/// The interpreter that runs the plotting scripts (above); probes once per process.
inline std::string plot_python() {
  if (const char* py = std::getenv("ROBOCUT_PYTHON"); py != nullptr && *py != '\0') return py;
  static const std::string chosen = [] {
    for (const char* py : {"python3", "/usr/bin/python3"}) {
      const std::string probe = std::string(py) + " -c 'import matplotlib' >/dev/null 2>&1";
      if (std::system(probe.c_str()) == 0) return std::string(py);
    }
    return std::string("python3");
  }();
  return chosen;
}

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
  return plot_python() + " '" + dir + "/" + script + "' " + args;
}

}  // namespace robocut::apps
