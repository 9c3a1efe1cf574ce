// RTDE client for a UR e-Series controller (protocol v2).
//
// connect() does the full initialisation on the caller's thread (TCP_NODELAY, protocol 2, the
// controller version, the output recipe at the configured frequency, the command input recipe in
// registers 24-47, start) and then hands the socket to a receive thread that drains it without
// pause (the controller drops clients that stop reading) and publishes RobotState to a
// latest-value slot. No data package within the read deadline is a fault: the receive thread
// sends one explicit stop (the link may still carry it: a stalled receive path is not a dead
// send path), then closes the socket, and connected() turns false. A send that the kernel took
// only in part leaves half a package in the stream, which the controller would misread: the link
// is closed at once. reconnect() repeats the whole initialisation; a bare socket reconnect
// silently gets no data.
//
// Every command package carries the session token (register map, kSessionToken).
//
// Thread contract: connect/reconnect/disconnect from one (non-RT) thread; rt_latest() and
// rt_send_command() from the control thread; poll_messages() from a non-RT thread.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "robocut/rt/latest_slot.hpp"
#include "robocut/rt/rt_thread.hpp"
#include "robocut/rt/spsc_ring.hpp"
#include "robocut/ur/robot_state.hpp"

namespace robocut::ur {

struct RtdeClientOptions {
  std::string host = "127.0.0.1";
  int port = 30004;
  double frequency_hz = 500;  ///< output recipe frequency (e-Series: 1..500)
  int read_timeout_ms = 50;   ///< no data package for this long is a fault
  int setup_timeout_ms = 2000;
  std::vector<std::string> outputs = default_output_fields();
  /// Set up the command input recipe (registers 24-26, parameters). false: an observer that only
  /// reads (a second client beside robocutd, whose inputs would be IN_USE).
  bool command_inputs = true;
  bool realtime_thread = false;
  rt::RtThreadSpec thread{"rc-rtde", 84, -1, false, 64 * 1024, rt::RtPolicy::kBestEffort};
  std::int32_t session_token = 0;  ///< written into every command package (never 0 in use)
  double stop_decel_mps2 = 2.0;    ///< of the stop sent when the read deadline expires
  /// The send call (tests inject partial writes); ::send otherwise.
  ssize_t (*send_fn)(int, const void*, std::size_t, int) = nullptr;
};

struct TextMessage {
  std::uint8_t level = 3;  ///< 0 EXCEPTION, 1 ERROR, 2 WARNING, 3 INFO
  char text[200] = {};
  char source[40] = {};
};

struct RtdeStats {
  std::uint64_t packages = 0;         ///< data packages decoded
  std::uint64_t timestamp_gaps = 0;   ///< consecutive timestamps further apart than the period
  std::uint64_t deadline_faults = 0;  ///< read deadline expired
  std::uint64_t malformed = 0;
  std::uint64_t text_messages = 0;
  std::uint64_t commands_sent = 0;
  std::uint64_t send_failures = 0;
  std::uint64_t partial_sends = 0;  ///< sends the kernel took in part: the link was closed
  std::uint64_t gap_stops = 0;      ///< stops sent because the read deadline expired
  std::uint64_t connects = 0;
};

class RtdeClient {
 public:
  explicit RtdeClient(RtdeClientOptions opt);
  ~RtdeClient();
  /// Full initialisation. Throws IoError (cannot connect, time-out, connection closed) or
  /// FormatError (protocol 2 refused, NOT_FOUND / IN_USE fields, malformed reply), naming the
  /// cause.
  void connect();
  void disconnect();
  /// disconnect() + connect(): recipes, start, everything again.
  void reconnect();
  [[nodiscard]] bool connected() const noexcept {
    return connected_.load(std::memory_order_acquire);
  }

  /// Newest state; false if none has arrived on this connection. RT-safe.
  bool rt_latest(RobotState& s) const noexcept { return slot_.read(s) > 0; }
  /// Send one command package (register map, with the session token). RT-safe: pre-encoded
  /// buffer, one non-blocking send. False when not connected, when the kernel buffer is full
  /// (nothing was written: the stream is intact), or when the send was partial (the link is then
  /// closed).
  bool rt_send_command(std::int32_t cmd, std::int32_t seq, const double params[8]) noexcept;
  [[nodiscard]] std::int32_t session_token() const noexcept { return opt_.session_token; }
  /// Hand text messages from the controller to `f` (for logging). Non-RT.
  void poll_messages(const std::function<void(const TextMessage&)>& f);

  [[nodiscard]] RtdeStats stats() const;
  [[nodiscard]] const std::uint32_t* controller_version() const noexcept { return version_; }
  [[nodiscard]] const Recipe& output_recipe() const noexcept { return out_recipe_; }
  [[nodiscard]] const Recipe& input_recipe() const noexcept { return in_recipe_; }

 private:
  void run();
  void send_all(const std::uint8_t* p, std::size_t n);
  void rt_stop_before_close() noexcept;
  rtde::Package expect(rtde::Type t);

  RtdeClientOptions opt_;
  int fd_ = -1;
  std::thread th_;
  std::atomic<bool> running_{false};
  std::atomic<bool> connected_{false};
  rtde::Reassembler rx_;
  std::uint32_t version_[4] = {};
  Recipe out_recipe_, in_recipe_;
  std::unique_ptr<StateDecoder> decoder_;
  std::unique_ptr<CommandEncoder> encoder_;
  rt::LatestSlot<RobotState> slot_;
  rt::SpscRing<TextMessage> messages_{64, rt::OnFull::kOverwriteOldest};
  std::atomic<std::uint64_t> packages_{0}, gaps_{0}, deadline_{0}, malformed_{0}, texts_{0},
      sent_{0}, send_fail_{0}, partial_{0}, gap_stops_{0}, connects_{0};
  // The control thread and the receive thread (its stop on a deadline) both send: whoever holds
  // this flag writes a whole package. The control thread never waits for it (it skips a tick).
  std::atomic_flag tx_busy_ = ATOMIC_FLAG_INIT;
  std::atomic<bool> broken_{false};        // a partial send: the receive thread closes
  std::atomic<std::int32_t> last_seq_{0};  // for the deadline stop's sequence number
};

}  // namespace robocut::ur
