// What a local user can send robocutd (docs/operations.md, "what can a local user do"): bytes
// that are not JSON, not UTF-8, numbers beyond double, floods. None of it stops the daemon, and
// a stop never waits behind another client.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gmock/gmock.h>

#include <atomic>
#include <thread>

#include "daemon_fixture.hpp"

using namespace robocut;
using test::ApiClient;
using test::json;
using test::SimDaemon;
using test::wait_until;
using ::testing::HasSubstr;

TEST(Hardening, BytesThatAreNotUtf8GetAParseErrorAndTheDaemonGoesOnMidCut) {
  SimDaemon d("utf8", "potato");
  ApiClient c(d.socket()), other(d.socket());
  ASSERT_TRUE(c.request({{"cmd", "cut"}, {"slices", 1}, {"wait", false}, {"record", false}})["ok"]);
  ASSERT_TRUE(wait_until(
      [&] {
        return other.request({{"cmd", "status"}})["result"]["phase"] == "cutting";
      },
      60));
  for (const std::string& bad : {std::string("\xff\n"), std::string("{\"cmd\":\"st\xc3\x28\"}\n"),
                                 std::string("\"\xed\xa0\x80\"\n")}) {
    c.send_raw(bad);
    const json r = c.read();
    EXPECT_EQ(r["error"]["code"], "parse_error") << r.dump();
    EXPECT_THAT(r["error"]["message"].get<std::string>(), HasSubstr("\\x"));
  }
  // The connection and the cut go on.
  EXPECT_TRUE(c.request({{"cmd", "status"}})["ok"]);
  EXPECT_EQ(other.request({{"cmd", "status"}})["result"]["fault"], "none");
  EXPECT_TRUE(d.running());
}

TEST(Hardening, ANumberBeyondDoubleIsAnErrorNotTheEndOfTheDaemon) {
  SimDaemon d("overflow");
  ApiClient c(d.socket());
  c.send_raw("{\"cmd\":\"status\",\"id\":1e400}\n");
  const json r = c.read();
  EXPECT_EQ(r["error"]["code"], "parse_error") << r.dump();
  c.send_raw("{\"cmd\":\"cut\",\"slices\":99999999999999999999999}\n");
  EXPECT_FALSE(c.read()["ok"]);
  EXPECT_TRUE(c.request({{"cmd", "status"}})["ok"]);
  EXPECT_TRUE(d.running());
}

TEST(Hardening, AStopTakesEffectWithinABoundedNumberOfTicksWhileAnotherClientFloods) {
  SimDaemon d("flood", "potato");
  ApiClient mover(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  ASSERT_TRUE(
      mover.request({{"cmd", "cut"}, {"slices", 2}, {"wait", false}, {"record", false}})["ok"]);
  ASSERT_TRUE(wait_until(
      [&] {
        return mover.request({{"cmd", "status"}})["result"]["phase"] == "cutting";
      },
      60));
  // The flooder: 100,000 status requests as fast as it can write, reading its replies.
  ApiClient flood(d.socket());
  std::atomic<bool> run{true};
  std::atomic<std::uint64_t> replies{0};
  std::thread reader([&] {
    char b[65536];
    while (run.load()) {
      const ssize_t n = ::recv(flood.fd(), b, sizeof b, MSG_DONTWAIT);
      if (n > 0) {
        for (ssize_t i = 0; i < n; ++i) replies += b[i] == '\n' ? 1 : 0;
      } else {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    }
  });
  std::atomic<int> chunks_sent{0};
  std::thread writer([&] {
    const std::string line = "{\"cmd\":\"status\"}\n";
    std::string chunk;
    for (int i = 0; i < 1000; ++i) chunk += line;
    try {
      for (int i = 0; i < 100 && run.load(); ++i) {
        flood.send_raw(chunk);
        ++chunks_sent;
      }
    } catch (const std::exception&) {
      // dropped by the daemon
    }
  });
  ASSERT_TRUE(wait_until([&] { return replies.load() > 2000; }, 60)) << "the flood is on";
  const std::uint64_t t0 =
      mover.request({{"cmd", "status"}})["result"]["loop"]["ticks"].get<std::uint64_t>();
  ASSERT_TRUE(mover.request({{"cmd", "stop"}})["ok"]);
  const json f = sub.wait_event("fault");
  EXPECT_EQ(f["fault"], "operator_stop");
  // 0.5 s at 100 Hz. Without the bounded service the stop waited 2.7 s behind the flood.
  EXPECT_LE(f["tick"].get<std::uint64_t>(), t0 + 50);
  EXPECT_GT(chunks_sent.load(), 2) << "the flooder was still writing";
  run = false;
  writer.join();
  reader.join();
  EXPECT_TRUE(d.running());
}

TEST(Hardening, ASecondRdtClientStealingTheStreamIsAFaultThatResetClears) {
  // The sensor streams to whoever asked last (its web page, ATI's demo tool): a fault with a
  // short sensor age, the stream asked for again, and reset clears the fault.
  SimDaemon d("steal", "cucumber", "", "", "", {{"sensor_max_age_ms", "50.0"}});
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  const json st = c.request({{"cmd", "status"}})["result"];
  const int port = st["sim"]["netft_port"];
  const int thief = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  const std::uint8_t start[8] = {0x12, 0x34, 0, 2, 0, 0, 0, 0};
  ASSERT_EQ(::sendto(thief, start, 8, 0, reinterpret_cast<sockaddr*>(&a), sizeof a), 8);
  EXPECT_EQ(sub.wait_event("fault")["fault"], "sensor_stale");
  const json r = c.request({{"cmd", "reset"}});
  ASSERT_TRUE(r["ok"]) << r.dump();
  EXPECT_THAT(r["result"]["steps"].dump(), HasSubstr("F/T stream requested again"));
  const json after = c.request({{"cmd", "status"}})["result"];
  EXPECT_EQ(after["phase"], "idle");
  EXPECT_GE(after["sensor"]["start_requests"].get<int>(), 1);
  ::close(thief);
}
