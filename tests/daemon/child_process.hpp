// Process helpers for the two-process tests (robocut-sim serve + robocutd in live mode): a
// child that is killed when the test ends however it ends, and the live configuration that
// robocut-sim serve --write-config wrote, relaxed for a loaded 2-core machine.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "../support/loaded_machine.hpp"
#include "../support/wait.hpp"

namespace robocut::test {

/// A child process, killed when the test ends however it ends.
struct Child {
  pid_t pid = -1;
  int out = -1;  // its stdout, when captured
  int in = -1;   // its stdin, when piped
  Child(std::vector<std::string> argv, bool capture, const std::string& err_path,
        bool pipe_stdin = false) {
    int fds[2] = {-1, -1};
    int ins[2] = {-1, -1};
    if (capture && ::pipe(fds) != 0) throw std::runtime_error("pipe");
    if (pipe_stdin && ::pipe(ins) != 0) throw std::runtime_error("pipe");
    std::vector<char*> a;
    for (auto& s : argv) a.push_back(s.data());
    a.push_back(nullptr);
    pid = ::fork();
    if (pid == 0) {
      if (capture) ::dup2(fds[1], STDOUT_FILENO);
      if (pipe_stdin) ::dup2(ins[0], STDIN_FILENO);
      const int e = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (e >= 0) ::dup2(e, STDERR_FILENO);
      ::execv(a[0], a.data());
      ::_exit(127);
    }
    if (capture) {
      ::close(fds[1]);
      out = fds[0];
    }
    if (pipe_stdin) {
      ::close(ins[0]);
      in = ins[1];
    }
  }
  /// One line to its stdin.
  void send_line(const std::string& s) {
    const std::string l = s + "\n";
    if (::write(in, l.data(), l.size()) != static_cast<ssize_t>(l.size()))
      throw std::runtime_error("write to child stdin failed");
  }
  ~Child() { kill(SIGKILL); }
  void kill(int sig) {
    if (pid > 0) {
      ::kill(pid, sig);
      ::waitpid(pid, nullptr, 0);
      pid = -1;
    }
    if (out >= 0) ::close(out);
    out = -1;
    if (in >= 0) ::close(in);
    in = -1;
  }
  /// Its exit status once it has exited by itself (-1 after `timeout_s`; it is then killed).
  int wait_exit(double timeout_s) {
    int status = 0;
    const bool exited =
        wait_until([&] { return ::waitpid(pid, &status, WNOHANG) == pid; }, timeout_s);
    if (!exited) {
      kill(SIGKILL);
      return -1;
    }
    pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  /// The first line it prints.
  std::string line() {
    std::string s;
    char ch;
    while (::read(out, &ch, 1) == 1 && ch != '\n') s += ch;
    return s;
  }
};

/// Replace the value of `key` in TOML text: the first `key = ...` line (indented or not), or,
/// for "section.key" (e.g. "sensor.netft.rate_hz"), the first one after the `[section]` header.
inline void set_toml_value(std::string& t, const std::string& key, const std::string& v) {
  std::size_t from = 0;
  std::string k = key;
  if (const auto dot = key.rfind('.'); dot != std::string::npos) {
    const auto sec = t.find("[" + key.substr(0, dot) + "]");
    if (sec == std::string::npos) throw std::runtime_error("no section for " + key);
    from = sec;
    k = key.substr(dot + 1);
  }
  for (auto at = t.find('\n', from); at != std::string::npos; at = t.find('\n', at + 1)) {
    auto b = at + 1;
    while (b < t.size() && t[b] == ' ') ++b;
    if (t.compare(b, k.size() + 3, k + " = ") == 0) {
      t.replace(b, t.find('\n', b) - b, k + " = " + v);
      return;
    }
  }
  throw std::runtime_error("no key " + key);
}

/// Data ages relaxed for a loaded 2-core machine (as every integration test), own paths, and
/// `more` values replaced (keys as set_toml_value takes them).
inline std::string relax(const std::string& path, const std::string& dir,
                         const std::vector<std::pair<std::string, std::string>>& more = {}) {
  std::ifstream in(path);
  std::string t((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  set_toml_value(t, "sensor_max_age_ms", kRelaxedMaxAgeMs);
  set_toml_value(t, "robot_max_age_ms", kRelaxedMaxAgeMs);
  set_toml_value(t, "read_timeout_ms", "1000.0");
  set_toml_value(t, "watchdog_hz", test_watchdog_hz());  // loaded_machine.hpp
  set_toml_value(t, "model_dir", "\"" + dir + "/models\"");
  for (const auto& [k, v] : more) set_toml_value(t, k, v);
  std::ofstream(path) << t;
  return path;
}

}  // namespace robocut::test
