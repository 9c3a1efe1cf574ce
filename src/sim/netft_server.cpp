#include "robocut/sim/netft_server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <deque>
#include <string>
#include <vector>

#include "robocut/common/clock.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/random.hpp"
#include "robocut/ft/rdt.hpp"
#include "robocut/rt/periodic_timer.hpp"
#include "robocut/rt/rt_thread.hpp"
#include "robocut/sim/stream_timeline.hpp"

namespace robocut::sim {

namespace rdt = ft::rdt;

NetFtServer::NetFtServer(NetFtServerOptions opt, SampleFn sample)
    : opt_(opt), sample_(std::move(sample)), saturate_(opt.saturate) {}

NetFtServer::~NetFtServer() { stop(); }

void NetFtServer::start() {
  if (running_.load()) return;
  if (!(opt_.rate_hz >= 1 && opt_.rate_hz <= 7000)) {
    throw UsageError("Net F/T rate " + std::to_string(opt_.rate_hz) + " Hz outside 1..7000");
  }
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw IoError("cannot create a UDP socket: " + errno_text(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(opt_.port));
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw IoError("cannot bind the Net F/T server to 127.0.0.1:" + std::to_string(opt_.port) +
                  ": " + errno_text(e) +
                  (e == EADDRINUSE ? " (another simulator running? use --netft-port 0)" : ""));
  }
  socklen_t len = sizeof a;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
  if (opt_.http_port >= 0) {
    http_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in h{};
    h.sin_family = AF_INET;
    h.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    h.sin_port = htons(static_cast<std::uint16_t>(opt_.http_port));
    const int one = 1;
    ::setsockopt(http_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (http_fd_ < 0 || ::bind(http_fd_, reinterpret_cast<sockaddr*>(&h), sizeof h) != 0 ||
        ::listen(http_fd_, 8) != 0) {
      const int e = errno;
      if (http_fd_ >= 0) ::close(http_fd_);
      http_fd_ = -1;
      ::close(fd_);
      fd_ = -1;
      throw IoError("cannot open the Net F/T web server on 127.0.0.1:" +
                    std::to_string(opt_.http_port) + ": " + errno_text(e));
    }
    len = sizeof h;
    ::getsockname(http_fd_, reinterpret_cast<sockaddr*>(&h), &len);
    http_port_ = ntohs(h.sin_port);
  }
  running_.store(true);
  th_ = std::thread([this] { run(); });
  if (http_fd_ >= 0) http_th_ = std::thread([this] { serve_http(); });
}

void NetFtServer::serve_http() {
  pthread_setname_np(pthread_self(), "sim-netft-http");
  char xml[512];
  std::snprintf(xml, sizeof xml,
                "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<netft>\n<prodname>Net F/T "
                "(robocut-sim)</prodname>\n<setcfgsel>0</setcfgsel>\n<cfgcpf>%.0f</cfgcpf>\n"
                "<cfgcpt>%.0f</cfgcpt>\n<scfgfu>%s</scfgfu>\n<scfgtu>%s</scfgtu>\n"
                "<comrdtrate>%.0f</comrdtrate>\n</netft>\n",
                opt_.counts_per_force, opt_.counts_per_torque, opt_.force_unit.c_str(),
                opt_.torque_unit.c_str(), opt_.rate_hz);
  while (running_.load()) {
    pollfd p{http_fd_, POLLIN, 0};
    if (::poll(&p, 1, 100) != 1) continue;
    const int c = ::accept4(http_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (c < 0) continue;
    // One request per connection, read up to its blank line (1 s, 4 KiB at most).
    std::string req;
    char b[1024];
    for (int i = 0; i < 10 && req.find("\r\n\r\n") == std::string::npos && req.size() < 4096; ++i) {
      pollfd q{c, POLLIN, 0};
      if (::poll(&q, 1, 100) != 1) continue;
      const ssize_t n = ::recv(c, b, sizeof b, 0);
      if (n <= 0) break;
      req.append(b, static_cast<std::size_t>(n));
    }
    std::string reply;
    if (req.rfind("GET /netftapi2.xml", 0) == 0) {
      reply = "HTTP/1.0 200 OK\r\nContent-Type: text/xml\r\nContent-Length: " +
              std::to_string(std::strlen(xml)) + "\r\n\r\n" + xml;
    } else {
      reply = "HTTP/1.0 404 Not Found\r\nContent-Length: 0\r\n\r\n";
    }
    (void)!::send(c, reply.data(), reply.size(), MSG_NOSIGNAL);
    ::close(c);
  }
}

void NetFtServer::stop() {
  if (!running_.exchange(false)) return;
  if (th_.joinable()) th_.join();
  if (http_th_.joinable()) http_th_.join();
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (http_fd_ >= 0) ::close(http_fd_);
  http_fd_ = -1;
}

NetFtServerStats NetFtServer::stats() const {
  return {commands_.load(), datagrams_.load(), records_.load(),   dropped_.load(),
          bad_.load(),      biases_.load(),    redirects_.load(), skipped_.load()};
}

void NetFtServer::run() {
  pthread_setname_np(pthread_self(), "sim-netft");
  if (opt_.rt_priority > 0) {
    // Stands in for real-time hardware: SCHED_FIFO when it can be had, else as it is.
    rt::RtThreadSpec spec{"sim-netft", opt_.rt_priority, -1, false, 0, rt::RtPolicy::kBestEffort};
    realtime_.store(rt::configure_current_thread(spec).fifo ? 1 : 0);
  }
  common::MonotonicClock clock;
  const auto period = static_cast<common::TimeNs>(1e9 / opt_.rate_hz);
  rt::PeriodicTimer timer(clock, period);
  const common::TimeNs grid0 = clock.now_ns();
  timer.start(grid0);
  // The sensor's own clock; it makes up for 100 ms of this thread's oversleeping.
  StreamTimeline timeline(grid0, period, 100);
  common::Rng rng(opt_.seed);

  bool streaming = false;
  int per_datagram = 1;
  std::uint32_t remaining = 0;  // 0 = unlimited
  std::uint32_t rdt_seq = 0, ft_seq = 0;
  sockaddr_in client{};
  bool have_client = false;
  std::int32_t bias[6] = {};
  std::int32_t last[6] = {};
  common::TimeNs stream_t0 = 0;
  std::uint64_t datagram_index = 0;
  std::vector<std::uint8_t> batch;
  struct Pending {
    common::TimeNs due;
    std::vector<std::uint8_t> bytes;
    sockaddr_in to;
  };
  std::deque<Pending> pending;
  auto bump = [](std::atomic<std::uint64_t>& c, std::uint64_t by = 1) {
    c.fetch_add(by, std::memory_order_relaxed);
  };

  while (running_.load(std::memory_order_acquire)) {
    // Commands: drain everything that arrived.
    for (;;) {
      std::uint8_t buf[64];
      sockaddr_in from{};
      socklen_t fl = sizeof from;
      const ssize_t n =
          ::recvfrom(fd_, buf, sizeof buf, MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&from), &fl);
      if (n < 0) break;
      rdt::Request rq;
      if (rdt::decode_request(buf, static_cast<std::size_t>(n), rq) != rdt::RequestError::kNone) {
        bump(bad_);
        continue;
      }
      bump(commands_);
      if (have_client &&
          (from.sin_addr.s_addr != client.sin_addr.s_addr || from.sin_port != client.sin_port)) {
        bump(redirects_);  // the one-client rule: the newest commander gets the stream
      }
      client = from;
      have_client = true;
      switch (rq.command) {
        case rdt::kStop:
          streaming = false;
          break;
        case rdt::kStartSingle:
        case rdt::kStartRealtime:
        case rdt::kStartBuffered:
        case rdt::kStartMultiUnit:
          streaming = true;
          per_datagram = rq.command == rdt::kStartBuffered ? std::max(1, opt_.buffered_records) : 1;
          remaining = rq.sample_count;
          rdt_seq = 0;  // the first record of each request is 1
          stream_t0 = clock.now_ns();
          // A stream begins when its request is served: the periods this thread overslept
          // before it, reported or not yet, are not owed to it (stream_timeline.hpp).
          timeline.start(stream_t0);
          batch.clear();
          break;
        case rdt::kSetSoftwareBias:
          sample_(bias);
          bump(biases_);
          break;
        case rdt::kResetThresholdLatch:
          break;
        default:
          bump(bad_);
          break;
      }
    }

    const common::TimeNs now = clock.now_ns();
    // Delayed datagrams whose time has come.
    while (!pending.empty() && pending.front().due <= now) {
      auto& p = pending.front();
      ::sendto(fd_, p.bytes.data(), p.bytes.size(), 0, reinterpret_cast<sockaddr*>(&p.to),
               sizeof p.to);
      pending.pop_front();
    }

    const bool silenced =
        silent_.load() ||
        (opt_.silence_after_s >= 0 && streaming &&
         now - stream_t0 > static_cast<common::TimeNs>(opt_.silence_after_s * 1e9));
    // The sensor's own clock does not stop when this host stalls: the records of the periods the
    // thread overslept were produced on time and go out now, late, as the receiving host would
    // see them after a stall of its own (capped at 100 ms of them; beyond, a sequence gap).
    const bool producing = streaming && have_client && !silenced;
    std::uint32_t owed = 0;
    if (producing) {
      const StreamTimeline::Due due = timeline.due(now);
      owed = due.send;
      if (due.skip > 0) {
        // A counted stream still ends with its last record: the sensor sends it after the gap.
        std::uint32_t skip = due.skip;
        if (remaining != 0)
          skip = std::min(skip, remaining > rdt_seq + 1 ? remaining - rdt_seq - 1 : 0U);
        rdt_seq += skip;
        skipped_.fetch_add(skip, std::memory_order_relaxed);
      }
    } else {
      timeline.hold(now);
    }
    for (; owed > 0 && streaming; --owed) {
      rdt::Record r;
      r.rdt_sequence = ++rdt_seq;
      if (!opt_.stuck) {
        ++ft_seq;
        sample_(last);
      }
      r.ft_sequence = ft_seq;
      r.status = saturate_.load() ? 0x80020000U : 0;
      for (int i = 0; i < 6; ++i) r.counts[i] = last[i] - bias[i];
      const std::size_t off = batch.size();
      batch.resize(off + rdt::kRecordSize);
      rdt::encode_record(r, batch.data() + off);
      bump(records_);
      const bool last_one = remaining != 0 && rdt_seq >= remaining;
      if (static_cast<int>(batch.size() / rdt::kRecordSize) >= per_datagram || last_one) {
        ++datagram_index;
        bool drop = false;
        if (opt_.drop_every > 0 &&
            datagram_index % static_cast<std::uint64_t>(opt_.drop_every) == 0)
          drop = true;
        if (opt_.loss_probability > 0 && rng.uniform() < opt_.loss_probability) drop = true;
        if (opt_.burst_every > 0 && opt_.burst_length > 0 &&
            (datagram_index % static_cast<std::uint64_t>(opt_.burst_every)) <
                static_cast<std::uint64_t>(opt_.burst_length)) {
          drop = true;
        }
        if (drop) {
          bump(dropped_);
        } else if (opt_.delay_ms > 0) {
          pending.push_back(
              {now + static_cast<common::TimeNs>(opt_.delay_ms * 1e6), batch, client});
          bump(datagrams_);
        } else {
          ::sendto(fd_, batch.data(), batch.size(), 0, reinterpret_cast<sockaddr*>(&client),
                   sizeof client);
          bump(datagrams_);
        }
        batch.clear();
      }
      if (last_one) streaming = false;
    }
    (void)timer.rt_wait_next();
  }
}

}  // namespace robocut::sim
