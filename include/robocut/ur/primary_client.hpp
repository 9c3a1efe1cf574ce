// Primary interface client (TCP 30001): uploads the control program and reports what the
// controller says about it.
//
// connect() opens the connection and starts a reader thread (not real-time) that drains the
// controller's stream without pause (10 Hz robot state, messages) and keeps the robot messages
// robocut acts on. upload() sends a program and waits for its PROGRAM_XXX_STARTED key message;
// a runtime exception (syntax error: line and column), error C210 (the interface is read-only:
// local control) or an error code of violation or fault level is a RobotError with the
// controller's text, and so is no start within the time-out. After the upload the connection
// stays open: runtime exceptions, errors and the program's stop keep arriving for drain().
//
// Thread contract: every member from one non-RT thread (the daemon's command or learner thread);
// the reader thread is internal.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "robocut/ur/primary.hpp"

namespace robocut::ur {

class PrimaryClient {
 public:
  PrimaryClient(std::string host, int port, int timeout_ms = 2000);
  ~PrimaryClient();
  PrimaryClient(const PrimaryClient&) = delete;
  PrimaryClient& operator=(const PrimaryClient&) = delete;

  /// Connect and start reading. Throws IoError naming the endpoint.
  void connect();
  void disconnect();
  [[nodiscard]] bool connected() const noexcept { return connected_.load(); }

  /// Send `script` (which defines `program`) and wait up to `timeout_ms` for the controller to
  /// report that `program` started. Throws RobotError with the controller's text otherwise, or
  /// IoError when the connection fails.
  void upload(const std::string& script, const std::string& program, int timeout_ms);

  /// Robot messages received since the last call (runtime exceptions, error codes, key messages,
  /// texts), oldest first.
  std::vector<primary::Message> drain();
  /// The controller's version message, "" before it arrived.
  [[nodiscard]] std::string controller_version() const;
  [[nodiscard]] std::uint64_t malformed() const noexcept { return malformed_.load(); }

 private:
  void run();
  std::string host_;
  int port_, timeout_ms_;
  int fd_ = -1;
  std::thread th_;
  std::atomic<bool> running_{false}, connected_{false};
  std::atomic<std::uint64_t> malformed_{0};
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<primary::Message> inbox_;  // for upload()'s wait
  std::deque<primary::Message> log_;    // for drain()
  std::string version_;
};

}  // namespace robocut::ur
