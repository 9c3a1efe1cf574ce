// Net F/T source against (1) a scripted fake sensor socket, checking protocol facts, and (2) the
// simulator's server, streaming for real on loopback. Kernel-assigned ports; assertions are on
// counts and values, never on elapsed time. Waiting polls a counter up to a generous deadline.
#include <arpa/inet.h>
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>
#include "../support/wait.hpp"

#include <chrono>
#include <cmath>
#include <ctime>
#include <functional>
#include <memory>
#include <stdexcept>
#include <thread>

#include "robocut/common/clock.hpp"
#include "robocut/common/error.hpp"
#include "robocut/ft/netft_udp.hpp"
#include "robocut/ft/rdt.hpp"
#include "robocut/sim/netft_server.hpp"

using namespace robocut;
using robocut::test::wait_until;
namespace rdt = robocut::ft::rdt;

namespace {

/// A UDP socket standing in for the sensor.
struct FakeSensor {
  int fd;
  int port;
  sockaddr_in peer{};
  FakeSensor() {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t l = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &l);
    port = ntohs(a.sin_port);
  }
  ~FakeSensor() { ::close(fd); }
  /// Receive one request (blocking up to 5 s) and remember who sent it.
  bool receive(std::uint8_t* b, std::size_t& n) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 5000) != 1) return false;
    socklen_t l = sizeof peer;
    const ssize_t r = ::recvfrom(fd, b, 64, 0, reinterpret_cast<sockaddr*>(&peer), &l);
    n = r > 0 ? static_cast<std::size_t>(r) : 0;
    return r > 0;
  }
  void send(const std::uint8_t* b, std::size_t n) {
    ::sendto(fd, b, n, 0, reinterpret_cast<sockaddr*>(&peer), sizeof peer);
  }
  void send_record(std::uint32_t seq, std::uint32_t status, std::int32_t fz_counts) {
    rdt::Record r;
    r.rdt_sequence = seq;
    r.ft_sequence = seq * 7;
    r.status = status;
    r.counts[2] = fz_counts;
    std::uint8_t b[36];
    rdt::encode_record(r, b);
    send(b, 36);
  }
  /// Stream records from `seq` on at 1 kHz on this sensor's own clock (absolute deadlines: a
  /// stall of this thread sends the owed records late and keeps the count per interval) until
  /// the source has made its first rate estimate, at most 5 s.
  /// SCHED_FIFO while it streams (restored after): a real sensor's clock never stalls, and this
  /// thread held off the CPU and then sending what it owes in a burst inside the source's first
  /// 0.25 s window measured 1119 Hz (a loaded ctest -j2, 2026-12-22). What the source must
  /// cope with, a receiver held up, these tests make on purpose.
  /// The stream in lockstep with the source's virtual clock: each record 1 ms of sensor time
  /// after the last, sent once the source has taken the one before. The source stamps every
  /// record at exactly its 1 kHz time, however the host schedules either thread, until it has
  /// made `estimates` rate estimates.
  void stream_lockstep_until_rated(const ft::NetFtUdpSource& src, common::VirtualClock& clock,
                                   std::uint32_t seq, std::uint64_t estimates = 1) {
    for (int k = 0; src.stats().rate_estimates < estimates && k < 5000; ++k) {
      const auto before = src.stats().received;
      clock.advance(common::kNsPerMs);
      send_record(++seq, 0, -1'000'000);
      ASSERT_TRUE(wait_until([&] { return src.stats().received > before; }));
    }
  }
};

}  // namespace

TEST(NetFtSource, SendsTheRealStartRequestAndRejectsEveryMalformedClass) {
  FakeSensor sensor;
  ft::NetFtOptions o;
  o.port = sensor.port;
  o.max_force_n = 1000;
  o.start_retries = 50;
  ft::NetFtUdpSource src(o);
  std::thread starter([&] { src.start(); });
  std::uint8_t req[64];
  std::size_t n = 0;
  ASSERT_TRUE(sensor.receive(req, n));
  ASSERT_EQ(n, 8U);
  EXPECT_EQ(std::vector<std::uint8_t>(req, req + 8),
            (std::vector<std::uint8_t>{0x12, 0x34, 0, 2, 0, 0, 0, 0}));
  sensor.send_record(1, 0, -5'000'000);  // -5 N: answers the start
  starter.join();

  std::uint8_t junk[35] = {};
  sensor.send(junk, 35);                    // partial record -> malformed
  sensor.send(junk, 0);                     // empty -> malformed
  sensor.send_record(2, 0x80020000, 0);     // saturation -> status fault
  sensor.send_record(3, 0, 2'000'000'000);  // 2000 N: impossible -> rejected
  sensor.send_record(3, 0, -1'000'000);     // duplicate sequence -> dropped
  sensor.send_record(4, 0, -7'000'000);     // good
  sensor.send_record(6, 0, -8'000'000);     // good, one lost before it
  ASSERT_TRUE(wait_until([&] { return src.stats().lost == 1 && src.stats().malformed == 2; }));
  const auto s = src.stats();
  EXPECT_EQ(s.status_faults, 1U);
  EXPECT_EQ(s.saturated, 1U);
  EXPECT_EQ(s.rejected, 1U);
  EXPECT_EQ(s.duplicated, 1U);
  ft::FtSample last;
  ASSERT_TRUE(src.rt_latest(last));
  EXPECT_EQ(last.sequence, 6U);
  EXPECT_DOUBLE_EQ(last.wrench().force_n.z(), -8.0);
  src.stop();
  // Stop on exit: the sensor would stream forever otherwise. (Start requests the source re-sent
  // during a silence may come first.)
  bool stopped = false;
  while (!stopped && sensor.receive(req, n)) stopped = req[2] == 0x00 && req[3] == 0x00;
  EXPECT_TRUE(stopped);
}

TEST(NetFtSource, OneDatagramFarAheadIsDiscardedAndTheGenuineStreamGoesOn) {
  FakeSensor sensor;
  ft::NetFtOptions o;
  o.port = sensor.port;
  o.start_retries = 50;
  ft::NetFtUdpSource src(o);
  std::thread starter([&] { src.start(); });
  std::uint8_t req[64];
  std::size_t n = 0;
  ASSERT_TRUE(sensor.receive(req, n));
  sensor.send_record(1, 0, -1'000'000);
  starter.join();
  for (std::uint32_t i = 2; i <= 50; ++i) sensor.send_record(i, 0, -1'000'000);
  sensor.send_record(50 + (1U << 30), 0, -9'000'000);  // from the sensor's address, far ahead
  for (std::uint32_t i = 51; i <= 100; ++i) sensor.send_record(i, 0, -2'000'000);
  ASSERT_TRUE(wait_until([&] { return src.stats().received >= 100; }));
  const auto s = src.stats();
  EXPECT_EQ(s.received, 100U);
  EXPECT_EQ(s.out_of_window, 1U);
  EXPECT_EQ(s.lost, 0U);
  ft::FtSample last;
  ASSERT_TRUE(src.rt_latest(last));
  EXPECT_EQ(last.sequence, 100U);
  EXPECT_DOUBLE_EQ(last.wrench().force_n.z(), -2.0);
}

TEST(NetFtSource, ASilentStreamIsRequestedAgainAndARestartForgetsItsSequence) {
  FakeSensor sensor;
  ft::NetFtOptions o;
  o.port = sensor.port;
  o.start_retries = 50;
  o.receive_timeout_ms = 50;
  ft::NetFtUdpSource src(o);
  std::thread starter([&] { src.start(); });
  std::uint8_t req[64];
  std::size_t n = 0;
  ASSERT_TRUE(sensor.receive(req, n));
  sensor.send_record(1, 0, -1'000'000);
  starter.join();
  for (std::uint32_t i = 2; i <= 10; ++i) sensor.send_record(i, 0, -1'000'000);
  // Another client took the stream: silence. The source asks again, as a new stream.
  ASSERT_TRUE(sensor.receive(req, n));
  EXPECT_EQ(req[3], 0x02) << "a start request";
  ASSERT_TRUE(wait_until([&] { return src.stats().start_requests >= 1; }));
  sensor.send_record(1, 0, -4'000'000);  // the sensor restarts rdt_sequence at 1
  sensor.send_record(2, 0, -4'000'000);
  ASSERT_TRUE(wait_until([&] { return src.stats().received >= 12; }));
  ft::FtSample last;
  ASSERT_TRUE(src.rt_latest(last));
  EXPECT_EQ(last.sequence, 2U);
  EXPECT_DOUBLE_EQ(last.wrench().force_n.z(), -4.0);
  EXPECT_EQ(src.stats().out_of_window, 0U);
  // restart(): a start request now, and the next record sets the reference.
  const auto before = src.stats().start_requests;
  src.restart();
  bool got_start = false;
  while (!got_start && sensor.receive(req, n)) got_start = req[3] == 0x02;
  EXPECT_TRUE(got_start);
  ASSERT_TRUE(wait_until([&] { return src.stats().start_requests > before; }));
}

namespace {
/// A source on a virtual clock (100 ms silence time-out), started against the fake sensor,
/// which answered the start request with records 1..`first`.
struct ClockedSource {
  FakeSensor sensor;
  common::VirtualClock clock{common::kNsPerS};
  std::unique_ptr<ft::NetFtUdpSource> src;
  explicit ClockedSource(std::uint32_t first) {
    ft::NetFtOptions o;
    o.port = sensor.port;
    o.receive_timeout_ms = 100;
    o.clock = &clock;
    src = std::make_unique<ft::NetFtUdpSource>(o);
    std::thread starter([&] { src->start(); });
    std::uint8_t req[64];
    std::size_t n = 0;
    const bool asked = sensor.receive(req, n);
    for (std::uint32_t i = 1; asked && i <= first; ++i) sensor.send_record(i, 0, -1'000'000);
    starter.join();
    if (!asked) throw std::runtime_error("the source sent no start request within 5 s");
  }
  /// The next start request the source sends (a silence asks again); false after 5 s without.
  bool asked_again() {
    std::uint8_t req[64];
    std::size_t n = 0;
    while (sensor.receive(req, n))
      if (req[3] == 0x02) return true;
    return false;
  }
};
}  // namespace

TEST(NetFtSource, AStreamRequestedAgainAndAnsweredLateIsMeasuredAtTheRateItStreams) {
  ClockedSource c(20);
  // Silence: the source asks again (every 100 ms). The sensor takes 200 ms to begin, then
  // streams at 1 kHz.
  ASSERT_TRUE(c.asked_again());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  c.clock.advance(200 * common::kNsPerMs);
  c.sensor.stream_lockstep_until_rated(*c.src, c.clock, 0);
  ASSERT_GE(c.src->stats().rate_estimates, 1U);
  // Measured from the new stream's first datagram, not from the time-out that asked for it
  // (which would give 250 records in 450 ms): on the virtual clock, exactly the 1 kHz.
  EXPECT_DOUBLE_EQ(c.src->stats().rate_hz, 1000.0);
}

TEST(NetFtSource, AStreamRequestedAgainIsRatedAnewSoItsSecondEstimateIsAWholeSecondOfIt) {
  // robocutd takes the second estimate as the stream's rate. It counted the estimates of every
  // stream: after a silence the new stream's first, quarter-second estimate was taken, and a
  // burst in it (a sensor host that stalled) read 1,400 Hz for 1 kHz.
  ClockedSource c(1);
  c.sensor.stream_lockstep_until_rated(*c.src, c.clock, 1, 2);
  ASSERT_GE(c.src->stats().rate_estimates, 2U);
  // Silence: the source asks again, and the new stream has no estimate yet.
  ASSERT_TRUE(c.asked_again());
  ASSERT_TRUE(wait_until([&] { return c.src->stats().rate_estimates == 0; }));
  EXPECT_EQ(c.src->stats().rate_hz, 0.0);
  c.sensor.stream_lockstep_until_rated(*c.src, c.clock, 0, 2);
  const auto st = c.src->stats();
  EXPECT_GE(st.rate_estimates, 2U);
  EXPECT_DOUBLE_EQ(st.rate_hz, 1000.0);
}

// A backlog read at once (the receive thread started late or was held up) is not counted into
// the rate: RateWindow.ABacklogReadAtOnceIsNotCountedIntoTheStreamsRate and
// RateWindow.AWindowEndsOnlyAtAReadWithNothingQueuedBehindIt (tests/ft/rate_window_test.cpp),
// read by read. Over loopback the backlog could not be made deterministic: the receive thread
// starts while the fake sensor is still sending it, and a read that catches up mid-backlog is,
// correctly, a caught-up read (CI saw 1336 Hz once).

TEST(NetFtSource, HostSideTareZeroesTheMeanOfTheNextSamples) {
  FakeSensor sensor;
  ft::NetFtOptions o;
  o.port = sensor.port;
  o.start_retries = 50;
  ft::NetFtUdpSource src(o);
  std::thread starter([&] { src.start(); });
  std::uint8_t req[64];
  std::size_t n;
  ASSERT_TRUE(sensor.receive(req, n));
  sensor.send_record(1, 0, -3'000'000);
  starter.join();
  ASSERT_TRUE(wait_until([&] { return src.stats().received >= 1; }));
  src.tare(4);
  for (std::uint32_t i = 2; i <= 5; ++i) sensor.send_record(i, 0, -2'000'000);  // tared at -2 N
  sensor.send_record(6, 0, -12'000'000);
  ASSERT_TRUE(wait_until([&] { return src.stats().received >= 6; }));
  ft::FtSample s;
  ASSERT_TRUE(src.rt_latest(s));
  EXPECT_DOUBLE_EQ(s.wrench().force_n.z(), -10.0);
  EXPECT_DOUBLE_EQ(s.raw_wrench().force_n.z(), -12.0);
}

TEST(NetFtSource, UnreachableSensorFailsWithWhatToCheck) {
  FakeSensor silent;  // bound, never answers
  ft::NetFtOptions o;
  o.port = silent.port;
  o.start_retries = 2;
  o.receive_timeout_ms = 20;
  ft::NetFtUdpSource src(o);
  try {
    src.start();
    FAIL();
  } catch (const robocut::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("sent no data after 2 start requests"), std::string::npos);
  }
}

namespace {
struct Synthetic {
  std::atomic<std::int32_t> n{0};
  void operator()(std::int32_t c[6]) {
    const int k = n.fetch_add(1);
    for (int i = 0; i < 6; ++i) c[i] = (k % 1000) * 1000 + i;
  }
};
}  // namespace

namespace {
/// A finite stream of `count` records, `per_datagram` to a datagram, has ended: every record
/// produced or skipped, every datagram counted (a record is counted before its datagram is sent,
/// the datagram after) and every record sent received.
bool stream_ended(const sim::NetFtServer& server, const ft::NetFtUdpSource& src,
                  std::uint64_t count, std::uint64_t per_datagram) {
  const auto ss = server.stats();
  return ss.records_sent + ss.skipped >= count &&
         ss.datagrams_sent == (ss.records_sent + per_datagram - 1) / per_datagram &&
         src.stats().received >= ss.records_sent;
}

/// The only loss is what the server skipped after a stall of its own thread (none on a quiet
/// machine).
void expect_only_the_skipped_records_lost(const sim::NetFtServerStats& ss, const ft::FtStats& s,
                                          std::uint64_t count) {
  EXPECT_EQ(ss.records_sent + ss.skipped, count);
  EXPECT_EQ(s.received, ss.records_sent);
  EXPECT_EQ(s.lost, ss.skipped);
}
}  // namespace

TEST(NetFtLoopback, StreamsTenSecondsAtOneKilohertzAndEveryRecordSentArrives) {
  Synthetic syn;
  sim::NetFtServerOptions so;
  so.rate_hz = 1000;
  // SCHED_FIFO, as in AccountsExactlyForInjectedLoss: a real sensor's clock never stalls. A
  // server thread still held off the CPU for more than the 100 ms it makes up for skips the
  // records of the stall (`skipped`), and then only those are lost (ctest -j2 beside two busy
  // loops lost 107 of 10,000 so, and once the source asked again after a silence).
  so.rt_priority = 80;
  sim::NetFtServer server(so, [&](std::int32_t c[6]) { syn(c); });
  server.start();
  ft::NetFtOptions o;
  o.port = server.port();
  o.sample_count = 10000;  // 10 s at 1 kHz
  o.realtime_thread = true;
  o.receive_timeout_ms = 5000;  // a stall of the server is not a silence here
  ft::NetFtUdpSource src(o);
  src.start();
  ASSERT_TRUE(wait_until([&] { return stream_ended(server, src, 10000, 1); }, 120));
  const auto s = src.stats();
  const auto ss = server.stats();
  expect_only_the_skipped_records_lost(ss, s, 10000);
  EXPECT_EQ(s.duplicated, 0U);
  EXPECT_EQ(s.reordered, 0U);
  EXPECT_EQ(s.malformed, 0U);
  EXPECT_EQ(s.start_requests, 0U) << "one stream";
  ft::FtSample last;
  ASSERT_TRUE(src.rt_latest(last));
  EXPECT_EQ(last.sequence, 10000U);
}

TEST(NetFtLoopback, AccountsExactlyForInjectedLoss) {
  Synthetic syn;
  sim::NetFtServerOptions so;
  so.rate_hz = 2000;
  so.drop_every = 7;
  // Both threads SCHED_FIFO: fewer stalls. A server thread held off the CPU for more than 100 ms
  // still happens on a loaded 2-core VM (twice in 2026-12): it skips the records of the stall
  // (a sequence gap, as a sensor whose host stalled gives), counted in `skipped`. That loss is
  // accounted for below as exactly as the injected loss.
  so.rt_priority = 80;
  sim::NetFtServer server(so, [&](std::int32_t c[6]) { syn(c); });
  server.start();
  ft::NetFtOptions o;
  o.port = server.port();
  o.realtime_thread = true;
  // A stall of the server beyond the source's silence time-out would make the source ask again
  // (a new stream, another test: ASilentStreamIsRequestedAgain...); it is not a silence here.
  o.receive_timeout_ms = 5000;
  constexpr std::uint64_t kCount = 7001;  // the last record, 7001, is never skipped
  o.sample_count = kCount;
  ft::NetFtUdpSource src(o);
  src.start();
  // The stream has ended (every record produced or skipped), the server has accounted for every
  // record it produced (it counts a record before deciding to drop or send its datagram, and the
  // datagram after sending it: in between, under TSan, the receiver once had it before the
  // count), and each datagram sent has arrived.
  ASSERT_TRUE(wait_until(
      [&] {
        const auto ss = server.stats();
        return ss.records_sent + ss.skipped >= kCount &&
               ss.dropped + ss.datagrams_sent == ss.records_sent &&
               src.stats().received >= ss.datagrams_sent;
      },
      120));
  const auto s = src.stats();
  const auto ss = server.stats();
  // One record per datagram; datagrams 7, 14, ... of those produced are dropped.
  const std::uint64_t produced = kCount - ss.skipped;
  EXPECT_EQ(ss.records_sent, produced);
  EXPECT_EQ(ss.dropped, produced / 7);
  EXPECT_EQ(ss.datagrams_sent, produced - produced / 7);
  EXPECT_EQ(s.received, ss.datagrams_sent);
  // The receiver counts a gap when the next datagram comes: a dropped last one is not seen.
  const std::uint64_t trailing = produced % 7 == 0 ? 1 : 0;
  EXPECT_EQ(s.lost, ss.dropped + ss.skipped - trailing);
  if (ss.skipped == 0) {
    EXPECT_EQ(s.lost, 1000U);
    EXPECT_EQ(s.received, 6001U);
  }
}

TEST(NetFtLoopback, BufferedModeCarriesSeveralRecordsPerDatagram) {
  Synthetic syn;
  sim::NetFtServerOptions so;
  so.rate_hz = 2000;
  so.buffered_records = 8;
  so.rt_priority = 80;  // as in AccountsExactlyForInjectedLoss
  sim::NetFtServer server(so, [&](std::int32_t c[6]) { syn(c); });
  server.start();
  ft::NetFtOptions o;
  o.port = server.port();
  o.buffered = true;
  o.sample_count = 800;
  // The datagram count is the assertion: no silence on a loaded machine may restart the stream.
  o.receive_timeout_ms = 5000;
  ft::NetFtUdpSource src(o);
  src.start();
  // Every record produced (or skipped: a server stall beyond the 50 ms it makes up for at 2 kHz)
  // and every datagram sent has arrived.
  ASSERT_TRUE(wait_until([&] { return stream_ended(server, src, 800, 8); }, 60));
  const auto s = src.stats();
  const auto ss = server.stats();
  expect_only_the_skipped_records_lost(ss, s, 800);
  // Eight records to a datagram, the last one whatever is left (100 when nothing was skipped).
  EXPECT_EQ(ss.datagrams_sent, (ss.records_sent + 7) / 8);
  EXPECT_EQ(s.start_requests, 0U) << "one stream";
}

TEST(NetFtLoopback, AFiniteRequestThatDeliveredItsCountIsNotRequestedAgain) {
  Synthetic syn;
  sim::NetFtServerOptions so;
  so.rate_hz = 1000;
  sim::NetFtServer server(so, [&](std::int32_t c[6]) { syn(c); });
  server.start();
  ft::NetFtOptions o;
  o.port = server.port();
  o.sample_count = 50;
  o.receive_timeout_ms = 20;
  ft::NetFtUdpSource src(o);
  src.start();
  ASSERT_TRUE(wait_until([&] { return src.stats().received >= 50; }, 60));
  // Silences follow (the sensor sent what was asked); each is counted, none re-requests.
  const auto stale0 = src.stats().stale;
  const auto commands0 = server.stats().commands;
  ASSERT_TRUE(wait_until([&] { return src.stats().stale >= stale0 + 5; }, 60));
  EXPECT_EQ(src.stats().received, 50U);
  EXPECT_EQ(server.stats().commands, commands0) << "a finished request was sent again";
}

TEST(NetFtLoopback, SaturationAndSilenceKnobsAreReportedNotPassedOn) {
  Synthetic syn;
  sim::NetFtServerOptions so;
  so.rate_hz = 1000;
  sim::NetFtServer server(so, [&](std::int32_t c[6]) { syn(c); });
  server.start();
  ft::NetFtOptions o;
  o.port = server.port();
  o.receive_timeout_ms = 20;
  ft::NetFtUdpSource src(o);
  src.start();
  ASSERT_TRUE(wait_until([&] { return src.stats().received >= 50; }));
  server.set_saturate(true);
  ASSERT_TRUE(wait_until([&] { return src.stats().saturated >= 20; }));
  ft::FtSample before, after;
  src.rt_latest(before);
  ASSERT_TRUE(wait_until([&] { return src.stats().saturated >= 40; }));
  src.rt_latest(after);
  EXPECT_EQ(before.sequence, after.sequence) << "saturated samples must not reach the slot";
  server.set_silent(true);
  const auto stale0 = src.stats().stale;
  ASSERT_TRUE(wait_until([&] { return src.stats().stale >= stale0 + 3; }));
}
