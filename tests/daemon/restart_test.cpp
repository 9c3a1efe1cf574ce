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

#include "daemon_fixture.hpp"
#include "robocut/ur/rtde_client.hpp"

using namespace robocut;
using test::ApiClient;
using test::json;
using test::wait_until;

namespace {

/// A child process, killed when the test ends however it ends.
struct Child {
  pid_t pid = -1;
  int out = -1;  // its stdout, when captured
  Child(std::vector<std::string> argv, bool capture, const std::string& err_path) {
    int fds[2] = {-1, -1};
    if (capture && ::pipe(fds) != 0) throw std::runtime_error("pipe");
    std::vector<char*> a;
    for (auto& s : argv) a.push_back(s.data());
    a.push_back(nullptr);
    pid = ::fork();
    if (pid == 0) {
      if (capture) ::dup2(fds[1], STDOUT_FILENO);
      const int e = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (e >= 0) ::dup2(e, STDERR_FILENO);
      ::execv(a[0], a.data());
      ::_exit(127);
    }
    if (capture) {
      ::close(fds[1]);
      out = fds[0];
    }
  }
  ~Child() { kill(SIGKILL); }
  void kill(int sig) {
    if (pid > 0) {
      ::kill(pid, sig);
      ::waitpid(pid, nullptr, 0);
      pid = -1;
    }
    if (out >= 0) ::close(out);
    out = -1;
  }
  /// The first line it prints.
  std::string line() {
    std::string s;
    char ch;
    while (::read(out, &ch, 1) == 1 && ch != '\n') s += ch;
    return s;
  }
};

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

std::string relax(const std::string& path, const std::string& dir) {
  // Data ages relaxed for a loaded 2-core machine (as every integration test), own paths.
  std::ifstream in(path);
  std::string t((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto set = [&](const std::string& key, const std::string& v) {
    const auto at = t.find("\n" + key + " = ");
    if (at == std::string::npos) throw std::runtime_error("no key " + key);
    t.replace(at + 1, t.find('\n', at + 1) - at - 1, key + " = " + v);
  };
  set("sensor_max_age_ms", "250.0");
  set("robot_max_age_ms", "250.0");
  set("read_timeout_ms", "1000.0");
  set("model_dir", "\"" + dir + "/models\"");
  std::ofstream(path) << t;
  return path;
}

std::unique_ptr<ApiClient> connect_when_ready(const std::string& sock) {
  std::unique_ptr<ApiClient> c;
  const bool ok = wait_until(
      [&] {
        try {
          c = std::make_unique<ApiClient>(sock);
          return c->request({{"cmd", "status"}})["ok"].get<bool>();
        } catch (const std::exception&) {
          return false;
        }
      },
      60);
  if (!ok) throw std::runtime_error("robocutd did not come up on " + sock);
  return c;
}

}  // namespace

TEST(Restart, ADaemonKilledMidCutAndStartedAgainLeavesTheArmStillUntilCommanded) {
  const std::string dir = test::fresh_dir("restart");
  const std::string cfg = dir + "/live.toml";
  Child sim(
      {ROBOCUT_BIN_DIR "/robocut-sim", "--config", ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut.toml",
       "serve", "--food", "potato", "--rtde-port", "0", "--netft-port", "0", "--dashboard-port",
       "0", "--primary-port", "0", "--write-config", cfg},
      true, dir + "/sim.err");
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
