// The two-process set-up of a robot PC: robocut-sim serve (the controller and the sensor) and
// robocutd in live mode talking to it over loopback. robocutd is killed with SIGKILL mid-cut (a
// crash) and started again (what Restart=on-failure would do): the arm must not move until the
// new daemon commands it. Observed as the controller reports it, through a second, read-only
// RTDE client: every data package's TCP speed.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <fstream>
#include <mutex>
#include <thread>

#include "child_process.hpp"
#include "daemon_fixture.hpp"
#include "robocut/ur/rtde_client.hpp"

using namespace robocut;
using test::ApiClient;
using test::Child;
using test::connect_when_ready;
using test::json;
using test::relax;
using test::wait_until;

namespace {

/// Every data package's TCP speed, from a read-only RTDE client.
struct Observer {
  ur::RtdeClient client;
  std::thread th;
  std::atomic<bool> run{true};
  std::mutex mu;
  std::uint64_t packages = 0;
  double max_speed = 0;  // since the last reset
  double last_speed = 0;
  explicit Observer(int port)
      : client([port] {
          ur::RtdeClientOptions o;
          o.port = port;
          o.command_inputs = false;
          o.outputs = {"timestamp", "actual_TCP_speed"};
          o.read_timeout_ms = 2000;
          return o;
        }()) {
    client.connect();
    th = std::thread([this] {
      std::uint64_t seen = 0;
      while (run.load()) {
        ur::RobotState s;
        if (client.rt_latest(s) && s.packages != seen) {
          seen = s.packages;
          const double v =
              std::sqrt(s.tcp_speed[0] * s.tcp_speed[0] + s.tcp_speed[1] * s.tcp_speed[1] +
                        s.tcp_speed[2] * s.tcp_speed[2]);
          const std::lock_guard<std::mutex> l(mu);
          ++packages;
          last_speed = v;
          max_speed = std::max(max_speed, v);
        }
        std::this_thread::sleep_for(std::chrono::microseconds(500));
      }
    });
  }
  ~Observer() {
    run = false;
    th.join();
  }
  void reset() {
    const std::lock_guard<std::mutex> l(mu);
    max_speed = 0;
  }
  double max() {
    const std::lock_guard<std::mutex> l(mu);
    return max_speed;
  }
  double last() {
    const std::lock_guard<std::mutex> l(mu);
    return last_speed;
  }
  std::uint64_t count() {
    const std::lock_guard<std::mutex> l(mu);
    return packages;
  }
};

}  // namespace

TEST(Restart, ADaemonKilledMidCutAndStartedAgainLeavesTheArmStillUntilCommanded) {
  const std::string dir = test::fresh_dir("restart");
  const std::string cfg = dir + "/live.toml";
  Child sim(test::sim_serve_argv(cfg, {"--food", "potato"}), true, dir + "/sim.err");
  const json ports = json::parse(sim.line());
  relax(cfg, dir);
  Observer obs(ports["rtde_port"].get<int>());
  const std::string sock = dir + "/d.sock";
  const std::vector<std::string> daemon_argv{
      ROBOCUT_BIN_DIR "/robocutd", "--config", cfg, "--socket", sock, "--log-dir", dir + "/logs"};

  auto first = std::make_unique<Child>(daemon_argv, false, dir + "/d1.err");
  auto c = connect_when_ready(sock);
  ASSERT_TRUE(c->request({{"cmd", "home"}, {"wait", true}})["ok"]);
  ASSERT_TRUE(c->request(
      {{"cmd", "cut"}, {"slices", 3}, {"fz_n", -30}, {"vs_cm_s", 2.0}, {"record", false}})["ok"]);
  ASSERT_TRUE(wait_until(
      [&] {
        const json s = c->request({{"cmd", "status"}})["result"];
        return s["phase"] == "cutting" && std::abs(s["set_points"]["vs_cm_s"].get<double>()) > 0;
      },
      60));
  ASSERT_TRUE(wait_until([&] { return obs.last() > 0.005; }, 30)) << "sawing before the crash";
  c.reset();
  first->kill(SIGKILL);
  ::unlink(sock.c_str());
  // The dead session's program stops on its input watchdog; the arm comes to rest.
  ASSERT_TRUE(wait_until([&] { return obs.last() < 1e-6; }, 30));

  obs.reset();
  const std::uint64_t before = obs.count();
  Child second(daemon_argv, false, dir + "/d2.err");
  c = connect_when_ready(sock);
  json st = c->request({{"cmd", "status"}})["result"];
  EXPECT_EQ(st["phase"], "idle");
  EXPECT_TRUE(st["robot"]["program_running"]);
  EXPECT_NE(st["robot"]["session_token"], 0);
  // A second of controller time after the new daemon is ready, with nothing commanded.
  const std::uint64_t ready_at = obs.count();
  ASSERT_TRUE(wait_until([&] { return obs.count() >= ready_at + 500; }, 60));
  EXPECT_GT(ready_at, before) << "the observer saw the whole start-up";
  // At rest: what remains is the arm model's decay tail of the last stop (below 1 um/s).
  EXPECT_LT(obs.max(), 1e-5) << "the arm moved without a command from the new daemon";
  // Commanded, it moves.
  ASSERT_TRUE(c->request({{"cmd", "home"}, {"wait", true}})["ok"]);
  EXPECT_GT(obs.max(), 0.01);
  c->request({{"cmd", "shutdown"}});
}
