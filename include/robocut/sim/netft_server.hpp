// The sensor side of robocut-sim serve: answers ATI Net F/T RDT on a UDP port as the device does.
// Start (real-time 0x0002, buffered 0x0003, Axia single 0x0001), stop, device bias (0x0042),
// sample counts, rdt_sequence from 1 per request, a free-running ft_sequence, the one-client rule
// (a command from another address redirects the stream there). Fault knobs for tests.
//
// Thread contract: start()/stop() from one thread; the server runs its own thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>

namespace robocut::sim {

struct NetFtServerOptions {
  int port = 0;               ///< 0 = kernel-assigned (tests)
  double rate_hz = 1000;      ///< record rate (1..7000)
  int buffered_records = 10;  ///< records per datagram in buffered mode
  // Fault knobs.
  int drop_every = 0;           ///< drop every Nth datagram (deterministic loss), 0 = off
  double loss_probability = 0;  ///< random loss per datagram
  int burst_every = 0;          ///< every N datagrams drop a burst ...
  int burst_length = 0;         ///< ... of this many
  double delay_ms = 0;          ///< hold each datagram this long before sending
  bool stuck = false;           ///< values frozen and ft_sequence stalled
  bool saturate = false;        ///< status word reports transducer saturation (bit 17)
  double silence_after_s = -1;  ///< stop sending this long after the stream starts (-1 = never)
  std::uint64_t seed = 1;
  int rt_priority = 0;  ///< SCHED_FIFO priority of the server thread (0 = SCHED_OTHER)
  /// The sensor's web server (GET /netftapi2.xml): TCP port on 127.0.0.1, 0 = kernel-assigned,
  /// -1 = none. It states these counts and units, as the real sensor's page does.
  int http_port = -1;
  double counts_per_force = 1e6, counts_per_torque = 1e6;
  std::string force_unit = "N", torque_unit = "Nm";
};

struct NetFtServerStats {
  std::uint64_t commands = 0, datagrams_sent = 0, records_sent = 0, dropped = 0, bad_requests = 0;
  std::uint64_t biases = 0, redirects = 0;
  /// Records the sensor produced while this server's thread overslept beyond the 100 ms it makes
  /// up for: never sent, a sequence gap at the receiver (as a host stall of that length gives).
  std::uint64_t skipped = 0;
};

class NetFtServer {
 public:
  /// `sample` fills the six counts of the current reading (called on the server thread).
  using SampleFn = std::function<void(std::int32_t counts[6])>;
  NetFtServer(NetFtServerOptions opt, SampleFn sample);
  ~NetFtServer();
  /// Bind and start the thread; throws IoError naming the port.
  void start();
  void stop();
  [[nodiscard]] int port() const noexcept { return port_; }
  [[nodiscard]] double rate_hz() const noexcept { return opt_.rate_hz; }
  /// The web server's port (-1 when there is none).
  [[nodiscard]] int http_port() const noexcept { return http_port_; }
  [[nodiscard]] NetFtServerStats stats() const;
  /// Change a fault knob while running (tests).
  void set_saturate(bool on) noexcept { saturate_.store(on); }
  void set_silent(bool on) noexcept { silent_.store(on); }

  /// -1 before the server thread ran (or real time not asked for), 0 SCHED_OTHER, 1 SCHED_FIFO.
  [[nodiscard]] int realtime() const noexcept { return realtime_.load(); }

 private:
  void run();
  void serve_http();
  NetFtServerOptions opt_;
  int http_fd_ = -1;
  int http_port_ = -1;
  std::thread http_th_;
  SampleFn sample_;
  int fd_ = -1;
  int port_ = 0;
  std::thread th_;
  std::atomic<bool> running_{false};
  std::atomic<int> realtime_{-1};
  std::atomic<bool> saturate_{false};
  std::atomic<bool> silent_{false};
  std::atomic<std::uint64_t> skipped_{0};
  std::atomic<std::uint64_t> commands_{0}, datagrams_{0}, records_{0}, dropped_{0}, bad_{0},
      biases_{0}, redirects_{0};
};

}  // namespace robocut::sim
