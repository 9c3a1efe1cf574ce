// One control step, two I/Os: the lockstep I/O (sim::LockstepIo, what robocut-sim, the knife
// experiments and the learner's training run) and the daemon's live I/O (LiveIo over a real Net F/T
// source receiving RDT datagrams on loopback) hand the control step the same inputs for the same
// sensor stream, so its measurement, sequencer and commands agree tick by tick.
//
// The stream is recorded from a lockstep cut (every sample the step consumed, tick by tick, and
// the robot feedback it read); the live side gets the same samples as RDT records from a scripted
// sensor socket, one tick's worth at a time, and ticks once the source has received them. Robot
// feedback comes from the recording on both sides (the RTDE path is LiveIo's own test below).
#include <arpa/inet.h>
#include <gtest/gtest.h>

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <thread>
#include <vector>

#include "../support/wait.hpp"
#include "daemon/live_io.hpp"
#include "robocut/ft/netft_udp.hpp"
#include "robocut/ft/rdt.hpp"
#include "robocut/sim/rtde_server.hpp"
#include "robocut/sim/sim_robot.hpp"
#include "sim_io.hpp"

using namespace robocut;
using robocut::test::wait_until;
namespace rdt = robocut::ft::rdt;

namespace {

struct Tick {
  common::RobotFeedback robot{};
  bool have_robot = false;
  bool connected = false;
  std::vector<ft::FtSample> samples;
  control::StepOutput out;
};

/// Forwards to an I/O and records what the step read through it (lockstep side), or plays the
/// recorded robot feedback in front of the live I/O (live side).
class Recorder final : public control::ControlIo {
 public:
  explicit Recorder(control::ControlIo& io) : io_(io) {}
  Tick tick;
  bool rt_robot(common::RobotFeedback& f) noexcept override {
    tick.have_robot = io_.rt_robot(f);
    if (tick.have_robot) tick.robot = f;
    return tick.have_robot;
  }
  [[nodiscard]] bool rt_robot_connected() const noexcept override {
    return io_.rt_robot_connected();
  }
  bool rt_command(const common::MotionCommand& c) noexcept override { return io_.rt_command(c); }
  bool rt_safe_stop(double d) noexcept override { return io_.rt_safe_stop(d); }
  bool rt_next_ft(ft::FtSample& s) noexcept override {
    if (!io_.rt_next_ft(s)) return false;
    tick.samples.push_back(s);
    return true;
  }
  void rt_tare(int n) noexcept override { io_.rt_tare(n); }

 private:
  control::ControlIo& io_;
};

class PlayedRobot final : public control::ControlIo {
 public:
  explicit PlayedRobot(control::ControlIo& live) : live_(live) {}
  const Tick* tick = nullptr;
  bool rt_robot(common::RobotFeedback& f) noexcept override {
    if (!tick->have_robot) return false;
    f = tick->robot;
    return true;
  }
  [[nodiscard]] bool rt_robot_connected() const noexcept override { return tick->connected; }
  bool rt_command(const common::MotionCommand& c) noexcept override {
    (void)live_.rt_command(c);  // LiveIo packs the registers (no controller attached: not sent)
    return true;
  }
  bool rt_safe_stop(double d) noexcept override {
    (void)live_.rt_safe_stop(d);
    return true;
  }
  bool rt_next_ft(ft::FtSample& s) noexcept override { return live_.rt_next_ft(s); }
  void rt_tare(int n) noexcept override { live_.rt_tare(n); }

 private:
  control::ControlIo& live_;
};

/// The sensor end of the RDT protocol, scripted.
struct ScriptedSensor {
  int fd;
  int port;
  sockaddr_in peer{};
  std::uint32_t seq = 0;
  ScriptedSensor() {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    socklen_t l = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &l);
    port = ntohs(a.sin_port);
  }
  ~ScriptedSensor() { ::close(fd); }
  bool await_start() {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 10000) != 1) return false;
    std::uint8_t b[64];
    socklen_t l = sizeof peer;
    return ::recvfrom(fd, b, sizeof b, 0, reinterpret_cast<sockaddr*>(&peer), &l) == 8;
  }
  void send(const ft::FtSample& s) {
    rdt::Record r;
    r.rdt_sequence = ++seq;
    r.ft_sequence = seq;
    r.status = 0;
    for (int i = 0; i < 6; ++i)
      r.counts[i] = static_cast<std::int32_t>(std::lround(s.raw[i] * 1e6));
    std::uint8_t b[rdt::kRecordSize];
    rdt::encode_record(r, b);
    ::sendto(fd, b, sizeof b, 0, reinterpret_cast<sockaddr*>(&peer), sizeof peer);
  }
};

}  // namespace

TEST(ControlIo, LockstepAndLiveIoGiveTheControlStepTheSameInputsForTheSameSensorStream) {
  const auto cfg = test::config();
  // ---- lockstep: a fruit-knife cut through the cucumber, every input recorded.
  test::SimIo sim("cucumber", 5);
  Recorder rec(sim);
  control::ControlStep lock(cfg, sim.sequencer_config(), sim.ft_rate_hz());
  std::vector<Tick> ticks;
  const int kArmAt = 20, kTicks = 260;
  rec.rt_tare(100);
  control::SetPointSource src;
  src.fixed = {-30.0, 0.0};
  for (int k = 0; k < kTicks; ++k) {
    if (k == kArmAt) {
      ASSERT_TRUE(ticks.back().out.robot.program_running) << "the program reported in";
      lock.arm();
      ASSERT_TRUE(lock.sequencer().request_cut(1, src));
    }
    rec.tick = Tick{};
    rec.tick.connected = sim.rt_robot_connected();
    rec.tick.out = lock.rt_tick(sim.now_ns(), rec);
    ticks.push_back(rec.tick);
    sim.advance(lock.dt_s());
  }
  bool cut_seen = false;
  for (const auto& t : ticks) cut_seen = cut_seen || t.out.seq.phase == common::Phase::kCutting;
  ASSERT_TRUE(cut_seen) << "the recording reaches the cut";

  // ---- live: the same samples over RDT into the Net F/T source, through LiveIo.
  ScriptedSensor sensor;
  ft::NetFtOptions no;
  no.port = sensor.port;
  no.receive_timeout_ms = 200;  // a pause of the paced stream only counts as stale
  ft::NetFtUdpSource source(no);
  ur::RtdeClient rtde(ur::RtdeClientOptions{});  // not connected: commands are packed, not sent
  daemon::LiveIo live(rtde, source, nullptr, cfg.control.stop_decel_mps2);
  PlayedRobot played(live);
  control::ControlStep step(cfg, sim.sequencer_config(), sim.ft_rate_hz());
  std::thread starter([&] { source.start(); });
  ASSERT_TRUE(sensor.await_start());
  // The start is answered by the first record: a sample like the others.
  std::size_t sent = 0;
  const auto send = [&](const std::vector<ft::FtSample>& v, std::size_t from) {
    for (std::size_t i = from; i < v.size(); ++i) {
      sensor.send(v[i]);
      ++sent;
    }
    return wait_until([&] { return source.stats().received >= sent; }, 30);
  };
  ASSERT_FALSE(ticks[0].samples.empty());
  sensor.send(ticks[0].samples[0]);
  ++sent;
  starter.join();
  double max_diff = 0;
  int phase_mismatches = 0, command_mismatches = 0;
  std::uint64_t consumed = 0;
  for (std::size_t k = 0; k < ticks.size(); ++k) {
    const Tick& t = ticks[k];
    if (static_cast<int>(k) == kArmAt) {
      step.arm();
      ASSERT_TRUE(step.sequencer().request_cut(1, src));
    }
    // A sample is conditioned when it arrives: tick k's samples first, then what the step asked
    // for before them (the start-up tare was asked after the lockstep I/O had made tick 0's).
    ASSERT_TRUE(send(t.samples, k == 0 ? 1 : 0)) << "tick " << k;
    if (k == 0) live.rt_tare(100);
    played.tick = &t;
    const auto out = step.rt_tick(t.out.in.now_ns, played);
    consumed += t.samples.size();
    ASSERT_EQ(step.ft_samples(), consumed) << "tick " << k << ": the same samples consumed";
    for (int i = 0; i < 6; ++i)
      max_diff = std::max(max_diff, std::abs(out.wrench[i] - t.out.wrench[i]));
    if (out.seq.phase != t.out.seq.phase) ++phase_mismatches;
    if (std::abs(out.seq.cmd.v_mps[0] - t.out.seq.cmd.v_mps[0]) > 1e-6 ||
        std::abs(out.seq.cmd.v_mps[2] - t.out.seq.cmd.v_mps[2]) > 1e-6 ||
        out.seq.cmd.kind != t.out.seq.cmd.kind)
      ++command_mismatches;
  }
  // The wire carries int32 counts (1e6 per N): that rounding is the whole difference.
  EXPECT_LT(max_diff, 1e-5);
  EXPECT_EQ(phase_mismatches, 0);
  EXPECT_EQ(command_mismatches, 0);
  source.stop();
}

TEST(LiveIo, PublishesTheSensorOrientationFromEveryRobotStateItReads) {
  sim::Plant plant(test::foods(), test::knives(), sim::PlantConfig{}, 1);
  plant.load_food("cucumber", 1, false);
  plant.arm().set_wrist(M_PI);  // the serrated knife down: a rotation the identity would miss
  plant.place_edge_above_food(0.05);
  sim::SimRobot robot(plant);
  sim::RtdeServerOptions so;
  so.port = 0;
  sim::RtdeServer server(so, robot);
  server.start();
  ur::RtdeClientOptions co;
  co.port = server.port();
  ur::RtdeClient rtde(co);
  rtde.connect();
  ft::NetFtOptions no;
  ft::NetFtUdpSource source(no);  // not started: LiveIo only holds it
  rt::LatestSlot<ft::Rotation> slot;
  daemon::LiveIo live(rtde, source, &slot, 2.0);
  common::RobotFeedback f;
  ASSERT_TRUE(wait_until([&] { return live.rt_robot(f); }, 30));
  ft::Rotation r;
  ASSERT_GT(slot.read(r), 0) << "a state read publishes the orientation";
  const Eigen::Matrix3d want =
      ft::rotvec_to_matrix(common::Vec3(f.tcp_pose[3], f.tcp_pose[4], f.tcp_pose[5]));
  EXPECT_LT((r.matrix() - want).norm(), 1e-9);
  EXPECT_GT((r.matrix() - Eigen::Matrix3d::Identity()).norm(), 1.0);
  // Paused (a reconnect on the learner thread): no state is read, nothing is published.
  std::thread pauser([&] { live.pause([] { return std::uint64_t{0}; }); });
  ASSERT_TRUE(wait_until([&] { return !live.rt_robot(f); }, 30));
  pauser.join();
  const auto v0 = slot.version();
  EXPECT_FALSE(live.rt_robot(f));
  EXPECT_FALSE(live.rt_robot(f));
  EXPECT_EQ(slot.version(), v0) << "nothing published while paused";
  live.resume();
  EXPECT_TRUE(wait_until([&] { return live.rt_robot(f); }, 30));
  EXPECT_GT(slot.version(), v0);
  rtde.disconnect();
  server.stop();
}
