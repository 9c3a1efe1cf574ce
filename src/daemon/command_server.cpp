#include "command_server.hpp"

#include <grp.h>
#include <poll.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <cerrno>
#include <cstring>

#include "robocut/common/error.hpp"
#include "robocut/daemon/api.hpp"

namespace robocut::daemon {

void CommandServer::open(const std::string& path, bool group_found, gid_t gid,
                         const std::string& group_name) {
  path_ = path;
  group_found_ = group_found;
  gid_ = gid;
  listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (listen_fd_ < 0) throw IoError("socket(AF_UNIX): " + errno_text(errno));
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  // A socket file left by a daemon that died: remove it, unless someone still answers.
  if (::access(path.c_str(), F_OK) == 0) {
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const bool alive = ::connect(probe, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;  // NOLINT
    ::close(probe);
    if (alive) {
      throw IoError("another robocutd is answering on " + path +
                    ": stop it first (systemctl stop robocutd) or use --socket");
    }
    ::unlink(path.c_str());
  }
  const mode_t old = ::umask(0117);
  const int rc = ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);  // NOLINT
  const int e = errno;
  ::umask(old);
  if (rc != 0) {
    throw IoError("cannot create the command socket " + path + ": " + errno_text(e) +
                  (e == ENOENT ? " (its directory does not exist: create it, or let systemd's "
                                 "RuntimeDirectory= do it)"
                               : ""));
  }
  bound_ = true;
  ::chmod(path.c_str(), 0660);
  if (group_found && ::chown(path.c_str(), static_cast<uid_t>(-1), gid) != 0) {
    spdlog::warn("cannot give {} to group {}: {}", path, group_name, errno_text(errno));
  }
  if (::listen(listen_fd_, 64) != 0) throw IoError("listen " + path + ": " + errno_text(errno));
}

void CommandServer::close() {
  for (auto& [fd, c] : clients_) {
    flush_client(c);
    ::close(fd);
  }
  clients_.clear();
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    if (bound_) ::unlink(path_.c_str());
    bound_ = false;
    listen_fd_ = -1;
  }
}

bool CommandServer::wait(int timeout_ms, int extra_fd) {
  pfds_.clear();
  pfds_.push_back({listen_fd_, POLLIN, 0});
  pfds_.push_back({extra_fd, POLLIN, 0});  // a negative fd is ignored by poll
  for (auto& [fd, c] : clients_)
    pfds_.push_back({fd, static_cast<short>(POLLIN | (c.out.empty() ? 0 : POLLOUT)), 0});
  (void)::poll(pfds_.data(), pfds_.size(), requests_waiting() ? 0 : timeout_ms);
  if (pfds_[0].revents & POLLIN) accept_clients();
  for (std::size_t i = 2; i < pfds_.size(); ++i) {
    auto it = clients_.find(pfds_[i].fd);
    if (it == clients_.end()) continue;
    if (pfds_[i].revents & (POLLIN | POLLHUP | POLLERR)) read_client(it->second);
  }
  return (pfds_[1].revents & POLLIN) != 0;
}

bool CommandServer::peer_may_move(int fd, Client& c) const {
  ucred cr{};
  socklen_t len = sizeof cr;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cr, &len) != 0) return false;
  c.uid = cr.uid;
  c.pid = cr.pid;
  if (cr.uid == 0 || cr.uid == ::geteuid()) return true;
  if (!group_found_) return false;
  if (cr.gid == gid_) return true;
  std::vector<char> buf(16384);
  passwd pw{};
  passwd* res = nullptr;
  if (getpwuid_r(cr.uid, &pw, buf.data(), buf.size(), &res) != 0 || res == nullptr) return false;
  int n = 64;
  std::vector<gid_t> groups(static_cast<std::size_t>(n));
  if (getgrouplist(pw.pw_name, pw.pw_gid, groups.data(), &n) < 0) {
    groups.resize(static_cast<std::size_t>(n));
    if (getgrouplist(pw.pw_name, pw.pw_gid, groups.data(), &n) < 0) return false;
  }
  for (int i = 0; i < n; ++i)
    if (groups[static_cast<std::size_t>(i)] == gid_) return true;
  return false;
}

void CommandServer::accept_clients() {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    Client c;
    c.fd = fd;
    c.id = next_client_++;
    c.may_move = peer_may_move(fd, c);
    ++clients_total_;
    if (clients_.size() >= kMaxClients) {
      const std::string e =
          error_reply({errc::kBusy, "too many clients (256): close some connections", ""}) + "\n";
      (void)!::send(fd, e.data(), e.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      ::close(fd);
      continue;
    }
    clients_.emplace(fd, std::move(c));
  }
}

void CommandServer::read_client(Client& c) {
  if (c.closing || c.lines.size() >= kMaxQueuedLines) return;
  char buf[kReadChunk];
  const ssize_t n = ::recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
  if (n == 0) {
    c.closing = true;
    c.out.clear();
    return;
  }
  if (n < 0) {
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      c.closing = true;
      c.out.clear();
    }
    return;
  }
  for (ssize_t i = 0; i < n; ++i) {
    const char ch = buf[i];
    if (ch == '\n') {
      if (c.discarding) {
        c.discarding = false;
      } else {
        std::string line;
        line.swap(c.in);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (!line.empty()) c.lines.push_back({std::move(line), false});
      }
      continue;
    }
    if (c.discarding) continue;
    c.in.push_back(ch);
    if (c.in.size() > kMaxRequestBytes) {
      c.in.clear();
      c.discarding = true;
      c.lines.push_back({"", true});  // answered in its turn
    }
  }
}

void CommandServer::handle_line(Client& c, const Client::Line& line, const Handler& h,
                                const ErrorReply& err) {
  if (line.too_long) {
    err(c, errc::kTooLong,
        "request longer than " + std::to_string(kMaxRequestBytes) +
            " bytes: discarded up to the next newline");
    return;
  }
  // One request, whatever it contains: an exception is an error reply, never the end of the
  // command loop.
  try {
    h(c, line.text);
  } catch (const std::exception& e) {
    spdlog::error("request from client {} failed: {}", c.id, printable(e.what(), 300));
    err(c, errc::kInternal, std::string("the request failed: ") + printable(e.what()));
  }
}

void CommandServer::handle_queued(const Handler& h, const ErrorReply& err) {
  for (auto& [fd, c] : clients_) {
    if (c.closing) continue;
    for (auto it = c.lines.begin(); it != c.lines.end();) {
      if (!it->too_long && it->text.find("\"stop\"") != std::string::npos &&
          is_stop_request(it->text)) {
        const Client::Line line = std::move(*it);
        it = c.lines.erase(it);
        handle_line(c, line, h, err);
      } else {
        ++it;
      }
    }
  }
  for (auto& [fd, c] : clients_) {
    for (std::size_t k = 0; k < kLinesPerWake && !c.lines.empty() && !c.closing; ++k) {
      const Client::Line line = std::move(c.lines.front());
      c.lines.pop_front();
      handle_line(c, line, h, err);
    }
    if (c.closing) c.lines.clear();  // a client being dropped is not served
  }
}

bool CommandServer::requests_waiting() const {
  for (const auto& [fd, c] : clients_)
    if (!c.lines.empty() && !c.closing) return true;
  return false;
}

void CommandServer::send_line(Client& c, const std::string& line) {
  if (c.out.size() > kMaxPendingOutput) {
    if (!c.closing) spdlog::warn("client {} does not read its replies: dropped", c.id);
    c.closing = true;
    c.out.clear();
    return;
  }
  c.out += line;
  c.out += '\n';
}

void CommandServer::broadcast(const std::string& line, std::uint64_t waiter) {
  for (auto& [fd, c] : clients_) {
    if (c.subscribed || (waiter != 0 && c.id == waiter)) send_line(c, line);
  }
}

Client* CommandServer::by_id(std::uint64_t id) {
  for (auto& [fd, c] : clients_)
    if (c.id == id) return &c;
  return nullptr;
}

void CommandServer::flush_client(Client& c) {
  while (!c.out.empty()) {
    const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n <= 0) {
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
        c.closing = true;
        c.out.clear();
      }
      return;
    }
    c.out.erase(0, static_cast<std::size_t>(n));
  }
}

void CommandServer::flush() {
  for (auto& [fd, c] : clients_) flush_client(c);
  for (auto it = clients_.begin(); it != clients_.end();) {
    if (it->second.closing && it->second.out.empty()) {
      ::close(it->first);
      it = clients_.erase(it);
    } else {
      ++it;
    }
  }
}

}  // namespace robocut::daemon
