#include "robocut/ft/netft_udp.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "robocut/common/error.hpp"
#include "robocut/ft/rate_window.hpp"
#include "robocut/ft/rdt.hpp"
#include "robocut/rt/counter.hpp"

namespace robocut::ft {

NetFtUdpSource::NetFtUdpSource(NetFtOptions opt)
    : opt_(std::move(opt)),
      ring_(opt_.ring_capacity, rt::OnFull::kOverwriteOldest),
      cond_(opt_.max_force_n, opt_.max_torque_nm) {}

NetFtUdpSource::~NetFtUdpSource() { stop(); }

void NetFtUdpSource::send_command(std::uint16_t cmd, std::uint32_t count) {
  std::uint8_t buf[rdt::kRequestSize];
  rdt::encode_request({cmd, count}, buf);
  if (::send(fd_, buf, sizeof buf, 0) != static_cast<ssize_t>(sizeof buf)) {
    throw IoError("sending RDT command 0x" + std::to_string(cmd) + " to " + opt_.host + ":" +
                  std::to_string(opt_.port) + " failed: " + errno_text(errno));
  }
}

void NetFtUdpSource::start() {
  if (running_.load()) return;
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int gai = getaddrinfo(opt_.host.c_str(), std::to_string(opt_.port).c_str(), &hints, &res);
  if (gai != 0) {
    throw IoError("cannot resolve F/T sensor address '" + opt_.host + "': " + gai_strerror(gai) +
                  " (check sensor.netft.host)");
  }
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    freeaddrinfo(res);
    throw IoError("cannot create a UDP socket: " + errno_text(errno));
  }
  // A large receive buffer rides out scheduling hiccups without loss (root may force it).
  // Without CAP_NET_ADMIN the kernel caps SO_RCVBUF at net.core.rmem_max: what was granted is
  // kept for the log (receive_buffer_bytes).
  int rcv = 4 * 1024 * 1024;
  if (::setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &rcv, sizeof rcv) != 0) {
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcv, sizeof rcv);
  }
  int got = 0;
  socklen_t got_len = sizeof got;
  if (::getsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &got, &got_len) == 0) rcvbuf_.store(got);
  // connect(): the kernel then only delivers datagrams from the sensor.
  if (::connect(fd_, res->ai_addr, res->ai_addrlen) != 0) {
    const int e = errno;
    freeaddrinfo(res);
    ::close(fd_);
    fd_ = -1;
    throw IoError("cannot reach the F/T sensor at " + opt_.host + ":" + std::to_string(opt_.port) +
                  ": " + errno_text(e));
  }
  freeaddrinfo(res);
  sockaddr_in local{};
  socklen_t len = sizeof local;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&local), &len);
  local_port_ = ntohs(local.sin_port);

  // Start, retrying: the request travels over UDP too. Wait for the first datagram each time.
  const std::uint16_t cmd = opt_.buffered ? rdt::kStartBuffered : rdt::kStartRealtime;
  bool answered = false;
  for (int i = 0; i < std::max(1, opt_.start_retries) && !answered; ++i) {
    send_command(cmd, opt_.sample_count);
    pollfd p{fd_, POLLIN, 0};
    answered = ::poll(&p, 1, opt_.receive_timeout_ms) == 1;
  }
  if (!answered) {
    ::close(fd_);
    fd_ = -1;
    throw IoError("the F/T sensor at " + opt_.host + ":" + std::to_string(opt_.port) +
                  " sent no data after " + std::to_string(opt_.start_retries) +
                  " start requests: check the address, that RDT is "
                  "enabled on the sensor's web page, and that nothing else holds its stream");
  }
  seq_.reset_stream();
  running_.store(true);
  if (opt_.realtime_thread) {
    th_ = rt::start_rt_thread(opt_.thread, [this] { run(); });
  } else {
    th_ = std::thread([this] { run(); });
  }
}

void NetFtUdpSource::stop() {
  if (!running_.exchange(false)) {
    if (th_.joinable()) th_.join();
    return;
  }
  if (th_.joinable()) th_.join();
  if (fd_ >= 0) {
    try {
      send_command(rdt::kStop, 0);  // the sensor keeps streaming otherwise
    } catch (const IoError&) {
    }
    ::close(fd_);
    fd_ = -1;
  }
}

bool NetFtUdpSource::rt_send_start() noexcept {
  std::uint8_t buf[rdt::kRequestSize];
  rdt::encode_request(
      {opt_.buffered ? rdt::kStartBuffered : rdt::kStartRealtime, opt_.sample_count}, buf);
  return ::send(fd_, buf, sizeof buf, MSG_DONTWAIT) == static_cast<ssize_t>(sizeof buf);
}

void NetFtUdpSource::device_bias() { send_command(rdt::kSetSoftwareBias, 0); }

void NetFtUdpSource::tare(int samples) { cond_.request_tare(samples); }

void NetFtUdpSource::set_gravity(const GravityModel& g, const rt::LatestSlot<Rotation>* o) {
  cond_.set_gravity(g);
  orientation_ = o;
}

void NetFtUdpSource::run() {
  constexpr int kMaxRecords = 64;
  alignas(8) std::uint8_t buf[rdt::kRecordSize * kMaxRecords + 64];
  rdt::Record recs[kMaxRecords];
  const common::MonotonicClock monotonic;
  const common::Clock& clock = opt_.clock != nullptr ? *opt_.clock : monotonic;
  RateWindow rate;
  rate.reset(clock.now_ns());
  Rotation r_bs;
  std::uint64_t stream_n = 0;  // records of the current request (a finite one ends by itself)
  using rt::bump;

  while (running_.load(std::memory_order_acquire)) {
    if (restart_req_.exchange(false)) {
      seq_.reset_stream();
      stream_n = 0;
      if (rt_send_start()) bump(start_requests_);
    }
    pollfd p{fd_, POLLIN, 0};
    const int pr = ::poll(&p, 1, opt_.receive_timeout_ms);
    if (pr == 0) {
      // A silence: the stream stopped, or another client took it (the sensor streams to whoever
      // asked last). Ask again, every time-out, as a fresh stream, unless a finite request has
      // simply delivered all it asked for.
      bump(stale_);
      if (opt_.sample_count == 0 || stream_n < opt_.sample_count) {
        seq_.reset_stream();
        stream_n = 0;
        if (rt_send_start()) bump(start_requests_);
      }
      // A new stream, measured anew: its first estimate is again the quarter-second one, and
      // a reader waiting for the second (a whole second of one stream) waits for it again.
      rate_hz_.store(0.0, std::memory_order_relaxed);
      rate_estimates_.store(0, std::memory_order_release);
      rate.reset(clock.now_ns());
      continue;
    }
    if (pr < 0) continue;  // EINTR
    const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
    if (n < 0) continue;
    const common::TimeNs now = clock.now_ns();
    rdt::DatagramError err;
    const int count =
        rdt::decode_datagram(buf, static_cast<std::size_t>(n), recs, kMaxRecords, err);
    if (err != rdt::DatagramError::kNone) {
      bump(malformed_);
      continue;
    }
    std::uint64_t counted = 0;  // new records without a status error: the stream's rate
    for (int i = 0; i < count; ++i) {
      const rdt::Record& r = recs[i];
      if (seq_.rt_update(r.rdt_sequence, r.ft_sequence) != SequenceTracker::Verdict::kNew) continue;
      const StatusInfo st = decode_status(r.status, opt_.family);
      if (st.error) {
        bump(status_faults_);
        if (st.saturated) bump(saturated_);
        continue;
      }
      // The rate the sensor streams at, whether or not the sample can be used yet.
      ++counted;
      ++stream_n;
      FtSample s;
      s.t_ns = now;
      s.sequence = r.rdt_sequence;
      s.status = r.status;
      for (int k = 0; k < 3; ++k) {
        s.raw[k] = r.counts[k] / opt_.counts_per_force;
        s.raw[k + 3] = r.counts[k + 3] / opt_.counts_per_torque;
      }
      // The orientation the robot-state side published last (none yet: withheld, see
      // Conditioner); a torn read keeps the previous one.
      const bool oriented = orientation_ != nullptr && orientation_->version() > 0;
      if (oriented && cond_.has_gravity()) (void)orientation_->read(r_bs);
      const Eigen::Matrix3d r_m = r_bs.matrix();
      if (!cond_.rt_condition(s.raw, oriented ? &r_m : nullptr, s.comp)) continue;
      slot_.write(s);
      ring_.try_push(s);
    }
    const auto& ss = seq_.stats();
    received_.store(ss.received, std::memory_order_relaxed);
    lost_.store(ss.lost, std::memory_order_relaxed);
    reordered_.store(ss.reordered, std::memory_order_relaxed);
    duplicated_.store(ss.duplicated, std::memory_order_relaxed);
    stalled_.store(ss.ft_stalled, std::memory_order_relaxed);
    backward_.store(ss.ft_backward, std::memory_order_relaxed);
    out_of_window_.store(ss.out_of_window, std::memory_order_relaxed);
    resyncs_.store(ss.resyncs, std::memory_order_relaxed);
    // The window's ends are reads with nothing queued behind them (rate_window.hpp).
    const auto caught_up = [this] {
      pollfd q{fd_, POLLIN, 0};
      return ::poll(&q, 1, 0) == 0;
    };
    if (rate.on_read(now, count, counted, caught_up)) {
      rate_hz_.store(rate.rate_hz(), std::memory_order_relaxed);
      rate_estimates_.fetch_add(1, std::memory_order_release);
    }
  }
}

FtStats NetFtUdpSource::stats() const {
  FtStats s;
  s.received = received_.load();
  s.lost = lost_.load();
  s.reordered = reordered_.load();
  s.duplicated = duplicated_.load();
  s.ft_stalled = stalled_.load();
  s.ft_backward = backward_.load();
  s.malformed = malformed_.load();
  s.rejected = cond_.rejected();
  s.status_faults = status_faults_.load();
  s.saturated = saturated_.load();
  s.stale = stale_.load();
  s.out_of_window = out_of_window_.load();
  s.resyncs = resyncs_.load();
  s.start_requests = start_requests_.load();
  // The count first: the rate read after it is at least the estimate counted (or a new
  // stream's 0).
  s.rate_estimates = rate_estimates_.load(std::memory_order_acquire);
  s.rate_hz = rate_hz_.load(std::memory_order_relaxed);
  s.unoriented = cond_.unoriented();
  s.tares = cond_.tares();
  s.receive_buffer_bytes = rcvbuf_.load();
  return s;
}

}  // namespace robocut::ft
