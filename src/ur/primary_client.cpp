#include "robocut/ur/primary_client.hpp"

#include <poll.h>
#include <pthread.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>

#include "robocut/common/error.hpp"
#include "tcp.hpp"

namespace robocut::ur {

using primary::Message;
using primary::MessageType;

PrimaryClient::PrimaryClient(std::string host, int port, int timeout_ms)
    : host_(std::move(host)), port_(port), timeout_ms_(timeout_ms) {}

PrimaryClient::~PrimaryClient() { disconnect(); }

void PrimaryClient::connect() {
  disconnect();
  fd_ = detail::open_tcp(host_, port_, "primary interface");
  running_ = true;
  connected_ = true;
  th_ = std::thread([this] { run(); });
}

void PrimaryClient::disconnect() {
  running_ = false;
  if (th_.joinable()) th_.join();
  if (fd_ >= 0) {
    // An orderly close after the stream was read: the controller sees a client leaving, not a
    // connection reset with its state packets unread.
    ::shutdown(fd_, SHUT_WR);
    ::close(fd_);
  }
  fd_ = -1;
  connected_ = false;
}

void PrimaryClient::run() {
  pthread_setname_np(pthread_self(), "rc-primary");
  primary::Reassembler rx;
  std::vector<std::uint8_t> pkg;
  std::uint8_t buf[16384];
  while (running_.load()) {
    pollfd p{fd_, POLLIN, 0};
    const int pr = ::poll(&p, 1, 50);
    if (pr <= 0) continue;
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN)) {
      connected_ = false;
      cv_.notify_all();
      return;
    }
    if (n < 0) continue;
    rx.feed(buf, static_cast<std::size_t>(n));
    while (rx.next(pkg)) {
      Message m;
      bool bad = false;
      if (!primary::decode(pkg, m, bad)) {
        if (bad) malformed_.fetch_add(1);
        continue;
      }
      const std::lock_guard<std::mutex> l(mu_);
      if (m.type == MessageType::kVersion) {
        version_ = primary::describe(m);
        continue;
      }
      inbox_.push_back(m);
      log_.push_back(m);
      while (log_.size() > 256) log_.pop_front();  // a client that never drains keeps the newest
      while (inbox_.size() > 256) inbox_.pop_front();
      cv_.notify_all();
    }
    if (rx.error()) {
      malformed_.fetch_add(1);
      connected_ = false;  // a length that cannot be resynchronised: the stream is lost
      cv_.notify_all();
      return;
    }
  }
}

void PrimaryClient::upload(const std::string& script, const std::string& program, int timeout_ms) {
  const std::string where = host_ + ":" + std::to_string(port_);
  if (!connected_.load()) connect();
  {
    const std::lock_guard<std::mutex> l(mu_);
    inbox_.clear();  // only what the controller says about this upload counts
  }
  std::string text = script;
  if (text.empty() || text.back() != '\n') text += '\n';
  std::size_t off = 0;
  while (off < text.size()) {
    const ssize_t n = ::send(fd_, text.data() + off, text.size() - off, MSG_NOSIGNAL);
    if (n <= 0) {
      if (n < 0 && errno == EINTR) continue;
      throw IoError("sending the control program to the primary interface at " + where +
                    " failed: " + errno_text(errno));
    }
    off += static_cast<std::size_t>(n);
  }
  std::unique_lock<std::mutex> l(mu_);
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    while (!inbox_.empty()) {
      const Message m = inbox_.front();
      inbox_.pop_front();
      switch (m.type) {
        case MessageType::kRuntimeException:
          throw RobotError("the controller at " + where + " refused the control program '" +
                           program + "': " + primary::describe(m) +
                           " (the program file is robot.control_script)");
        case MessageType::kErrorCode:
          if (m.code == primary::kCodeLocalControl) {
            throw RobotError(
                "the controller at " + where +
                " refused the control program: " + primary::describe(m) +
                "; the robot is in local control: switch the teach pendant to remote control "
                "(Settings > System > Remote Control), then start robocutd again");
          }
          if (m.level >= primary::kLevelViolation && m.level < primary::kLevelDevelBase) {
            throw RobotError("the controller at " + where + " reported an error while starting '" +
                             program + "': " + primary::describe(m));
          }
          break;
        case MessageType::kKey:
          // A STOPPED before our STARTED is the program this one replaces (same name).
          if (m.text == program && m.title == "PROGRAM_XXX_STARTED") return;
          break;
        default:
          break;
      }
    }
    if (!connected_.load()) {
      throw IoError("the primary interface at " + where +
                    " closed the connection before the control program started");
    }
    if (cv_.wait_until(l, until) == std::cv_status::timeout && inbox_.empty()) {
      throw RobotError("the controller at " + where + " did not report '" + program +
                       "' started within " + std::to_string(timeout_ms) +
                       " ms (robot powered on, brakes released, in remote control?)");
    }
  }
}

std::vector<Message> PrimaryClient::drain() {
  const std::lock_guard<std::mutex> l(mu_);
  std::vector<Message> out(log_.begin(), log_.end());
  log_.clear();
  return out;
}

std::string PrimaryClient::controller_version() const {
  const std::lock_guard<std::mutex> l(mu_);
  return version_;
}

}  // namespace robocut::ur
