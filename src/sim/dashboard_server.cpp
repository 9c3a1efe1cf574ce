#include "robocut/sim/dashboard_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <map>
#include <vector>

#include "robocut/common/error.hpp"

namespace robocut::sim {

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
  const bool pstop = robot_.safety_mode() == 3;
  if (cmd == "power on") {
    if (robot_.robot_mode() == 3) robot_.set_robot_mode(5);
    return "Powering on";
  }
  if (cmd == "power off") {
    robot_.set_robot_mode(3);
    brakes_released_ = false;
    robot_.set_program_running(false);
    return "Powering off";
  }
  if (cmd == "brake release") {
    if (robot_.robot_mode() == 5 || robot_.robot_mode() == 7) {
      brakes_released_ = true;
      robot_.set_robot_mode(7);
    }
    return "Brake releasing";
  }
  if (cmd == "play") {
    if (robot_.robot_mode() != 7 || pstop) return "Failed to execute: play";
    robot_.set_program_running(true);
    return "Starting program";
  }
  if (cmd == "stop") {
    robot_.set_program_running(false);
    return "Stopped";
  }
  if (cmd == "pause") {
    robot_.set_program_running(false);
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
    robot_.set_program_running(false);  // the program stops with the protective stop
    return "Protective stop releasing";
  }
  if (cmd == "close safety popup") {
    popup_ = false;
    return "closing safety popup";
  }
  if (cmd == "robotmode") return std::string("Robotmode: ") + mode_name(robot_.robot_mode());
  if (cmd == "safetystatus" || cmd == "safetymode") {
    return std::string(cmd == "safetystatus" ? "Safetystatus: " : "Safetymode: ") +
           (pstop ? "PROTECTIVE_STOP" : "NORMAL");
  }
  if (cmd == "programState")
    return std::string(robot_.program_running() ? "PLAYING " : "STOPPED ") + program_;
  if (cmd == "running")
    return std::string("Program running: ") + (robot_.program_running() ? "true" : "false");
  if (cmd == "is in remote control") return "true";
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
  };
  std::vector<Client> clients;
  while (running_.load()) {
    std::vector<pollfd> pf{{dash_fd_, POLLIN, 0}, {prim_fd_, POLLIN, 0}};
    for (const auto& c : clients) pf.push_back({c.fd, POLLIN, 0});
    if (::poll(pf.data(), pf.size(), 20) <= 0) continue;
    const std::size_t polled = clients.size();  // clients accepted below were not polled yet
    for (int k = 0; k < 2; ++k) {
      if ((pf[static_cast<std::size_t>(k)].revents & POLLIN) == 0) continue;
      const int fd = ::accept4(k == 0 ? dash_fd_ : prim_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd < 0) continue;
      if (k == 0) {
        const std::string banner = "Connected: Universal Robots Dashboard Server\n";
        ::send(fd, banner.data(), banner.size(), MSG_NOSIGNAL);
      }
      clients.push_back({fd, k == 1, {}});
    }
    for (std::size_t i = 0; i < polled; ++i) {
      if ((pf[i + 2].revents & (POLLIN | POLLHUP)) == 0) continue;
      auto& c = clients[i];
      char buf[4096];
      const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
      if (n <= 0) {
        if (c.primary && c.in.find("def robocut_control():") != std::string::npos) {
          ++scripts_;
          robot_.set_program_running(true);
        }
        ::close(c.fd);
        c.fd = -1;
        continue;
      }
      c.in.append(buf, static_cast<std::size_t>(n));
      if (c.primary) {
        // The program starts once its last line ("end" of the def) has arrived.
        if (c.in.find("def robocut_control():") != std::string::npos && c.in.size() > 0 &&
            c.in.rfind("\nend") != std::string::npos) {
          ++scripts_;
          robot_.set_program_running(true);
          c.in.clear();
        }
        continue;
      }
      std::size_t nl;
      while ((nl = c.in.find('\n')) != std::string::npos) {
        const std::string line = c.in.substr(0, nl);
        c.in.erase(0, nl + 1);
        const std::string reply = handle(line) + "\n";
        ::send(c.fd, reply.data(), reply.size(), MSG_NOSIGNAL);
        if (line.rfind("quit", 0) == 0) {
          ::close(c.fd);
          c.fd = -1;
          break;
        }
      }
    }
    std::erase_if(clients, [](const Client& c) { return c.fd < 0; });
  }
  for (auto& c : clients) ::close(c.fd);
}

}  // namespace robocut::sim
