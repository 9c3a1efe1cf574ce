#include "robocut/ur/rtde_client.hpp"

#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "robocut/common/clock.hpp"
#include "robocut/common/error.hpp"
#include "robocut/rt/counter.hpp"
#include "robocut/ur/register_map.hpp"

namespace robocut::ur {

RtdeClient::RtdeClient(RtdeClientOptions opt) : opt_(std::move(opt)) {}
RtdeClient::~RtdeClient() { disconnect(); }

void RtdeClient::send_all(const std::uint8_t* p, std::size_t n) {
  while (n > 0) {
    const ssize_t k = ::send(fd_, p, n, MSG_NOSIGNAL);
    if (k < 0) {
      if (errno == EINTR) continue;
      throw IoError("RTDE send to " + opt_.host + ":" + std::to_string(opt_.port) +
                    " failed: " + errno_text(errno));
    }
    p += k;
    n -= static_cast<std::size_t>(k);
  }
}

rtde::Package RtdeClient::expect(rtde::Type t) {
  const std::string where = opt_.host + ":" + std::to_string(opt_.port);
  common::MonotonicClock clock;
  const auto deadline =
      clock.now_ns() + static_cast<common::TimeNs>(opt_.setup_timeout_ms) * common::kNsPerMs;
  for (;;) {
    rtde::Package p;
    rtde::Reassembler::Error err;
    while (rx_.next(p, err)) {
      if (p.type == t) return p;
      if (p.type == rtde::Type::kTextMessage) {
        std::string_view m, s;
        std::uint8_t lvl;
        if (rtde::decode_text_message(p, m, s, lvl) && lvl <= 1) {
          throw IoError("the controller at " + where + " reports: " + std::string(m));
        }
      }
      // Data packages of an earlier session, other replies: skip.
    }
    if (err != rtde::Reassembler::Error::kNone)
      throw FormatError("RTDE stream from " + where + ": " + rtde::to_string(err));
    const auto left = deadline - clock.now_ns();
    if (left <= 0) {
      throw IoError("no RTDE reply '" + std::string(1, static_cast<char>(t)) + "' from " + where +
                    " within " + std::to_string(opt_.setup_timeout_ms) + " ms");
    }
    pollfd pf{fd_, POLLIN, 0};
    if (::poll(&pf, 1, static_cast<int>(left / common::kNsPerMs) + 1) <= 0) continue;
    auto area = rx_.write_area();
    const ssize_t n = ::recv(fd_, area.data(), area.size(), 0);
    if (n == 0)
      throw IoError("the controller at " + where + " closed the RTDE connection during set-up");
    if (n < 0) {
      if (errno == EINTR) continue;
      throw IoError("RTDE receive from " + where + " failed: " + errno_text(errno));
    }
    rx_.commit(static_cast<std::size_t>(n));
  }
}

void RtdeClient::connect() {
  disconnect();
  const std::string where = opt_.host + ":" + std::to_string(opt_.port);
  if (!(opt_.frequency_hz > 0 && opt_.frequency_hz <= 500)) {
    throw UsageError("RTDE output frequency " + std::to_string(opt_.frequency_hz) +
                     " Hz outside (0, 500]");
  }
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const int gai = getaddrinfo(opt_.host.c_str(), std::to_string(opt_.port).c_str(), &hints, &res);
  if (gai != 0)
    throw IoError("cannot resolve the robot address '" + opt_.host + "': " + gai_strerror(gai));
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0 || ::connect(fd_, res->ai_addr, res->ai_addrlen) != 0) {
    const int e = errno;
    freeaddrinfo(res);
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    throw IoError(
        "cannot connect to RTDE at " + where + ": " + errno_text(e) +
        " (robot on, network cable, robot.host and robot.rtde_port in the configuration?)");
  }
  freeaddrinfo(res);
  int one = 1;
  ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  rx_.reset();
  try {
    std::uint8_t b[rtde::kMaxPackage];
    send_all(b, rtde::encode_request_protocol_version(2, b));
    bool ok = false;
    if (!rtde::decode_accepted(expect(rtde::Type::kRequestProtocolVersion), ok))
      throw FormatError("malformed protocol reply");
    if (!ok) {
      throw FormatError("the controller at " + where +
                        " refused RTDE protocol version 2: robocut needs an "
                        "e-Series / CB3 >= 3.4 controller (update PolyScope)");
    }
    send_all(b, rtde::encode_get_urcontrol_version(b));
    if (!rtde::decode_urcontrol_version(expect(rtde::Type::kGetUrcontrolVersion), version_)) {
      throw FormatError("malformed controller version reply from " + where);
    }
    std::string names;
    for (const auto& n : opt_.outputs) names += (names.empty() ? "" : ",") + n;
    send_all(b, rtde::encode_setup_outputs(opt_.frequency_hz, names, b));
    std::uint8_t id = 0;
    std::string_view types;
    if (!rtde::decode_setup_reply(expect(rtde::Type::kSetupOutputs), id, types))
      throw FormatError("malformed output setup reply");
    out_recipe_ = Recipe::from_reply(opt_.outputs, types, id, false);
    decoder_ = std::make_unique<StateDecoder>(out_recipe_);
    if (opt_.command_inputs) {
      names.clear();
      for (const auto& n : command_input_fields()) names += (names.empty() ? "" : ",") + n;
      send_all(b, rtde::encode_setup_inputs(names, b));
      if (!rtde::decode_setup_reply(expect(rtde::Type::kSetupInputs), id, types))
        throw FormatError("malformed input setup reply");
      in_recipe_ = Recipe::from_reply(command_input_fields(), types, id, true);
      encoder_ = std::make_unique<CommandEncoder>(in_recipe_);
    } else {
      encoder_.reset();
    }
    send_all(b, rtde::encode_start(b));
    if (!rtde::decode_accepted(expect(rtde::Type::kStart), ok) || !ok) {
      throw FormatError("the controller at " + where + " refused to start RTDE synchronisation");
    }
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    throw;
  }
  connects_.fetch_add(1);
  broken_ = false;
  running_ = true;
  connected_ = true;
  if (opt_.realtime_thread) {
    th_ = rt::start_rt_thread(opt_.thread, [this] { run(); });
  } else {
    th_ = std::thread([this] { run(); });
  }
}

void RtdeClient::disconnect() {
  running_ = false;
  if (th_.joinable()) th_.join();
  if (fd_ >= 0) {
    std::uint8_t b[8];
    ::send(fd_, b, rtde::encode_pause(b), MSG_NOSIGNAL | MSG_DONTWAIT);
    ::close(fd_);
  }
  fd_ = -1;
  connected_ = false;
}

void RtdeClient::reconnect() {
  disconnect();
  connect();
}

bool RtdeClient::rt_send_command(std::int32_t cmd, std::int32_t seq,
                                 const double params[8]) noexcept {
  if (!connected_.load(std::memory_order_acquire) || !encoder_) return false;
  if (tx_busy_.test_and_set(std::memory_order_acquire)) {
    // The receive thread is sending its deadline stop and closing: never wait for it.
    send_fail_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  bool ok = false;
  if (connected_.load(std::memory_order_acquire)) {
    const auto pkg = encoder_->rt_encode(cmd, seq, opt_.session_token, params);
    const auto sender = opt_.send_fn != nullptr ? opt_.send_fn : &::send;
    const ssize_t n = sender(fd_, pkg.data(), pkg.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(pkg.size())) {
      ok = true;
      last_seq_.store(seq, std::memory_order_relaxed);
    } else if (n > 0) {
      // Half a package is in the stream: every later byte would be misread by the controller.
      partial_.fetch_add(1, std::memory_order_relaxed);
      connected_.store(false, std::memory_order_release);
      broken_.store(true, std::memory_order_release);
    }
  }
  tx_busy_.clear(std::memory_order_release);
  if (ok) {
    sent_.fetch_add(1, std::memory_order_relaxed);
  } else {
    send_fail_.fetch_add(1, std::memory_order_relaxed);
  }
  return ok;
}

void RtdeClient::rt_stop_before_close() noexcept {
  // connected_ is already false: the control thread sends no more; wait for a send in flight.
  while (tx_busy_.test_and_set(std::memory_order_acquire)) {
  }
  if (encoder_ && !broken_.load(std::memory_order_acquire)) {
    double p[8] = {};
    p[0] = opt_.stop_decel_mps2;
    // A new sequence number: the program executes it as a new command.
    const auto pkg = encoder_->rt_encode(regs::kCmdStop, regs::own_stop_seq(last_seq_.load()),
                                         opt_.session_token, p);
    const auto sender = opt_.send_fn != nullptr ? opt_.send_fn : &::send;
    if (sender(fd_, pkg.data(), pkg.size(), MSG_NOSIGNAL | MSG_DONTWAIT) ==
        static_cast<ssize_t>(pkg.size())) {
      gap_stops_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  tx_busy_.clear(std::memory_order_release);
}

void RtdeClient::poll_messages(const std::function<void(const TextMessage&)>& f) {
  TextMessage m;
  while (messages_.try_pop(m)) f(m);
}

void RtdeClient::run() {
  common::MonotonicClock clock;
  RobotState s;
  s.packages = 0;
  double last_ts = std::nan("");
  const double period = 1.0 / (500.0 / std::max(1.0, std::floor(500.0 / opt_.frequency_hz)));
  using rt::bump;
  // Data that arrived with the last set-up reply is already in rx_: process before polling.
  bool first = true;
  while (running_.load(std::memory_order_acquire)) {
    if (!first) {
      pollfd pf{fd_, POLLIN, 0};
      // Woken at least every 10 ms, so a partial send closes the link within that.
      const int wait_ms = std::min(opt_.read_timeout_ms, 10);
      int pr = 0;
      for (int waited = 0; waited < opt_.read_timeout_ms; waited += wait_ms) {
        pr = ::poll(&pf, 1, wait_ms);
        if (pr != 0 || broken_.load(std::memory_order_acquire) ||
            !running_.load(std::memory_order_acquire))
          break;
      }
      if (!running_.load(std::memory_order_acquire)) break;
      if (pr == 0) {
        bump(deadline_);  // a fault: no data within the deadline
        connected_ = false;
        rt_stop_before_close();
        break;
      }
      if (broken_.load(std::memory_order_acquire)) break;  // a partial send: close
      if (pr < 0) continue;
      auto area = rx_.write_area();
      const ssize_t n = ::recv(fd_, area.data(), area.size(), MSG_DONTWAIT);
      if (n == 0) {
        connected_ = false;
        break;
      }
      if (n < 0) continue;
      rx_.commit(static_cast<std::size_t>(n));
    }
    first = false;
    rtde::Package p;
    rtde::Reassembler::Error err;
    while (rx_.next(p, err)) {
      if (p.type == rtde::Type::kDataPackage) {
        if (p.payload.empty() || p.payload[0] != out_recipe_.id ||
            !decoder_->rt_decode(p.payload.subspan(1), s)) {
          bump(malformed_);
          continue;
        }
        s.received_ns = clock.now_ns();
        s.packages = packages_.load(std::memory_order_relaxed) + 1;
        if (!std::isnan(last_ts) && s.timestamp - last_ts > period * 1.5) bump(gaps_);
        last_ts = s.timestamp;
        slot_.write(s);
        bump(packages_);
      } else if (p.type == rtde::Type::kTextMessage) {
        std::string_view m, src;
        TextMessage tm;
        if (rtde::decode_text_message(p, m, src, tm.level)) {
          std::memcpy(tm.text, m.data(), std::min(m.size(), sizeof tm.text - 1));
          std::memcpy(tm.source, src.data(), std::min(src.size(), sizeof tm.source - 1));
          messages_.try_push(tm);
          bump(texts_);
        }
      }
    }
    if (err != rtde::Reassembler::Error::kNone) {
      bump(malformed_);
      connected_ = false;  // the stream cannot be resynchronised
      break;
    }
  }
  ::shutdown(fd_, SHUT_RDWR);
}

RtdeStats RtdeClient::stats() const {
  RtdeStats s;
  s.packages = packages_.load();
  s.timestamp_gaps = gaps_.load();
  s.deadline_faults = deadline_.load();
  s.malformed = malformed_.load();
  s.text_messages = texts_.load();
  s.commands_sent = sent_.load();
  s.send_failures = send_fail_.load();
  s.partial_sends = partial_.load();
  s.gap_stops = gap_stops_.load();
  s.connects = connects_.load();
  return s;
}

}  // namespace robocut::ur
