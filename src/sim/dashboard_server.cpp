#include "robocut/sim/dashboard_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <vector>

#include "robocut/common/error.hpp"
#include "robocut/sim/program_model.hpp"
#include "robocut/ur/primary.hpp"

namespace robocut::sim {

namespace primary = ur::primary;

namespace {
int listen_on(int port, int& bound) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd, 8) != 0) {
    const int e = errno;
    ::close(fd);
    throw IoError("cannot listen on 127.0.0.1:" + std::to_string(port) + ": " + errno_text(e));
  }
  socklen_t l = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &l);
  bound = ntohs(a.sin_port);
  return fd;
}

const char* mode_name(std::int32_t m) {
  switch (m) {
    case -1:
      return "NO_CONTROLLER";
    case 0:
      return "DISCONNECTED";
    case 1:
      return "CONFIRM_SAFETY";
    case 2:
      return "BOOTING";
    case 3:
      return "POWER_OFF";
    case 4:
      return "POWER_ON";
    case 5:
      return "IDLE";
    case 6:
      return "BACKDRIVE";
    case 7:
      return "RUNNING";
    default:
      return "UNKNOWN";
  }
}

const char* safety_name(std::int32_t s) {
  switch (s) {
    case 1:
      return "NORMAL";
    case 2:
      return "REDUCED";
    case 3:
      return "PROTECTIVE_STOP";
    case 4:
      return "RECOVERY";
    case 5:
      return "SAFEGUARD_STOP";
    case 6:
      return "SYSTEM_EMERGENCY_STOP";
    case 7:
      return "ROBOT_EMERGENCY_STOP";
    case 8:
      return "VIOLATION";
    case 9:
      return "FAULT";
    default:
      return "UNDEFINED_SAFETY_MODE";
  }
}

std::uint64_t now_us() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}
}  // namespace

DashboardServer::DashboardServer(SimRobot& robot, int dport, int pport)
    : robot_(robot), dash_port_(dport), prim_port_(pport) {}
DashboardServer::~DashboardServer() { stop(); }

void DashboardServer::start() {
  dash_fd_ = listen_on(dash_port_, dash_port_);
  prim_fd_ = listen_on(prim_port_, prim_port_);
  running_ = true;
  th_ = std::thread([this] { run(); });
}

void DashboardServer::stop() {
  if (!running_.exchange(false)) return;
  if (th_.joinable()) th_.join();
  ::close(dash_fd_);
  ::close(prim_fd_);
}

std::string DashboardServer::handle(const std::string& raw) {
  std::string cmd = raw;
  while (!cmd.empty() && (cmd.back() == '\r' || cmd.back() == ' ')) cmd.pop_back();
  const std::int32_t smode = robot_.safety_mode();
  const bool pstop = smode == 3;
  const bool remote = !local_.load();
  if (cmd == "power on") {
    if (!remote) return "Failed to execute: power on (not in remote control)";
    if (robot_.robot_mode() == 3 && smode != 7 && smode != 9) robot_.set_robot_mode(5);
    return "Powering on";
  }
  if (cmd == "power off") {
    if (!remote) return "Failed to execute: power off (not in remote control)";
    robot_.set_robot_mode(3);
    robot_.stop_program();
    return "Powering off";
  }
  if (cmd == "brake release") {
    if (!remote) return "Failed to execute: brake release (not in remote control)";
    if (robot_.robot_mode() == 5 || robot_.robot_mode() == 7) robot_.set_robot_mode(7);
    return "Brake releasing";
  }
  if (cmd == "play") {
    if (!remote || robot_.robot_mode() != 7 || (smode != 1 && smode != 2) ||
        !robot_.replay_program())
      return "Failed to execute: play";
    return "Starting program";
  }
  if (cmd == "stop") {
    robot_.stop_program();
    return "Stopped";
  }
  if (cmd == "pause") {
    robot_.stop_program();
    return "Pausing program";
  }
  if (cmd == "unlock protective stop") {
    if (!pstop) return "Protective stop releasing";
    if (robot_.time_s() - robot_.protective_stop_time() < 5.0) {
      return "Cannot unlock protective stop until 5s after occurrence. Always inspect cause of "
             "protective stop before unlocking";
    }
    robot_.unlock_protective_stop();
    popup_ = true;
    return "Protective stop releasing";
  }
  if (cmd == "restart safety") {
    if (smode == 9 || smode == 8) robot_.clear_safety(SafetyEvent::kSafetyFault);
    return "Restarting safety";
  }
  if (cmd == "close safety popup") {
    popup_ = false;
    return "closing safety popup";
  }
  if (cmd == "robotmode") return std::string("Robotmode: ") + mode_name(robot_.robot_mode());
  if (cmd == "safetystatus") return std::string("Safetystatus: ") + safety_name(smode);
  if (cmd == "safetymode") return std::string("Safetymode: ") + safety_name(smode);
  if (cmd == "programState") {
    const std::string name = robot_.program_name();
    return std::string(robot_.program_running() ? "PLAYING " : "STOPPED ") +
           (name.empty() ? "<unnamed>" : name);
  }
  if (cmd == "running")
    return std::string("Program running: ") + (robot_.program_running() ? "true" : "false");
  if (cmd == "is in remote control") return remote ? "true" : "false";
  if (cmd == "PolyscopeVersion") return "URSoftware 5.15.0.0 (robocut-sim)";
  if (cmd == "get robot model") return "UR5";
  if (cmd == "quit") return "Disconnected";
  return "could not understand: '" + cmd + "'";
}

void DashboardServer::run() {
  pthread_setname_np(pthread_self(), "sim-dashboard");
  struct Client {
    int fd;
    bool primary;
    std::string in;
    std::vector<std::uint8_t> out;
    std::chrono::steady_clock::time_point last_rx{};
  };
  std::vector<Client> clients;
  const auto send_to = [](Client& c, const std::vector<std::uint8_t>& b) {
    c.out.insert(c.out.end(), b.begin(), b.end());
  };
  const auto broadcast = [&](const std::vector<std::uint8_t>& b) {
    for (auto& c : clients)
      if (c.primary) send_to(c, b);
  };
  const auto submit_program = [&](Client& c, const ProgramModel& m) {
    if (local_.load()) {
      ++refused_;
      send_to(c, primary::encode_error_code(now_us(), primary::kCodeLocalControl, 0,
                                            primary::kLevelWarning,
                                            "Socket is read-only: the robot is in local control"));
    } else if (const std::string why = robot_.request_program(m); !why.empty()) {
      ++refused_;
      send_to(c, primary::encode_error_code(now_us(), 0, 0, primary::kLevelFault,
                                            "cannot start " + m.name + ": " + why));
    } else {
      ++scripts_;
    }
  };
  std::uint64_t starts = robot_.program_starts(), stops = robot_.program_stops();
  std::uint64_t watchdogs = robot_.watchdog_stops();
  auto last_state = std::chrono::steady_clock::now();
  while (running_.load()) {
    std::vector<pollfd> pf{{dash_fd_, POLLIN, 0}, {prim_fd_, POLLIN, 0}};
    for (const auto& c : clients)
      pf.push_back({c.fd, static_cast<short>(POLLIN | (c.out.empty() ? 0 : POLLOUT)), 0});
    (void)::poll(pf.data(), pf.size(), 20);
    const std::size_t polled = clients.size();  // clients accepted below were not polled yet
    for (int k = 0; k < 2; ++k) {
      if ((pf[static_cast<std::size_t>(k)].revents & POLLIN) == 0) continue;
      const int fd =
          ::accept4(k == 0 ? dash_fd_ : prim_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
      if (fd < 0) continue;
      Client c{fd, k == 1, {}, {}, {}};
      if (k == 0) {
        const std::string banner = "Connected: Universal Robots Dashboard Server\n";
        c.out.assign(banner.begin(), banner.end());
      } else {
        send_to(c, primary::encode_version(now_us(), "URControl", 5, 15, 0, 0));
      }
      clients.push_back(std::move(c));
    }
    for (std::size_t i = 0; i < polled; ++i) {
      auto& c = clients[i];
      if ((pf[i + 2].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
        ::close(c.fd);
        c.fd = -1;
        continue;
      }
      if (n < 0) continue;
      c.in.append(buf, static_cast<std::size_t>(n));
      if (c.primary) {
        c.last_rx = std::chrono::steady_clock::now();
        // A program that compiles starts once its top-level `end` has arrived (whole lines).
        const auto last_nl = c.in.rfind('\n');
        if (last_nl == std::string::npos) continue;
        const ParsedProgram pp = parse_program(c.in.substr(0, last_nl + 1));
        if (pp.complete && !pp.error) {
          c.in.clear();
          submit_program(c, pp.model);
        }
        continue;
      }
      std::size_t nl;
      while ((nl = c.in.find('\n')) != std::string::npos) {
        const std::string line = c.in.substr(0, nl);
        c.in.erase(0, nl + 1);
        const std::string reply = handle(line) + "\n";
        c.out.insert(c.out.end(), reply.begin(), reply.end());
        if (line.rfind("quit", 0) == 0) {
          (void)::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL);
          ::close(c.fd);
          c.fd = -1;
          break;
        }
      }
    }
    // Text that stopped arriving without forming a program: compile it as it is (the error).
    const auto quiet = std::chrono::steady_clock::now() - std::chrono::milliseconds(100);
    for (auto& c : clients) {
      if (!c.primary || c.fd < 0 || c.in.empty() || c.last_rx > quiet) continue;
      ParsedProgram pp = parse_program(c.in + "\n");
      if (!pp.error && !pp.complete) {
        const int lines = static_cast<int>(std::count(c.in.begin(), c.in.end(), '\n')) + 1;
        pp.error = ProgramError{
            lines, 1,
            "syntax_error_on_line:" + std::to_string(lines) + ": the program's end is missing"};
      }
      c.in.clear();
      if (pp.error) {
        ++refused_;
        send_to(c, primary::encode_runtime_exception(now_us(), pp.error->line, pp.error->column,
                                                     pp.error->text));
      } else {
        submit_program(c, pp.model);
      }
    }
    // What the controller tells every primary client: program starts and stops, state.
    const std::string name = robot_.program_name();
    for (; starts < robot_.program_starts(); ++starts)
      broadcast(primary::encode_key(now_us(), "PROGRAM_XXX_STARTED", name));
    if (watchdogs < robot_.watchdog_stops()) {
      watchdogs = robot_.watchdog_stops();
      // The simulator's wording (the controller's exact text is not known here).
      char text[128];
      std::snprintf(text, sizeof text,
                    "RTDE input watchdog: input_int_register_25 not updated within %g s: "
                    "program stopped",
                    robot_.watchdog_period_s());
      broadcast(primary::encode_text(now_us(), text));
    }
    for (; stops < robot_.program_stops(); ++stops)
      broadcast(primary::encode_key(now_us(), "PROGRAM_XXX_STOPPED", name));
    const auto now = std::chrono::steady_clock::now();
    if (now - last_state >= std::chrono::milliseconds(100)) {
      last_state = now;
      broadcast(primary::encode_robot_state(now_us(),
                                            static_cast<std::uint8_t>(robot_.robot_mode()),
                                            robot_.safety_mode() == 3, robot_.program_running()));
    }
    for (auto& c : clients) {
      if (c.fd < 0 || c.out.empty()) continue;
      const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n > 0) c.out.erase(c.out.begin(), c.out.begin() + n);
      if ((n < 0 && errno != EAGAIN) || c.out.size() > (1U << 20)) {
        ::close(c.fd);  // a client that does not read is dropped, as the controller does
        c.fd = -1;
      }
    }
    std::erase_if(clients, [](const Client& c) { return c.fd < 0; });
  }
  for (auto& c : clients) ::close(c.fd);
}

}  // namespace robocut::sim
