// robocutd --sim in-process for integration tests: the Daemon object (the same code robocutd's
// main runs) on a private socket and log directory, its command loop on a thread, and a
// JSON-lines client. Waits are on replies and events, with generous deadlines.
#pragma once

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "../support/loaded_machine.hpp"
#include "../support/wait.hpp"
#include "robocut/daemon/daemon.hpp"

namespace robocut::test {

using nlohmann::json;

inline std::string fresh_dir(const std::string& name) {
  const std::string d =
      ::testing::TempDir() + "/robocutd-" + name + "-" + std::to_string(::getpid());
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

/// `robocut-sim serve` of the shipped configuration on kernel-assigned ports (RTDE, Net F/T,
/// dashboard, primary), writing the live configuration for a robocutd to `live_cfg`; `extra`
/// options follow `serve`. Its first line on stdout names the ports.
inline std::vector<std::string> sim_serve_argv(const std::string& live_cfg,
                                               const std::vector<std::string>& extra = {}) {
  std::vector<std::string> a{ROBOCUT_BIN_DIR "/robocut-sim", "--config",
                             ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut.toml", "serve"};
  a.insert(a.end(), extra.begin(), extra.end());
  for (const char* port : {"--rtde-port", "--netft-port", "--dashboard-port", "--primary-port"}) {
    a.emplace_back(port);
    a.emplace_back("0");
  }
  a.emplace_back("--write-config");
  a.push_back(live_cfg);
  return a;
}

/// The shipped configuration with absolute paths and data ages relaxed to 250 ms: integration
/// tests assert protocol facts on a loaded 2-core machine, where a SCHED_OTHER test process can
/// be descheduled for tens of milliseconds. The exact ages are tested on the virtual clock
/// (daemon/control_loop_test.cpp).
/// Extra `key = value` lines replacing the shipped ones (the key must exist in the file).
using ConfigOverrides = std::vector<std::pair<std::string, std::string>>;

inline std::string write_test_config(const std::string& dir, const std::string& log_cap_mb = "",
                                     const std::string& log_rotate = "",
                                     const ConfigOverrides& more = {}) {
  std::ifstream in(ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut.toml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto set = [&](const std::string& key, const std::string& value) {
    const auto at = text.find("\n" + key + " = ");
    if (at == std::string::npos) throw std::runtime_error("no key " + key + " in robocut.toml");
    const auto eol = text.find('\n', at + 1);
    text.replace(at + 1, eol - at - 1, key + " = " + value);
  };
  set("sensor_max_age_ms", kRelaxedMaxAgeMs);
  set("robot_max_age_ms", kRelaxedMaxAgeMs);
  set("read_timeout_ms", "1000.0");
  set("watchdog_hz", test_watchdog_hz());  // loaded_machine.hpp
  set("control_script", "\"" ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut_control.script\"");
  set("knife_model", "\"" ROBOCUT_SOURCE_DIR "/firmware_cfg/models/knife_default.model\"");
  set("fruit_policy", "\"" ROBOCUT_SOURCE_DIR "/firmware_cfg/models/ppo_fruit_cucumber.model\"");
  set("serrated_policy",
      "\"" ROBOCUT_SOURCE_DIR "/firmware_cfg/models/ppo_serrated_baguette.model\"");
  set("model_dir", "\"" + dir + "/models\"");
  set("log_dir", "\"" + dir + "/logs\"");
  if (!log_cap_mb.empty()) set("log_cap_mb", log_cap_mb);
  if (!log_rotate.empty()) set("log_rotate", log_rotate);
  for (const auto& [k, v] : more) set(k, v);
  const std::string path = dir + "/robocut.toml";
  std::ofstream(path) << text;
  return path;
}

class ApiClient {
 public:
  explicit ApiClient(const std::string& path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)  // NOLINT
      throw std::runtime_error("connect " + path + ": " + std::strerror(errno));
  }
  ~ApiClient() {
    if (fd_ >= 0) ::close(fd_);
  }
  ApiClient(const ApiClient&) = delete;
  ApiClient& operator=(const ApiClient&) = delete;

  void send_raw(const std::string& s) {
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::send(fd_, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) throw std::runtime_error("send failed");
      off += static_cast<std::size_t>(n);
    }
  }
  void send(const json& j) { send_raw(j.dump() + "\n"); }
  /// Next line as JSON; throws after `timeout_s` without one.
  json read(double timeout_s = 120) {
    for (;;) {
      const auto nl = buf_.find('\n');
      if (nl != std::string::npos) {
        const std::string line = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        return json::parse(line);
      }
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(timeout_s * 1000)) <= 0)
        throw std::runtime_error("no reply within the deadline");
      char b[8192];
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n <= 0) throw std::runtime_error("connection closed");
      buf_.append(b, static_cast<std::size_t>(n));
    }
  }
  /// The reply to `j` (events before it are collected in `events`).
  json request(const json& j, std::vector<json>* events = nullptr, double timeout_s = 120) {
    send(j);
    for (;;) {
      json l = read(timeout_s);
      if (l.contains("event")) {
        if (events != nullptr) events->push_back(l);
        continue;
      }
      return l;
    }
  }
  /// Read until an event with "event" == `kind` (and a matching field, if given).
  json wait_event(const std::string& kind, double timeout_s = 120) {
    for (;;) {
      json l = read(timeout_s);
      if (l.value("event", "") == kind) return l;
    }
  }
  [[nodiscard]] int fd() const { return fd_; }

 private:
  int fd_ = -1;
  std::string buf_;
};

/// A client of a robocutd started as a child process, once its socket accepts and `status`
/// answers ok (polled until `seconds`); throws naming the socket when it does not come up.
inline std::unique_ptr<ApiClient> connect_when_ready(const std::string& sock, double seconds = 60) {
  std::unique_ptr<ApiClient> c;
  const bool up = wait_until(
      [&] {
        try {
          c = std::make_unique<ApiClient>(sock);
          return c->request({{"cmd", "status"}})["ok"].get<bool>();
        } catch (const std::exception&) {
          return false;
        }
      },
      seconds);
  if (!up) throw std::runtime_error("robocutd did not come up on " + sock);
  return c;
}

class SimDaemon {
 public:
  explicit SimDaemon(const std::string& name, const std::string& food = "cucumber",
                     const std::string& group = "", const std::string& log_cap_mb = "",
                     const std::string& log_rotate = "", const ConfigOverrides& more = {},
                     const std::function<void(daemon::DaemonOptions&)>& tweak = {}) {
    dir_ = fresh_dir(name);
    daemon::DaemonOptions o;
    o.config_path = write_test_config(dir_, log_cap_mb, log_rotate, more);
    o.foods_file = ROBOCUT_SOURCE_DIR "/firmware_cfg/foods.toml";
    o.knives_file = ROBOCUT_SOURCE_DIR "/firmware_cfg/knives.toml";
    o.sim = true;
    o.food = food;
    o.socket = dir_ + "/robocutd.sock";
    o.log_dir = dir_ + "/logs";
    if (!group.empty()) o.command_group = group;
    if (tweak) tweak(o);
    d_ = std::make_unique<daemon::Daemon>(o);
    d_->start();
    th_ = std::thread([this] { rc_ = d_->run(); });
  }
  ~SimDaemon() { stop(); }
  int stop() {
    if (th_.joinable()) {
      d_->request_shutdown();
      th_.join();
    }
    return rc_;
  }
  [[nodiscard]] std::string socket() const { return dir_ + "/robocutd.sock"; }
  [[nodiscard]] std::string log_dir() const { return dir_ + "/logs"; }
  [[nodiscard]] const std::string& dir() const { return dir_; }
  [[nodiscard]] bool running() const { return th_.joinable(); }

 private:
  std::string dir_;
  std::unique_ptr<daemon::Daemon> d_;
  std::thread th_;
  int rc_ = -1;
};

}  // namespace robocut::test
