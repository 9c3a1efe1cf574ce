// The RTDE client against the simulator's RTDE server on loopback (kernel-assigned ports).
// Assertions are protocol facts: counts, timestamps, states; waits poll up to a deadline.
#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include "../support/loaded_machine.hpp"
#include "../support/wait.hpp"

#include <atomic>
#include <cmath>
#include <ctime>
#include <functional>

#include "../sim/sim_fixture.hpp"
#include "robocut/common/error.hpp"
#include "robocut/sim/rtde_server.hpp"
#include "robocut/sim/sim_robot.hpp"
#include "robocut/ur/register_map.hpp"
#include "robocut/ur/rtde_client.hpp"

using namespace robocut;
using robocut::test::wait_until;
namespace regs = ur::regs;

namespace {

/// The program's input watchdog here: loaded_machine.hpp's (the shipped 10 Hz is asserted on the
/// simulated controller's virtual clock, sim/sim_robot_test.cpp).
double test_watchdog_hz() { return std::stod(robocut::test::test_watchdog_hz()); }

/// Plant + simulated UR5e + RTDE server. The controller's cycle is hard real time, so the
/// server runs SCHED_FIFO, and the client's receive thread too, with a read deadline a stalled
/// thread does not trip: on a loaded 2-core VM even a SCHED_FIFO thread is now and then held off
/// the CPU for 100 ms or more (docs/architecture.md, "Tests on a loaded machine"). A SCHED_OTHER
/// server then ran the missed cycles in a burst after the stall: simulated time went on without
/// the client's input and the program's 10 Hz watchdog could stop a commanded move. The deadline
/// has its own tests, which set it (ReadDeadlineExpiresWhenTheControllerStopsSending,
/// AReceiveGapSendsAStopBeforeTheLinkCloses).
struct Cell {
  sim::Plant plant{test::foods(), test::knives(), sim::PlantConfig{}, 1};
  sim::SimRobot robot{plant};
  std::unique_ptr<sim::RtdeServer> server;
  explicit Cell(int port = 0, int rt_priority = 80) {
    plant.load_food("cucumber", 1, false);
    plant.place_edge_above_food(0.05);
    sim::RtdeServerOptions o;
    o.port = port;
    o.rt_priority = rt_priority;
    server = std::make_unique<sim::RtdeServer>(o, robot);
    server->start();
  }
  ur::RtdeClientOptions client_options() const {
    ur::RtdeClientOptions o;
    o.port = server->port();
    o.realtime_thread = true;
    o.read_timeout_ms = 5000;
    return o;
  }
};

/// A raw TCP connection for protocol abuse.
struct Raw {
  int fd;
  explicit Raw(int port, int rcvbuf = 0) {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (rcvbuf > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  }
  ~Raw() { ::close(fd); }
  void send(const std::uint8_t* p, std::size_t n) { ::send(fd, p, n, MSG_NOSIGNAL); }
  /// Read one package (blocking, 5 s).
  std::vector<std::uint8_t> read_package() {
    timeval tv{5, 0};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    std::uint8_t h[3];
    if (::recv(fd, h, 3, MSG_WAITALL) != 3) return {};
    const std::size_t n = static_cast<std::size_t>((h[0] << 8) | h[1]);
    std::vector<std::uint8_t> p(h, h + 3);
    p.resize(n);
    if (n > 3 && ::recv(fd, p.data() + 3, n - 3, MSG_WAITALL) != static_cast<ssize_t>(n - 3))
      return {};
    return p;
  }
  bool closed_by_peer() {
    std::uint8_t b[4096];
    for (;;) {
      const ssize_t n = ::recv(fd, b, sizeof b, MSG_DONTWAIT);
      if (n == 0) return true;
      if (n < 0) return errno != EAGAIN && errno != EWOULDBLOCK;
    }
  }
};

}  // namespace

TEST(RtdeLoopback, HandshakeNegotiatesVersionTwoAndAssignsRecipes) {
  Cell cell;
  ur::RtdeClient c(cell.client_options());
  c.connect();
  EXPECT_EQ(c.controller_version()[0], 5U);
  EXPECT_EQ(c.output_recipe().id, 1);
  EXPECT_EQ(c.input_recipe().id, 1);  // the first input recipe of this connection
  EXPECT_EQ(c.output_recipe().fields.size(), ur::default_output_fields().size());
  ASSERT_TRUE(wait_until([&] { return c.stats().packages > 10; }));
  ur::RobotState s;
  ASSERT_TRUE(c.rt_latest(s));
  EXPECT_EQ(s.robot_mode, ur::kRobotModeRunning);
  EXPECT_EQ(s.safety_mode, ur::kSafetyNormal);
  // The knife was placed 5 cm above a 3.5 cm cucumber; the TCP sits 19 cm above the edge.
  EXPECT_NEAR(s.tcp_pose[2], 0.035 + 0.05 + 0.19, 0.01);
}

TEST(RtdeLoopback, FiveHundredHertzForTenSecondsWithoutALostPackage) {
  // With the shipped 50 ms read deadline this test faulted on a loaded 2-core VM (ctest -j2
  // beside two busy loops: the client closed the link and the count stopped); see Cell.
  Cell cell;
  ur::RtdeClient c(cell.client_options());
  c.connect();
  ASSERT_TRUE(wait_until([&] { return c.stats().packages >= 5000; }, 120));
  const auto st = c.stats();
  EXPECT_EQ(st.timestamp_gaps, 0U);  // consecutive timestamps 2 ms apart: nothing lost
  EXPECT_EQ(st.malformed, 0U);
  EXPECT_EQ(st.deadline_faults, 0U);
  ur::RobotState s;
  ASSERT_TRUE(c.rt_latest(s));
  EXPECT_NEAR(s.timestamp, 0.002 * static_cast<double>(cell.server->stats().cycles), 1.0);
}

TEST(RtdeLoopback, LowerFrequencyUsesFloorOf500OverF) {
  Cell cell;
  auto o = cell.client_options();
  o.frequency_hz = 125;  // every 4th cycle
  ur::RtdeClient c(o);
  c.connect();
  ASSERT_TRUE(wait_until([&] { return c.stats().packages >= 20; }));
  ur::RobotState a, b;
  c.rt_latest(a);
  ASSERT_TRUE(wait_until([&] {
    c.rt_latest(b);
    return b.packages > a.packages;
  }));
  const double dt = (b.timestamp - a.timestamp) / static_cast<double>(b.packages - a.packages);
  EXPECT_NEAR(dt, 0.008, 1e-9);
  EXPECT_EQ(c.stats().timestamp_gaps, 0U);
}

TEST(RtdeLoopback, UnknownOutputFieldIsNotFoundNamingIt) {
  Cell cell;
  auto o = cell.client_options();
  o.outputs = {"timestamp", "actual_TCP_posee"};
  ur::RtdeClient c(o);
  try {
    c.connect();
    FAIL();
  } catch (const robocut::FormatError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("'actual_TCP_posee' is NOT_FOUND"));
  }
  EXPECT_FALSE(c.connected());
}

TEST(RtdeLoopback, InputsOwnedByAnotherClientAreInUse) {
  Cell cell;
  ur::RtdeClient first(cell.client_options());
  first.connect();
  ur::RtdeClient second(cell.client_options());
  try {
    second.connect();
    FAIL();
  } catch (const robocut::FormatError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("IN_USE"));
  }
  // Once the owner leaves, the registers are free again.
  first.disconnect();
  ASSERT_TRUE(wait_until(
      [&] {
        try {
          second.connect();
          return true;
        } catch (const robocut::Error&) {
          return false;
        }
      },
      10));
}

TEST(RtdeLoopback, StartWithoutAnOutputRecipeIsRefused) {
  Cell cell;
  Raw raw(cell.server->port());
  std::uint8_t b[16];
  raw.send(b, ur::rtde::encode_start(b));
  const auto p = raw.read_package();
  ASSERT_EQ(p.size(), 4U);
  EXPECT_EQ(p[2], 'S');
  EXPECT_EQ(p[3], 0);  // refused
}

TEST(RtdeLoopback, AClientThatStopsReadingIsDisconnected) {
  Cell cell;
  Raw raw(cell.server->port(), 4096);
  std::uint8_t b[256];
  raw.send(b, ur::rtde::encode_setup_outputs(
                  500, "timestamp,actual_q,actual_TCP_pose,actual_TCP_speed", b));
  ASSERT_FALSE(raw.read_package().empty());
  raw.send(b, ur::rtde::encode_start(b));
  // ... and never read again.
  ASSERT_TRUE(wait_until([&] { return cell.server->stats().closed_not_reading >= 1; }, 60));
  // The server's socket may still be flushing what it had queued before its FIN: drain until the
  // end of the stream arrives instead of expecting it in the first read.
  EXPECT_TRUE(wait_until([&] { return raw.closed_by_peer(); }, 10));
  EXPECT_EQ(cell.server->stats().closed_not_reading, 1U);
}

TEST(RtdeLoopback, MalformedOrOversizedPackagesCloseThatConnectionOnly) {
  Cell cell;
  ur::RtdeClient good(cell.client_options());
  good.connect();
  for (const std::vector<std::uint8_t>& junk :
       {std::vector<std::uint8_t>{0x00, 0x01, 0x55}, std::vector<std::uint8_t>{0x20, 0x00, 0x55},
        std::vector<std::uint8_t>{0x00, 0x04, 'X', 0}}) {
    Raw raw(cell.server->port());
    raw.send(junk.data(), junk.size());
    ASSERT_TRUE(wait_until([&] { return raw.closed_by_peer(); }, 10));
  }
  // The server publishes its counters once per controller cycle, after closing the connection:
  // a client can see the close first (it did under TSan).
  EXPECT_TRUE(wait_until([&] { return cell.server->stats().malformed >= 3U; }, 10))
      << "malformed: " << cell.server->stats().malformed;
  const auto before = good.stats().packages;
  ASSERT_TRUE(wait_until([&] { return good.stats().packages > before + 50; }));
  EXPECT_TRUE(good.connected());
}

TEST(RtdeLoopback, ReconnectAfterAServerRestartReinitialisesEverything) {
  auto cell = std::make_unique<Cell>();
  const int port = cell->server->port();
  ur::RtdeClient c(cell->client_options());
  c.connect();
  ASSERT_TRUE(wait_until([&] { return c.stats().packages > 20; }));
  cell->server->stop();
  ASSERT_TRUE(wait_until([&] { return !c.connected(); }, 10));  // read deadline or EOF
  Cell again(port);
  c.reconnect();
  const auto before = c.stats().packages;
  ASSERT_TRUE(wait_until([&] { return c.stats().packages > before + 50; }));
  EXPECT_EQ(c.stats().connects, 2U);
  EXPECT_EQ(c.input_recipe().id, 1);  // ids start again at 1 on the new connection
}

TEST(RtdeLoopback, ReadDeadlineExpiresWhenTheControllerStopsSending) {
  Cell cell;
  auto o = cell.client_options();
  o.read_timeout_ms = 30;
  ur::RtdeClient c(o);
  c.connect();
  ASSERT_TRUE(wait_until([&] { return c.stats().packages > 10; }));
  cell.server->skip_cycles(1000);  // 2 s of silence
  ASSERT_TRUE(wait_until([&] { return !c.connected(); }, 10));
  EXPECT_EQ(c.stats().deadline_faults, 1U);
}

TEST(RtdeLoopback, CommandsMoveTheArmAndTheWatchdogStopsItWhenTheClientGoesSilent) {
  Cell cell;
  auto o = cell.client_options();
  o.session_token = 4242;
  ur::RtdeClient c(o);
  c.connect();
  ASSERT_EQ(cell.robot.request_program(test::shipped_program(4242, test_watchdog_hz())), "");
  ur::RobotState s0;
  ASSERT_TRUE(wait_until([&] { return c.rt_latest(s0); }));
  const double z0 =
      s0.tcp_pose[2];  // observed through RTDE only: the plant runs on the server thread
  double p[8] = {0.0, 0.0, 0.01, 1.0, 0, 0, 0, 0};  // speedl up at 1 cm/s
  ur::RobotState s;
  int sent = 0;
  ASSERT_TRUE(wait_until([&] {
    c.rt_send_command(regs::kCmdSpeedL, 1, p);
    ++sent;
    c.rt_latest(s);
    return s.tcp_speed[2] > 0.009;
  }));
  EXPECT_EQ(s.out_int[regs::kState - 24], regs::kStateMoving);
  EXPECT_EQ(s.out_int[regs::kAckSeq - 24], 1);
  // Silence: no more input packages. The program's watchdog (action "stop") ends the program,
  // which stops the arm; the program-running bit of robot_status_bits clears.
  ASSERT_TRUE(wait_until([&] {
    c.rt_latest(s);
    return s.out_int[regs::kState - 24] == regs::kStateNotRunning &&
           std::abs(s.tcp_speed[2]) < 1e-6;
  }));
  EXPECT_EQ(s.robot_status_bits & 2U, 0U);
  EXPECT_EQ(s.runtime_state, 1U);  // STOPPED
  EXPECT_EQ(cell.robot.watchdog_stops(), 1U);
  EXPECT_FALSE(cell.robot.program_running());
  EXPECT_GT(s.tcp_pose[2], z0);
  EXPECT_GT(sent, 0);
}

TEST(RtdeLoopback, AnInjectedProtectiveStopIsReportedAndHaltsMotion) {
  Cell cell;
  ur::RtdeClient c(cell.client_options());
  c.connect();
  cell.robot.protective_stop_at(0.0);
  ur::RobotState s;
  ASSERT_TRUE(wait_until([&] {
    c.rt_latest(s);
    return s.safety_mode == ur::kSafetyProtectiveStop;
  }));
  EXPECT_NE(s.safety_status_bits & (1U << 2), 0U);
  double p[8] = {0.0, 0.0, 0.02, 1.0, 0, 0, 0, 0};
  for (int i = 0; i < 50; ++i) c.rt_send_command(regs::kCmdSpeedL, 2, p);
  ASSERT_TRUE(wait_until([&] { return c.stats().packages > s.packages + 100; }));
  c.rt_latest(s);
  EXPECT_LT(std::abs(s.tcp_speed[2]), 1e-9) << "no motion during a protective stop";
  cell.robot.unlock_protective_stop();
  ASSERT_TRUE(wait_until([&] {
    c.rt_latest(s);
    return s.safety_mode == ur::kSafetyNormal;
  }));
}

TEST(RtdeLoopback, AReceiveGapSendsAStopBeforeTheLinkCloses) {
  Cell cell;
  auto o = cell.client_options();
  o.read_timeout_ms = 30;
  o.session_token = 99;
  ur::RtdeClient c(o);
  c.connect();
  ASSERT_EQ(cell.robot.request_program(test::shipped_program(99, test_watchdog_hz())), "");
  double p[8] = {0.0, 0.0, 0.01, 1.0, 0, 0, 0, 0};
  ur::RobotState s;
  ASSERT_TRUE(wait_until([&] {
    c.rt_send_command(regs::kCmdSpeedL, 3, p);
    return c.rt_latest(s) && s.tcp_speed[2] > 0.005;
  }));
  cell.server->skip_cycles(1000);  // the controller's data stops; our sending still works
  ASSERT_TRUE(wait_until([&] { return !c.connected(); }, 10));
  // The controller holds the stop: command 2, a sequence number never used before, our token.
  std::uint8_t b[8];
  const auto reg = [&](const char* name) {
    cell.robot.output_value(name, b);
    return static_cast<std::int32_t>(ur::rtde::get_u32(b));
  };
  ASSERT_TRUE(wait_until([&] { return reg("input_int_register_24") == regs::kCmdStop; }, 10));
  EXPECT_EQ(c.stats().gap_stops, 1U);
  cell.robot.output_value("input_int_register_25", b);
  EXPECT_EQ(static_cast<std::int32_t>(ur::rtde::get_u32(b)), regs::own_stop_seq(3));
  cell.robot.output_value("input_int_register_26", b);
  EXPECT_EQ(static_cast<std::int32_t>(ur::rtde::get_u32(b)), 99);
}

namespace {
std::atomic<int> g_partial_after{-1};  // the send that is cut short (counted down)
ssize_t half_send(int fd, const void* p, std::size_t n, int flags) {
  if (g_partial_after.fetch_sub(1) == 0) return ::send(fd, p, n / 2, flags);
  return ::send(fd, p, n, flags);
}
}  // namespace

TEST(RtdeLoopback, APartialSendClosesTheLinkAndAReconnectReinitialises) {
  Cell cell;
  auto o = cell.client_options();
  o.send_fn = half_send;
  ur::RtdeClient c(o);
  c.connect();
  double p[8] = {};
  g_partial_after = 5;
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(c.rt_send_command(regs::kCmdStop, -1, p));
  EXPECT_FALSE(c.rt_send_command(regs::kCmdStop, -1, p));  // half of it went out
  EXPECT_FALSE(c.connected());
  EXPECT_EQ(c.stats().partial_sends, 1U);
  EXPECT_FALSE(c.rt_send_command(regs::kCmdStop, -1, p)) << "nothing more on a broken stream";
  c.reconnect();
  EXPECT_TRUE(c.connected());
  EXPECT_TRUE(c.rt_send_command(regs::kCmdStop, -1, p));
  EXPECT_EQ(c.stats().connects, 2U);
}

TEST(RtdeLoopback, AnOutputRecipeLargerThanAPackageIsRefusedAndTheServerGoesOn) {
  Cell cell;
  Raw r(cell.server->port());
  std::string names;
  for (int i = 0; i < 200; ++i) names += (i ? "," : "") + std::string("actual_q");
  std::uint8_t b[ur::rtde::kMaxPackage];
  r.send(b, ur::rtde::encode_request_protocol_version(2, b));
  ASSERT_FALSE(r.read_package().empty());
  r.send(b, ur::rtde::encode_setup_outputs(500, names, b));
  const auto reply = r.read_package();
  ASSERT_GE(reply.size(), 4U);
  EXPECT_EQ(reply[2], static_cast<std::uint8_t>(ur::rtde::Type::kSetupOutputs));
  EXPECT_EQ(reply[3], 0) << "recipe id 0: refused";
  r.send(b, ur::rtde::encode_start(b));
  const auto start = r.read_package();
  ASSERT_EQ(start.size(), 4U);
  EXPECT_EQ(start[3], 0) << "no recipe, no start";
  // The server is alive: a normal client gets its data.
  ur::RtdeClient c(cell.client_options());
  c.connect();
  ASSERT_TRUE(wait_until([&] { return c.stats().packages > 10; }));
}
