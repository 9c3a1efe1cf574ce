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
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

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

/// The controller's side of the RTDE protocol without sockets: the recipes, replies and data
/// packages of every connection, and who owns which input field. RtdeServer runs it on its
/// thread for each package that arrives and each 2 ms cycle; the fuzz target
/// (tests/fuzz/rtde_server_fuzz.cpp) drives it with arbitrary packages. Thread contract: one
/// thread calls everything.
class RtdeServerProtocol {
 public:
  struct Field {
    std::string name;
    ur::rtde::FieldType type;
  };
  /// One client connection's protocol state.
  struct Connection {
    int id = 0;
    std::vector<Field> outputs;  ///< the output recipe (id 1); empty until one is accepted
    int divisor = 1;             ///< a data package every `divisor` cycles
    bool started = false;
    std::vector<std::vector<Field>> input_recipes;  ///< recipe id = index + 1
    std::vector<std::uint8_t> tx;                   ///< reply bytes for the socket
  };

  RtdeServerProtocol(const RtdeServerOptions& opt, RtdeBackend& backend)
      : opt_(opt), backend_(backend) {}
  /// A new connection's state (ids 1, 2, ...).
  Connection open() { return Connection{next_id_++, {}, 1, false, {}, {}}; }
  /// The connection is gone: the input fields it owned are free again.
  void release(const Connection& c);
  /// One package from `c`: its reply (if the controller sends one) appended to c.tx; a
  /// malformed package is counted and answered as the controller does (not at all).
  void handle(Connection& c, const ur::rtde::Package& p);
  /// Cycle `cycle` at controller time `t_s`: a data package on c.tx if `c` is started and its
  /// divisor is due. Returns whether one was queued.
  bool emit_data(Connection& c, std::uint64_t cycle, double t_s);
  /// Whether an input package arrived since the last call (the program's watchdog).
  bool take_inputs_seen() noexcept { return std::exchange(inputs_seen_, false); }
  [[nodiscard]] std::uint64_t malformed() const noexcept { return malformed_; }
  [[nodiscard]] std::uint64_t inputs() const noexcept { return inputs_; }

 private:
  /// Fields of `names` typed by `lookup`; false when one is unknown or the recipe does not fit
  /// one package.
  template <class Lookup>
  bool recipe(std::string_view names, Lookup lookup, std::vector<Field>& fields,
              std::string& types) const;
  RtdeServerOptions opt_;
  RtdeBackend& backend_;
  std::map<std::string, int, std::less<>> owner_;  ///< input field -> connection id
  int next_id_ = 1;
  bool inputs_seen_ = false;
  std::uint64_t malformed_ = 0, inputs_ = 0;
  std::uint8_t out_[ur::rtde::kMaxPackage];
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
