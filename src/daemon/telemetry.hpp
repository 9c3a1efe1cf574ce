// Live telemetry: the control loop's status snapshot as JSON over UDP, one flat object per
// datagram, at [telemetry] rate_hz (PlotJuggler's UDP JSON source reads it; docs/operations.md).
// Its own thread at normal priority reads the snapshot (a latest-value slot, lock-free) and
// sends without blocking; nothing touches the real-time threads. A send that fails (nobody
// listening, a full buffer) is counted, never retried.
#pragma once

#include <netinet/in.h>

#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include "robocut/common/config.hpp"
#include "robocut/daemon/control_loop.hpp"

namespace robocut::daemon {

class Telemetry {
 public:
  /// Opens the socket; throws IoError naming the address when it cannot.
  Telemetry(const common::TelemetryConfig& cfg, const ControlLoop& loop);
  ~Telemetry();
  Telemetry(const Telemetry&) = delete;
  Telemetry& operator=(const Telemetry&) = delete;
  void start();
  void stop();
  [[nodiscard]] std::uint64_t sent() const noexcept { return sent_.load(); }
  [[nodiscard]] std::uint64_t failed() const noexcept { return failed_.load(); }
  [[nodiscard]] std::string target() const;
  /// One datagram's text for a snapshot (tests, and the sender).
  static std::string datagram(const Status& s, std::uint64_t seq, double wall_s, double t_s);

 private:
  void run();
  common::TelemetryConfig cfg_;
  const ControlLoop& loop_;
  int fd_ = -1;
  sockaddr_in dst_{};
  std::thread th_;
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> sent_{0}, failed_{0};
};

}  // namespace robocut::daemon
