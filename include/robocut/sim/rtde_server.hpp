// The robot side of robocut-sim serve: an RTDE server (protocol v2) that behaves as the UR
// controller does, over a backend that supplies and accepts field values.
//  - several clients at once; per-connection input recipe ids 1..N in set-up order; one output
//    recipe per connection (id 1);
//  - real type strings in replies; NOT_FOUND for unknown names; IN_USE (recipe id 0) for inputs
//    another connection owns;
//  - start refused without an output recipe; output every floor(500 / f) cycles with a 2 ms
//    timestamp step; the latest data when a cycle is skipped;
//  - a client that stops reading is disconnected (send buffer full for 1 s);
//  - stream reassembly: packages split over reads, several per read.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>
#include <thread>

#include "robocut/ur/rtde_codec.hpp"

namespace robocut::sim {

class RtdeBackend {
 public:
  virtual ~RtdeBackend() = default;
  /// Type of output field `name`; false if the controller has no such field (NOT_FOUND).
  virtual bool output_type(std::string_view name, ur::rtde::FieldType& t) const = 0;
  /// Its current value, big-endian, field_size(t) bytes.
  virtual void output_value(std::string_view name, std::uint8_t* out) const = 0;
  virtual bool input_type(std::string_view name, ur::rtde::FieldType& t) const = 0;
  virtual void input_value(std::string_view name, const std::uint8_t* in) = 0;
  /// One 2 ms controller cycle at controller time `t_s`; `inputs_seen` says whether any input
  /// package arrived since the last cycle (for the program's watchdog).
  virtual void cycle(double t_s, bool inputs_seen) = 0;
};

struct RtdeServerOptions {
  int port = 0;                              ///< 0 = kernel-assigned
  std::uint32_t version[4] = {5, 15, 0, 0};  ///< PolyScope 5.15 controller version
  int stall_close_ms = 1000;                 ///< close a client whose socket stayed full this long
  int send_buffer = 64 * 1024;
  int rt_priority = 0;  ///< SCHED_FIFO priority of the server thread (0 = SCHED_OTHER)
};

struct RtdeServerStats {
  std::uint64_t connections = 0, closed_not_reading = 0, data_packages_sent = 0,
                inputs_received = 0;
  std::uint64_t cycles = 0, malformed = 0;
};

class RtdeServer {
 public:
  RtdeServer(RtdeServerOptions opt, RtdeBackend& backend);
  ~RtdeServer();
  void start();  ///< bind and run; throws IoError naming the port
  void stop();
  [[nodiscard]] int port() const noexcept { return port_; }
  [[nodiscard]] RtdeServerStats stats() const;
  /// Fault knobs.
  void drop_connections() noexcept { drop_.store(true); }
  void skip_cycles(int n) noexcept { skip_.store(n); }

  /// -1 before the server thread ran (or real time not asked for), 0 SCHED_OTHER, 1 SCHED_FIFO.
  [[nodiscard]] int realtime() const noexcept { return realtime_.load(); }

 private:
  void run();
  RtdeServerOptions opt_;
  RtdeBackend& backend_;
  int listen_fd_ = -1;
  int port_ = 0;
  std::thread th_;
  std::atomic<bool> running_{false};
  std::atomic<int> realtime_{-1};
  std::atomic<bool> drop_{false};
  std::atomic<int> skip_{0};
  std::atomic<std::uint64_t> connections_{0}, closed_{0}, sent_{0}, inputs_{0}, cycles_{0},
      malformed_{0};
};

}  // namespace robocut::sim
