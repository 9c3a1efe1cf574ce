// RTDE client for a UR e-Series controller (protocol v2).
//
// connect() does the full initialisation on the caller's thread (TCP_NODELAY, protocol 2, the
// controller version, the output recipe at the configured frequency, the command input recipe in
// registers 24-47, start) and then hands the socket to a receive thread that drains it without
// pause (the controller drops clients that stop reading) and publishes RobotState to a
// latest-value slot. No data package within the read deadline is a fault: the socket is closed
// and connected() turns false. reconnect() repeats the whole initialisation; a bare socket
// reconnect silently gets no data.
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
  bool realtime_thread = false;
  rt::RtThreadSpec thread{"rc-rtde", 84, -1, false, 64 * 1024, rt::RtPolicy::kBestEffort};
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
  /// Send one command package (register map). RT-safe: pre-encoded buffer, one non-blocking send.
  bool rt_send_command(std::int32_t cmd, std::int32_t seq, const double params[8]) noexcept;
  /// Hand text messages from the controller to `f` (for logging). Non-RT.
  void poll_messages(const std::function<void(const TextMessage&)>& f);

  [[nodiscard]] RtdeStats stats() const;
  [[nodiscard]] const std::uint32_t* controller_version() const noexcept { return version_; }
  [[nodiscard]] const Recipe& output_recipe() const noexcept { return out_recipe_; }
  [[nodiscard]] const Recipe& input_recipe() const noexcept { return in_recipe_; }

 private:
  void run();
  void send_all(const std::uint8_t* p, std::size_t n);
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
      sent_{0}, send_fail_{0}, connects_{0};
};

}  // namespace robocut::ur
