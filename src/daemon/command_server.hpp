// The command socket: a Unix stream socket speaking JSON lines (docs/api.md). This room owns the
// transport and its fairness rules; what a request means is the handler's business.
//
// Fairness: per wake-up a client gets one read of at most kReadChunk bytes, and at most
// kLinesPerWake of its requests are handled; a client with kMaxQueuedLines waiting is not read
// until they are (its socket buffer fills and it blocks, not the others). Stops are taken out of
// every queue first. A client that does not read its replies (4 MiB pending) is dropped.
//
// Thread contract: the command thread only.
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace robocut::daemon {

struct Client {
  int fd = -1;
  std::uint64_t id = 0;
  std::string in, out;
  struct Line {
    std::string text;
    bool too_long = false;  // the place of a line that was over kMaxRequestBytes
  };
  std::deque<Line> lines;   // complete requests not yet handled (oldest first)
  bool discarding = false;  // inside an over-long line
  bool subscribed = false;
  bool may_move = false;  // root, our own uid, or a member of the command group
  bool closing = false;   // close once `out` is flushed
  uid_t uid = 0;
  pid_t pid = 0;
};

class CommandServer {
 public:
  static constexpr std::size_t kReadChunk = 8192;
  static constexpr std::size_t kLinesPerWake = 16;
  static constexpr std::size_t kMaxQueuedLines = 64;
  static constexpr std::size_t kMaxClients = 256;
  static constexpr std::size_t kMaxPendingOutput = 4 * 1024 * 1024;

  /// Handles one request line (never throws: the server turns an exception into an error reply).
  using Handler = std::function<void(Client&, const std::string&)>;
  /// Called for a request line the server refused itself (too long) or whose handler threw.
  using ErrorReply = std::function<void(Client&, const std::string& code, const std::string&)>;

  CommandServer() = default;
  ~CommandServer() { close(); }
  CommandServer(const CommandServer&) = delete;
  CommandServer& operator=(const CommandServer&) = delete;

  /// Bind `path` (0660; group `gid` if `group_found`). A socket file nobody answers on is
  /// replaced; one that answers is another daemon: IoError.
  void open(const std::string& path, bool group_found, gid_t gid, const std::string& group_name);
  /// Wait at most `timeout_ms` for clients (and `extra_fd`, if >= 0, whose readiness is returned),
  /// accept and read. 0 ms when requests are already waiting.
  bool wait(int timeout_ms, int extra_fd);
  /// Handle queued requests by the fairness rules.
  void handle_queued(const Handler& h, const ErrorReply& err);
  /// Send what is pending and close the clients that are done.
  void flush();
  void close();

  void send_line(Client& c, const std::string& line);
  /// `line` to every subscriber, and to client `waiter` (its job's events) if not 0.
  void broadcast(const std::string& line, std::uint64_t waiter);
  Client* by_id(std::uint64_t id);
  [[nodiscard]] std::size_t clients() const noexcept { return clients_.size(); }
  [[nodiscard]] std::uint64_t clients_total() const noexcept { return clients_total_; }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  void accept_clients();
  void read_client(Client& c);
  void handle_line(Client& c, const Client::Line& line, const Handler& h, const ErrorReply& err);
  [[nodiscard]] bool requests_waiting() const;
  bool peer_may_move(int fd, Client& c) const;
  void flush_client(Client& c);

  int listen_fd_ = -1;
  bool bound_ = false;  // we created the socket file (and so remove it)
  std::string path_;
  bool group_found_ = false;
  gid_t gid_ = static_cast<gid_t>(-1);
  std::map<int, Client> clients_;  // by fd
  std::uint64_t next_client_ = 1;
  std::uint64_t clients_total_ = 0;
  std::vector<pollfd> pfds_;
};

}  // namespace robocut::daemon
