#include "robocut/ur/dashboard_client.hpp"

#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "robocut/common/error.hpp"
#include "tcp.hpp"

namespace robocut::ur {

namespace detail {
int open_tcp(const std::string& host, int port, const char* what) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const int gai = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res);
  if (gai != 0)
    throw IoError(std::string("cannot resolve '") + host + "' for the " + what + ": " +
                  gai_strerror(gai));
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0 || ::connect(fd, res->ai_addr, res->ai_addrlen) != 0) {
    const int e = errno;
    freeaddrinfo(res);
    if (fd >= 0) ::close(fd);
    throw IoError(std::string("cannot connect to the ") + what + " at " + host + ":" +
                  std::to_string(port) + ": " + errno_text(e));
  }
  freeaddrinfo(res);
  return fd;
}

}  // namespace detail

using detail::open_tcp;

namespace {
const char* kModes[] = {"NO_CONTROLLER", "DISCONNECTED", "CONFIRM_SAFETY", "BOOTING", "POWER_OFF",
                        "POWER_ON",      "IDLE",         "BACKDRIVE",      "RUNNING", "UNKNOWN"};
const char* kSafety[] = {"NORMAL",
                         "REDUCED",
                         "PROTECTIVE_STOP",
                         "RECOVERY",
                         "SAFEGUARD_STOP",
                         "SYSTEM_EMERGENCY_STOP",
                         "ROBOT_EMERGENCY_STOP",
                         "VIOLATION",
                         "FAULT",
                         "UNKNOWN"};
}  // namespace

const char* to_string(RobotMode m) { return kModes[static_cast<int>(m)]; }
const char* to_string(SafetyStatus s) { return kSafety[static_cast<int>(s)]; }

DashboardClient::DashboardClient(std::string host, int port, int timeout_ms)
    : host_(std::move(host)), port_(port), timeout_ms_(timeout_ms) {}
DashboardClient::~DashboardClient() { disconnect(); }

void DashboardClient::connect() {
  disconnect();
  fd_ = open_tcp(host_, port_, "dashboard server");
  buf_.clear();
  // Read the banner.
  std::string banner;
  for (;;) {
    const auto nl = buf_.find('\n');
    if (nl != std::string::npos) {
      banner = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      break;
    }
    pollfd p{fd_, POLLIN, 0};
    char b[512];
    if (::poll(&p, 1, timeout_ms_) != 1)
      throw IoError("the dashboard server at " + host_ + " sent no banner");
    const ssize_t n = ::recv(fd_, b, sizeof b, 0);
    if (n <= 0) throw IoError("the dashboard server at " + host_ + " closed the connection");
    buf_.append(b, static_cast<std::size_t>(n));
  }
  if (banner.rfind("Connected: Universal Robots Dashboard Server", 0) != 0) {
    throw FormatError("unexpected dashboard banner '" + banner + "' from " + host_ + ":" +
                      std::to_string(port_));
  }
}

void DashboardClient::disconnect() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::string DashboardClient::command(const std::string& cmd) {
  if (fd_ < 0) connect();
  const std::string line = cmd + "\n";
  if (::send(fd_, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size())) {
    throw IoError("sending '" + cmd + "' to the dashboard server failed: " + errno_text(errno));
  }
  for (;;) {
    const auto nl = buf_.find('\n');
    if (nl != std::string::npos) {
      std::string r = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      while (!r.empty() && r.back() == '\r') r.pop_back();
      return r;
    }
    pollfd p{fd_, POLLIN, 0};
    char b[512];
    if (::poll(&p, 1, timeout_ms_) != 1)
      throw IoError("no dashboard reply to '" + cmd + "' within " + std::to_string(timeout_ms_) +
                    " ms");
    const ssize_t n = ::recv(fd_, b, sizeof b, 0);
    if (n <= 0) {
      disconnect();
      throw IoError("the dashboard server closed the connection after '" + cmd + "'");
    }
    buf_.append(b, static_cast<std::size_t>(n));
  }
}

std::string DashboardClient::expect(const std::string& cmd, const std::string& prefix) {
  std::string r = command(cmd);
  if (r.rfind(prefix, 0) != 0)
    throw FormatError("dashboard '" + cmd + "' answered '" + r + "' (expected '" + prefix +
                      "...')");
  return r;
}

void DashboardClient::power_on() { expect("power on", "Powering on"); }
void DashboardClient::power_off() { expect("power off", "Powering off"); }
void DashboardClient::brake_release() { expect("brake release", "Brake releasing"); }
void DashboardClient::play() { expect("play", "Starting program"); }
void DashboardClient::stop() { expect("stop", "Stopped"); }
void DashboardClient::close_safety_popup() { expect("close safety popup", "closing safety popup"); }

UnlockResult DashboardClient::unlock_protective_stop() {
  const std::string r = command("unlock protective stop");
  if (r.rfind("Protective stop releasing", 0) == 0) return UnlockResult::kUnlocked;
  if (r.rfind("Cannot unlock protective stop until 5s after occurrence", 0) == 0)
    return UnlockResult::kTooEarly;
  throw FormatError("dashboard 'unlock protective stop' answered '" + r + "'");
}

RobotMode DashboardClient::robot_mode() {
  const std::string r = expect("robotmode", "Robotmode: ");
  const std::string v = r.substr(11);
  for (int i = 0; i < 9; ++i) {
    if (v == kModes[i]) return static_cast<RobotMode>(i);
  }
  return RobotMode::kUnknown;
}

SafetyStatus DashboardClient::safety_status() {
  const std::string r = expect("safetystatus", "Safetystatus: ");
  const std::string v = r.substr(14);
  for (int i = 0; i < 9; ++i) {
    if (v == kSafety[i]) return static_cast<SafetyStatus>(i);
  }
  return SafetyStatus::kUnknown;
}

bool DashboardClient::program_running() { return command("programState").rfind("PLAYING", 0) == 0; }

bool DashboardClient::is_in_remote_control() {
  const std::string r = command("is in remote control");
  if (r == "true") return true;
  if (r == "false") return false;
  throw FormatError("dashboard 'is in remote control' answered '" + r + "'");
}

void recover_from_protective_stop(DashboardClient& d, common::Clock& clock,
                                  const RecoveryOptions& o) {
  auto say = [&](const std::string& s) {
    if (o.progress) o.progress(s);
  };
  const auto st = d.safety_status();
  if (st != SafetyStatus::kProtectiveStop) {
    throw UsageError(std::string("no protective stop to recover from (safety status ") +
                     to_string(st) + ")");
  }
  say("protective stop confirmed; waiting out the 5 s rule");
  const common::TimeNs t0 = clock.now_ns();
  for (;;) {
    if (d.unlock_protective_stop() == UnlockResult::kUnlocked) break;
    if (common::ns_to_s(clock.now_ns() - t0) > o.max_wait_s) {
      throw IoError("the protective stop could not be unlocked within " +
                    std::to_string(o.max_wait_s) + " s");
    }
    clock.sleep_until(clock.now_ns() + common::kNsPerS);
  }
  say("protective stop unlocked");
  d.close_safety_popup();
  // Releasing takes a moment: wait for NORMAL and RUNNING before restarting anything.
  for (int i = 0;
       d.safety_status() != SafetyStatus::kNormal || d.robot_mode() != RobotMode::kRunning; ++i) {
    if (i > 100) throw IoError("the robot did not return to NORMAL / RUNNING after the unlock");
    clock.sleep_until(clock.now_ns() + 50 * common::kNsPerMs);
  }
  say("robot RUNNING; restarting the control program");
  if (o.resend_program) {
    o.resend_program();
  } else {
    d.play();
  }
  for (int i = 0; !d.program_running(); ++i) {
    if (i > 100) throw IoError("the control program did not start after the recovery");
    clock.sleep_until(clock.now_ns() + 50 * common::kNsPerMs);
  }
  say("recovered");
}

}  // namespace robocut::ur
