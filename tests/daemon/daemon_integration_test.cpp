// robocutd --sim driven through its command socket: the whole system (control thread, learner,
// recorder, RTDE and Net F/T over loopback against the in-process simulator). Assertions are on
// replies, events, states and logged forces; waits are on those, never on elapsed time.
#include <arpa/inet.h>
#include <grp.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <gmock/gmock.h>

#include <fstream>
#include <mutex>
#include <regex>
#include <sstream>
#include <thread>

#include "daemon_fixture.hpp"
#include "robocut/log/session_log.hpp"

using namespace robocut;
using test::ApiClient;
using test::json;
using test::SimDaemon;
using test::wait_until;

namespace {
std::uint64_t ticks(ApiClient& c) {
  return c.request({{"cmd", "status"}})["result"]["loop"]["ticks"].get<std::uint64_t>();
}
/// Wait until the control loop has run `n` more ticks (time passes in control periods).
void let_ticks_pass(ApiClient& c, std::uint64_t n) {
  const auto t0 = ticks(c);
  ASSERT_TRUE(wait_until([&] { return ticks(c) >= t0 + n; }, 60));
}
/// `reset` succeeds with a recovery step naming `step`, and leaves the daemon idle: the status.
json reset_recovers(ApiClient& c, const std::string& step) {
  const json r = c.request({{"cmd", "reset"}});
  EXPECT_TRUE(r["ok"]) << r.dump();
  EXPECT_THAT(r["result"]["steps"].dump(), ::testing::HasSubstr(step));
  const json s = c.request({{"cmd", "status"}})["result"];
  EXPECT_EQ(s["phase"], "idle");
  return s;
}
}  // namespace

TEST(Daemon, AFullSliceCompletesAndItsLogIsReadable) {
  SimDaemon d("slice");
  ApiClient c(d.socket());
  struct stat st {};
  ASSERT_EQ(::stat(d.socket().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0660U);
  EXPECT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
  std::vector<json> ev;
  const json r = c.request({{"cmd", "cut"}, {"slices", 1}, {"wait", true}, {"id", 42}}, &ev);
  ASSERT_TRUE(r["ok"]) << r.dump();
  EXPECT_EQ(r["id"], 42);
  ASSERT_EQ(r["result"]["slices"].size(), 1U);
  EXPECT_EQ(r["result"]["slices"][0]["outcome"], "cut");
  EXPECT_EQ(r["result"]["phase"], "done");
  bool saw_cutting = false, saw_progress = false;
  for (const auto& e : ev) {
    saw_cutting |= e["event"] == "phase" && e["phase"] == "cutting";
    saw_progress |= e["event"] == "progress";
  }
  EXPECT_TRUE(saw_cutting);
  EXPECT_TRUE(saw_progress);
  const std::string path = r["result"]["log"]["path"];
  log::SessionLogReader rd(path);
  EXPECT_EQ(rd.metadata().at("food"), "cucumber");
  EXPECT_EQ(rd.metadata().at("knife"), "fruit");
  EXPECT_THAT(rd.metadata().at("policy"), ::testing::HasSubstr("fixed"));
  log::LogRecord row;
  std::uint64_t rows = 0, cutting_rows = 0;
  double peak = 0;
  bool was_cutting = false;
  while (rd.next(row)) {
    ++rows;
    // The tick that ends a slice is logged in the phase it leads to (retract).
    if (row.phase == common::Phase::kCutting || was_cutting) peak = std::max(peak, -row.wrench[2]);
    if (row.phase == common::Phase::kCutting) ++cutting_rows;
    was_cutting = row.phase == common::Phase::kCutting;
  }
  EXPECT_EQ(rows, r["result"]["log"]["rows"].get<std::uint64_t>());
  EXPECT_GT(cutting_rows, 20U);
  EXPECT_NEAR(peak, r["result"]["slices"][0]["peak_fz_n"].get<double>(), 1.0);
  EXPECT_FALSE(rd.truncated_tail());
}

// Status gives latency figures only for ticks it measured: `latency_ticks` says how many. Before
// 2026-12-25 the figures were first published after 50 ticks and status read zeros until then,
// which robocutctl printed as "wake p50 0 us p99 0 us".
TEST(Daemon, StatusGivesLatencyFiguresOnlyForTheTicksItMeasured) {
  SimDaemon d("latency");
  ApiClient c(d.socket());
  json lp;
  ASSERT_TRUE(wait_until(
      [&] {
        lp = c.request({{"cmd", "status"}})["result"]["loop"];
        return lp["latency_ticks"].get<std::uint64_t>() > 0;
      },
      60));
  // A measured wake-up lands in a histogram bin whose upper edge is at least 1 us.
  EXPECT_GE(lp["wake_latency_us"]["p50"].get<double>(), 1.0) << lp.dump();
  EXPECT_GE(lp["wake_latency_us"]["p99"].get<double>(), lp["wake_latency_us"]["p50"].get<double>());
  EXPECT_GE(lp["tick_us"]["p50"].get<double>(), 1.0) << lp.dump();
}

TEST(Daemon, SensorStreamStoppedMidCutFaultsWithinTheAgeAndStopsTheKnife) {
  SimDaemon d("sensor", "potato");
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  ASSERT_TRUE(c.request({{"cmd", "cut"}, {"slices", 1}, {"wait", false}})["ok"]);
  for (;;) {
    const json e = sub.wait_event("phase");
    if (e["phase"] == "cutting") break;
  }
  let_ticks_pass(c, 50);  // half a second into the slice
  ASSERT_TRUE(c.request({{"cmd", "sim_fault"}, {"fault", "sensor_silent"}})["ok"]);
  const json f = sub.wait_event("fault");
  EXPECT_EQ(f["fault"], "sensor_stale");
  // The loop kept ticking: its longest gap is at least the mean interval, the 10 ms period.
  EXPECT_GE(f["longest_tick_gap_ms"].get<double>(), 9.0) << f.dump();
  const json s = c.request({{"cmd", "status"}})["result"];
  EXPECT_EQ(s["phase"], "fault");
  EXPECT_EQ(s["fault"], "sensor_stale");
  // The black box holds the seconds before the fault: no force beyond the limit, and the last
  // row is the fault with the sensor older than the configured age.
  const std::string box = f["blackbox"];
  log::SessionLogReader rd(box);
  log::LogRecord row, last;
  double peak = 0;
  int n = 0;
  while (rd.next(row)) {
    peak = std::max(peak, std::abs(row.wrench[2]));
    last = row;
    ++n;
  }
  EXPECT_GT(n, 50);
  EXPECT_LT(peak, 60.0);
  EXPECT_EQ(last.phase, common::Phase::kFault);
  EXPECT_EQ(last.fault, common::Fault::kSensorStale);
  EXPECT_EQ(last.cmd_vz_mps, 0.0);
  // The knife does not go further down after the fault.
  const double z_fault = s["tcp_m"][2];
  double z_min = z_fault;
  const auto t0 = ticks(c);
  while (ticks(c) < t0 + 100) {
    z_min = std::min(z_min, c.request({{"cmd", "status"}})["result"]["tcp_m"][2].get<double>());
  }
  EXPECT_GT(z_min, z_fault - 0.002);
  // Reset is refused while the sensor stays silent, accepted once it streams again.
  EXPECT_EQ(c.request({{"cmd", "reset"}})["error"]["code"], "refused");
  ASSERT_TRUE(c.request({{"cmd", "sim_fault"}, {"fault", "sensor_resume"}})["ok"]);
  ASSERT_TRUE(wait_until([&] { return c.request({{"cmd", "reset"}})["ok"].get<bool>(); }, 30));
  EXPECT_EQ(c.request({{"cmd", "status"}})["result"]["phase"], "idle");
}

TEST(Daemon, ALateralPushOnTheBladeLatchesForceLimitAndTheBlackBoxHoldsFy) {
  SimDaemon d("lateral", "potato");
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  ASSERT_TRUE(c.request({{"cmd", "cut"}, {"slices", 1}, {"wait", false}})["ok"]);
  for (;;) {
    const json e = sub.wait_event("phase");
    if (e["phase"] == "cutting") break;
  }
  let_ticks_pass(c, 30);
  ASSERT_TRUE(c.request({{"cmd", "sim_fault"}, {"fault", "lateral_push"}, {"force_n", 200}})["ok"]);
  const json f = sub.wait_event("fault");
  EXPECT_EQ(f["fault"], "force_limit");
  const json s = c.request({{"cmd", "status"}})["result"];
  EXPECT_EQ(s["fault"], "force_limit");
  EXPECT_GT(std::abs(s["wrench"]["fy_n"].get<double>()), 60.0) << s["wrench"].dump();
  // The black box: the sensor's Fy as it rose, and the fault on the first row beyond the limit.
  log::SessionLogReader rd(f["blackbox"].get<std::string>());
  log::LogRecord row;
  int beyond_before_fault = 0, fault_rows = 0;
  double fy_at_fault = 0;
  while (rd.next(row)) {
    if (row.fault == common::Fault::kForceLimit) {
      if (fault_rows++ == 0) fy_at_fault = row.wrench[1];
    } else if (std::abs(row.wrench[1]) > 60.0) {
      ++beyond_before_fault;
    }
  }
  EXPECT_EQ(beyond_before_fault, 0) << "every tick that measured |Fy| > 60 N latched";
  EXPECT_GE(fault_rows, 1);
  EXPECT_GT(std::abs(fy_at_fault), 60.0);
  // The push persists: reset is refused; released, reset recovers.
  EXPECT_EQ(c.request({{"cmd", "reset"}})["error"]["code"], "refused");
  ASSERT_TRUE(c.request({{"cmd", "sim_fault"}, {"fault", "lateral_release"}})["ok"]);
  ASSERT_TRUE(wait_until([&] { return c.request({{"cmd", "reset"}})["ok"].get<bool>(); }, 30));
  EXPECT_EQ(c.request({{"cmd", "status"}})["result"]["phase"], "idle");
}

TEST(Daemon, ARtdeConnectionDropIsASafeStopAndResetReconnects) {
  SimDaemon d("rtde");
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  ASSERT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
  ASSERT_TRUE(c.request({{"cmd", "sim_fault"}, {"fault", "rtde_drop"}})["ok"]);
  const json f = sub.wait_event("fault");
  EXPECT_THAT(f["fault"].get<std::string>(), ::testing::AnyOf("connection_lost", "robot_stale"));
  EXPECT_FALSE(c.request({{"cmd", "home"}})["ok"]);  // motion refused while faulted
  const json s = reset_recovers(c, "RTDE reconnect");
  EXPECT_TRUE(s["robot"]["connected"]);
  EXPECT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
}

TEST(Daemon, AProtectiveStopFaultsAndResetRecoversThroughTheDashboard) {
  SimDaemon d("pstop");
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  ASSERT_TRUE(c.request({{"cmd", "sim_fault"}, {"fault", "protective_stop"}})["ok"]);
  EXPECT_EQ(sub.wait_event("fault")["fault"], "protective_stop");
  // The group's ordinary reset does not unlock a protective stop: a person must have looked.
  const json refused = c.request({{"cmd", "reset"}});
  EXPECT_EQ(refused["error"]["code"], "refused");
  EXPECT_THAT(refused["error"]["message"].get<std::string>(),
              ::testing::HasSubstr("reset --protective-stop"));
  EXPECT_EQ(c.request({{"cmd", "status"}})["result"]["fault"], "protective_stop");
  // Root acknowledges (these tests run as root).
  const json r = c.request({{"cmd", "reset"}, {"protective_stop", true}});
  ASSERT_TRUE(r["ok"]) << r.dump();
  EXPECT_THAT(r["result"]["steps"].dump(), ::testing::HasSubstr("acknowledged by root"));
  EXPECT_THAT(r["result"]["steps"].dump(), ::testing::HasSubstr("5 s rule"));
  const json s = c.request({{"cmd", "status"}})["result"];
  EXPECT_EQ(s["phase"], "idle");
  EXPECT_EQ(s["robot"]["safety_mode"], 1);
  EXPECT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
}

TEST(Daemon, MalformedOversizedAndUnknownRequestsGetErrorsAndTheConnectionStaysUsable) {
  SimDaemon d("abuse");
  ApiClient c(d.socket());
  EXPECT_EQ(c.request({{"cmd", "status"}})["ok"], true);
  c.send_raw("{this is not json\n");
  EXPECT_EQ(c.read()["error"]["code"], "parse_error");
  c.send_raw(std::string(200 * 1024, 'x') + "\n");
  EXPECT_EQ(c.read()["error"]["code"], "line_too_long");
  EXPECT_EQ(c.request({{"cmd", "fly"}})["error"]["code"], "bad_request");
  EXPECT_EQ(c.request({{"cmd", "cut"}, {"fz_n", -31}})["error"]["code"], "out_of_range");
  c.send_raw("\n\r\n");  // empty lines are ignored
  // A motion while another one runs is refused as busy.
  ASSERT_TRUE(c.request({{"cmd", "cut"}, {"slices", 1}, {"wait", false}})["ok"]);
  EXPECT_EQ(c.request({{"cmd", "home"}})["error"]["code"], "busy");
  ASSERT_TRUE(c.request({{"cmd", "stop"}})["ok"]);
  const json s = c.request({{"cmd", "status"}})["result"];
  EXPECT_GE(s["request_errors"].get<int>(), 5);
  EXPECT_EQ(c.request({{"cmd", "version"}})["ok"], true);
}

TEST(Daemon, MotionNeedsRootOrTheGroupReadOnlyIsOpen) {
  // nobody (65534) connects through a socket opened to everyone for this test: status works,
  // motion is refused by SO_PEERCRED. With the shipped mode 0660 nobody cannot connect at all.
  SimDaemon d("perm", "cucumber", "nogroup-robocut-test");
  ASSERT_EQ(::chmod(d.socket().c_str(), 0666), 0);
  const std::string sock = d.socket();
  auto as_nobody = [&](bool expect_connect) -> int {
    const pid_t pid = ::fork();
    if (pid == 0) {
      // Child: only async-signal-safe calls (the parent has threads).
      if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(10);
      const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
      sockaddr_un a{};
      a.sun_family = AF_UNIX;
      std::strncpy(a.sun_path, sock.c_str(), sizeof a.sun_path - 1);
      if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)  // NOLINT
        ::_exit(expect_connect ? 11 : 0);
      if (!expect_connect) ::_exit(12);
      char buf[16384];
      auto ask = [&](const char* req) -> bool {
        if (::write(fd, req, std::strlen(req)) < 0) return false;
        std::size_t got = 0;
        while (got == 0 || buf[got - 1] != '\n') {
          const ssize_t n = ::read(fd, buf + got, sizeof buf - 1 - got);
          if (n <= 0) return false;
          got += static_cast<std::size_t>(n);
        }
        buf[got] = 0;
        return true;
      };
      if (!ask("{\"cmd\":\"status\"}\n") || std::strstr(buf, "\"ok\":true") == nullptr) ::_exit(13);
      if (!ask("{\"cmd\":\"home\"}\n") || std::strstr(buf, "permission_denied") == nullptr)
        ::_exit(14);
      ::_exit(0);
    }
    int st = 0;
    ::waitpid(pid, &st, 0);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  };
  EXPECT_EQ(as_nobody(true), 0);
  ASSERT_EQ(::chmod(d.socket().c_str(), 0660), 0);
  EXPECT_EQ(as_nobody(false), 0);
  // Root may move.
  ApiClient c(d.socket());
  const json r = c.request({{"cmd", "home"}, {"wait", true}});
  EXPECT_TRUE(r["ok"]) << r.dump();
}

TEST(Daemon, FiftyClientsAtOnceAreAllAnswered) {
  SimDaemon d("fifty");
  std::vector<std::unique_ptr<ApiClient>> cs;
  for (int i = 0; i < 50; ++i) cs.push_back(std::make_unique<ApiClient>(d.socket()));
  for (int i = 0; i < 50; ++i)
    cs[static_cast<std::size_t>(i)]->send({{"cmd", "status"}, {"id", i}});
  int ok = 0;
  std::size_t max_clients = 0;
  for (int i = 0; i < 50; ++i) {
    const json r = cs[static_cast<std::size_t>(i)]->read();
    ok += r["ok"].get<bool>() && r["id"] == i ? 1 : 0;
    max_clients = std::max(max_clients, r["result"]["clients"].get<std::size_t>());
  }
  EXPECT_EQ(ok, 50);
  EXPECT_EQ(max_clients, 50U);
  // One of them holds motion while the others keep reading status.
  ASSERT_TRUE(cs[0]->request({{"cmd", "cut"}, {"slices", 1}, {"wait", false}})["ok"]);
  for (int i = 1; i < 50; ++i) {
    const json r = cs[static_cast<std::size_t>(i)]->request({{"cmd", "status"}});
    EXPECT_TRUE(r["ok"]);
  }
  EXPECT_EQ(cs[7]->request({{"cmd", "home"}})["error"]["code"], "busy");
}

TEST(Daemon, KillMinus9LeavesTheSessionLogReadableUpToItsLastFlush) {
  const std::string dir = test::fresh_dir("kill9");
  const std::string sock = dir + "/robocutd.sock";
  const std::string cfg = test::write_test_config(dir);
  const std::string logs = dir + "/logs";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl(ROBOCUT_BIN_DIR "/robocutd", "robocutd", "--sim", "--food", "potato", "--config",
            cfg.c_str(), "--foods", ROBOCUT_SOURCE_DIR "/firmware_cfg/foods.toml", "--knives",
            ROBOCUT_SOURCE_DIR "/firmware_cfg/knives.toml", "--socket", sock.c_str(), "--log-dir",
            logs.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // However the test ends, the child does not outlive it (it would hold ctest's output open).
  struct Reap {
    pid_t pid;
    ~Reap() {
      if (pid > 0) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, nullptr, 0);
      }
    }
  } reap{pid};
  std::unique_ptr<ApiClient> c;
  ASSERT_TRUE(wait_until(
      [&] {
        try {
          c = std::make_unique<ApiClient>(sock);
          return true;
        } catch (const std::exception&) {
          return false;
        }
      },
      60));
  ASSERT_TRUE(c->request({{"cmd", "cut"}, {"slices", 3}, {"wait", false}})["ok"]);
  // The recorder flushes every second: wait until two seconds of rows are on disk.
  std::string path;
  auto data_lines = [&] {
    for (const auto& e : std::filesystem::directory_iterator(dir + "/logs")) path = e.path();
    std::ifstream in(path);
    std::string l;
    int n = 0;
    while (std::getline(in, l))
      if (!l.empty() && l[0] != '#' && l[0] != 't') ++n;
    return n;
  };
  ASSERT_TRUE(wait_until([&] { return !path.empty() || data_lines() >= 0; }, 10));
  ASSERT_TRUE(wait_until([&] { return data_lines() >= 200; }, 60));
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int st = 0;
  ::waitpid(pid, &st, 0);
  reap.pid = -1;
  EXPECT_TRUE(WIFSIGNALED(st));
  log::SessionLogReader rd(path);
  log::LogRecord row;
  int rows = 0;
  double last_t = -1;
  while (rd.next(row)) {
    EXPECT_GT(row.t_s, last_t);
    last_t = row.t_s;
    ++rows;
  }
  EXPECT_GE(rows, 200);
  EXPECT_EQ(rd.metadata().at("food"), "potato");
  ::unlink(sock.c_str());
}

TEST(Daemon, SelectKnifeRunsTwoTrialCutsClassifiesSwitchesAndAppendsTheDataset) {
  SimDaemon d("select", "potato");
  ApiClient c(d.socket());
  ASSERT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
  std::vector<json> ev;
  const json r = c.request({{"cmd", "select_knife"},
                            {"wait", true},
                            {"dataset", "lab.csv"},
                            {"food", "potato"},
                            {"label", "serrated"}},
                           &ev);
  ASSERT_TRUE(r["ok"]) << r.dump();
  const json& res = r["result"];
  EXPECT_EQ(res["knife"], "serrated");
  EXPECT_TRUE(res["switched"]);
  EXPECT_GT(res["decision"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(res["margin"].get<double>(), std::abs(res["decision"].get<double>()));
  ASSERT_EQ(res["features"].size(), 4U);
  ASSERT_EQ(res["trials"].size(), 2U);
  EXPECT_EQ(res["trials"][0]["samples"], 200);
  // Mean Fz of each trial near its target force (-5 N, -10 N).
  EXPECT_NEAR(res["features"][1].get<double>(), -5.0, 1.5);
  EXPECT_NEAR(res["features"][3].get<double>(), -10.0, 2.5);
  int trials = 0;
  for (const auto& e : ev) trials += e["event"] == "trial" ? 1 : 0;
  EXPECT_EQ(trials, 2);
  const json s = c.request({{"cmd", "status"}})["result"];
  EXPECT_EQ(s["knife"], "serrated");
  // The dataset: two rows (one per trial cut), the operator's label, rep 0; a second run is rep 1.
  const std::string ds = res["dataset"];
  std::ifstream in(ds);
  std::string header, a, b;
  std::getline(in, header);
  std::getline(in, a);
  std::getline(in, b);
  EXPECT_EQ(header, "food,label,rep,seed,fz_n,vs_cm_s,fx_mean_n,fz_mean_n,descent_mm");
  EXPECT_EQ(a.rfind("potato,serrated,0,", 0), 0U) << a;
  EXPECT_EQ(b.rfind("potato,serrated,0,", 0), 0U) << b;
  // The knife's descent over each trial is recorded beside the paper's two features.
  for (const std::string* row : {&a, &b}) {
    const std::string last = row->substr(row->rfind(',') + 1);
    EXPECT_FALSE(last.empty()) << *row;
    EXPECT_TRUE(std::isfinite(std::stod(last))) << *row;
  }
  // The serrated knife is down now: the trial cuts turn the fruit knife down first.
  const json r2 = c.request({{"cmd", "select_knife"},
                             {"wait", true},
                             {"dataset", "lab.csv"},
                             {"food", "potato"},
                             {"label", "serrated"}});
  ASSERT_TRUE(r2["ok"]) << r2.dump();
  EXPECT_TRUE(r2["result"]["fruit_knife_turned_down_for_trials"]);
  EXPECT_EQ(r2["result"]["dataset_rep"], 1);
  EXPECT_EQ(c.request({{"cmd", "select_knife"}, {"dataset", "x.csv"}})["error"]["code"],
            "bad_request");
}

TEST(Daemon, RecordingWithLessFreeDiskThanTheFloorIsRefusedBeforeAnythingMoves) {
  // A floor above any disk's free space stands in for a full disk (issue 16, item 8: a recorded
  // cut and record_start were accepted with 0 bytes free and hit ENOSPC only later).
  SimDaemon d("nofree", "cucumber", "", "", "", {{"log_min_free_mb", "1e9"}});
  ApiClient c(d.socket());
  const json r = c.request({{"cmd", "cut"}, {"slices", 1}, {"wait", true}});
  ASSERT_FALSE(r["ok"]) << r.dump();
  EXPECT_EQ(r["error"]["code"], "io_error");
  const std::string msg = r["error"]["message"].get<std::string>();
  EXPECT_THAT(msg, ::testing::HasSubstr("paths.log_min_free_mb"));
  EXPECT_THAT(msg, ::testing::HasSubstr(d.log_dir()));
  const json rs = c.request({{"cmd", "record_start"}});
  EXPECT_EQ(rs["error"]["code"], "io_error") << rs.dump();
  EXPECT_EQ(c.request({{"cmd", "status"}})["result"]["phase"], "idle");
  EXPECT_TRUE(std::filesystem::is_empty(d.log_dir()));
  // Without recording the cut is allowed.
  const json ok = c.request({{"cmd", "cut"}, {"slices", 1}, {"wait", true}, {"record", false}});
  EXPECT_TRUE(ok["ok"]) << ok.dump();
}

namespace {

/// A 64 kB tmpfs, filled to the last byte: a disk that accepts a new file and fails its writes
/// with ENOSPC, as a full robot-PC disk does. Needs root (mount(2)); the tests run as root in CI.
class FullDisk {
 public:
  explicit FullDisk(const std::string& name) : dir_(test::fresh_dir(name) + "/full") {
    std::filesystem::create_directories(dir_);
    mounted_ = ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, "size=64k") == 0;
    if (!mounted_) return;
    std::ofstream fill(dir_ + "/filler");
    const std::string block(4096, 'f');
    for (int i = 0; i < 64 && fill.good(); ++i) fill << block << std::flush;
  }
  ~FullDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  FullDisk(const FullDisk&) = delete;
  FullDisk& operator=(const FullDisk&) = delete;
  [[nodiscard]] bool mounted() const { return mounted_; }
  [[nodiscard]] const std::string& dir() const { return dir_; }
  [[nodiscard]] std::vector<std::string> files() const {
    std::vector<std::string> out;
    for (const auto& e : std::filesystem::directory_iterator(dir_))
      out.push_back(e.path().filename().string());
    return out;
  }

 private:
  std::string dir_;
  bool mounted_ = false;
};

}  // namespace

TEST(Daemon, OnAFullDiskAFailedRecordingLeavesNoEmptyFileAndTheUnwrittenBlackBoxIsInStatus) {
  // Issue 16, item 8: with the free-space floor off, a recording on a full disk used to leave a
  // 0-byte CSV behind, and a black box that could not be written showed as "blackbox": "".
  FullDisk disk("fulldisk-mnt");
  if (!disk.mounted()) GTEST_SKIP() << "mounting a tmpfs needs root: " << std::strerror(errno);
  ASSERT_EQ(disk.files(), std::vector<std::string>{"filler"});
  SimDaemon d("fulldisk", "cucumber", "", "", "", {{"log_min_free_mb", "0"}},
              [&](daemon::DaemonOptions& o) { o.log_dir = disk.dir(); });
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  const json r = c.request({{"cmd", "record_start"}, {"path", "manual.csv"}});
  ASSERT_TRUE(r["ok"]) << r.dump();  // creating a file needs no data block
  const json stopped = sub.wait_event("recording_stopped");
  EXPECT_EQ(stopped["reason"], "write failed");
  EXPECT_THAT(stopped["log"]["error"].get<std::string>(), ::testing::HasSubstr("ENOSPC"));
  EXPECT_EQ(stopped["log"]["deleted"], true) << stopped.dump();
  EXPECT_EQ(c.request({{"cmd", "status"}})["result"]["recording"], nullptr);
  EXPECT_EQ(disk.files(), std::vector<std::string>{"filler"});
  // A fault now: its black box cannot be written. The event and status say why, and no empty
  // file is left.
  ASSERT_TRUE(c.request({{"cmd", "sim_fault"}, {"fault", "sensor_silent"}})["ok"]);
  const json f = sub.wait_event("fault");
  EXPECT_EQ(f["fault"], "sensor_stale");
  // The loop kept ticking: its longest gap is at least the mean interval, the 10 ms period.
  EXPECT_GE(f["longest_tick_gap_ms"].get<double>(), 9.0) << f.dump();
  EXPECT_EQ(f["blackbox"], nullptr) << f.dump();
  ASSERT_TRUE(f["blackbox_error"].is_string()) << f.dump();
  EXPECT_THAT(f["blackbox_error"].get<std::string>(), ::testing::HasSubstr("ENOSPC"));
  const json s = c.request({{"cmd", "status"}})["result"];
  EXPECT_EQ(s["blackbox"], nullptr);
  EXPECT_EQ(s["blackbox_error"], f["blackbox_error"]);
  EXPECT_EQ(disk.files(), std::vector<std::string>{"filler"});
}

TEST(Daemon, RecordingBeyondTheLogCapIsRefusedWithAnErrorNamingTheCap) {
  SimDaemon d("cap", "cucumber", "", "1.0", "false");
  {
    std::ofstream big(d.log_dir() + "/old-session.csv");
    big << std::string(1'100'000, 'x');
  }
  ApiClient c(d.socket());
  const json r = c.request({{"cmd", "cut"}, {"slices", 1}, {"wait", true}});
  ASSERT_FALSE(r["ok"]);
  EXPECT_EQ(r["error"]["code"], "io_error");
  EXPECT_THAT(r["error"]["message"].get<std::string>(), ::testing::HasSubstr("log_cap_mb"));
  EXPECT_EQ(c.request({{"cmd", "record_start"}})["error"]["code"], "io_error");
  // Nothing moved, nothing was written; without recording the cut is allowed.
  EXPECT_EQ(c.request({{"cmd", "status"}})["result"]["phase"], "idle");
  const json ok = c.request({{"cmd", "cut"}, {"slices", 1}, {"wait", true}, {"record", false}});
  EXPECT_TRUE(ok["ok"]) << ok.dump();
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(d.log_dir())) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);
}

TEST(Daemon, AtTheLogCapTheOldestSessionLogsRotateOutAndBlackBoxesStay) {
  SimDaemon d("rotate", "cucumber", "", "1.0", "true");
  namespace fs = std::filesystem;
  const auto put = [&](const std::string& name, std::size_t bytes, int age_s) {
    const std::string path = d.log_dir() + "/" + name;
    std::ofstream(path) << std::string(bytes, 'x');
    fs::last_write_time(path, fs::file_time_type::clock::now() - std::chrono::seconds(age_s));
  };
  put("oldest-session.csv", 400'000, 300);
  put("blackbox-old-force_limit.csv", 300'000, 400);  // older still, but fault evidence
  put("middle-session.csv", 600'000, 200);
  put("newest-session.csv", 50'000, 100);
  put("notes.txt", 500'000, 500);  // not a log: neither counted nor touched
  ApiClient c(d.socket());
  ASSERT_TRUE(c.request({{"cmd", "subscribe"}})["ok"]);
  std::vector<json> ev;
  const json r = c.request({{"cmd", "cut"}, {"slices", 1}, {"wait", true}}, &ev);
  ASSERT_TRUE(r["ok"]) << r.dump();
  // 1.35 MB of logs against a 1.0 MB cap: down to 0.9 MB by deleting the two oldest session
  // logs (the black box is skipped), which leaves 0.35 MB plus the new session.
  EXPECT_FALSE(fs::exists(d.log_dir() + "/oldest-session.csv"));
  EXPECT_FALSE(fs::exists(d.log_dir() + "/middle-session.csv"));
  EXPECT_TRUE(fs::exists(d.log_dir() + "/newest-session.csv"));
  EXPECT_TRUE(fs::exists(d.log_dir() + "/blackbox-old-force_limit.csv"));
  EXPECT_TRUE(fs::exists(d.log_dir() + "/notes.txt"));
  std::vector<std::string> deleted;
  for (const auto& e : ev)
    if (e.value("event", "") == "logs_rotated")
      for (const auto& n : e["deleted"]) deleted.push_back(n);
  EXPECT_EQ(deleted, (std::vector<std::string>{"oldest-session.csv", "middle-session.csv"}));
  ASSERT_TRUE(r["result"].contains("log")) << r.dump();
  EXPECT_TRUE(fs::exists(r["result"]["log"]["path"].get<std::string>()));
}

namespace {
/// A stand-in for systemd's notification socket: NOTIFY_SOCKET and WATCHDOG_USEC point the
/// in-process daemon at it; datagrams are collected by drain().
struct NotifySocket {
  int fd = -1;
  std::vector<std::string> msgs;
  explicit NotifySocket(const std::string& name) {
    const std::string dir = test::fresh_dir(name);
    const std::string path = dir + "/notify.sock";
    fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0)  // NOLINT
      throw std::runtime_error("bind " + path);
    ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
    ::setenv("WATCHDOG_USEC", "300000", 1);
    ::unsetenv("WATCHDOG_PID");
  }
  ~NotifySocket() {
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
    ::close(fd);
  }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;
  void drain() {
    char b[1024];
    for (;;) {
      const ssize_t n = ::recv(fd, b, sizeof b, MSG_DONTWAIT);
      if (n <= 0) return;
      msgs.emplace_back(b, static_cast<std::size_t>(n));
    }
  }
  int count(const std::string& what) const {
    int n = 0;
    for (const auto& m : msgs) n += m.find(what) != std::string::npos ? 1 : 0;
    return n;
  }
};
}  // namespace

TEST(Daemon, TellsSystemdReadyAndFeedsTheWatchdogWhileTheLoopRuns) {
  NotifySocket ns("notify");
  {
    SimDaemon d("notify-d");
    ASSERT_TRUE(wait_until(
        [&] {
          ns.drain();
          return ns.count("WATCHDOG=1") >= 3;
        },
        60));
    EXPECT_EQ(ns.count("READY=1"), 1);
  }
  ns.drain();
  EXPECT_EQ(ns.count("STOPPING=1"), 1);
}

TEST(Daemon, AStalledControlLoopStopsFeedingTheWatchdogAndFeedsResumeAfterIt) {
  NotifySocket ns("stall");
  SimDaemon d("stall-d");
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  const auto watchdog = [&] { return c.request({{"cmd", "status"}})["result"]["watchdog"]; };
  ASSERT_TRUE(wait_until([&] { return watchdog()["feeds"].get<int>() >= 2; }, 60));
  ASSERT_TRUE(c.request({{"cmd", "sim_fault"}, {"fault", "control_stall"}})["ok"]);
  // Three withheld feeds: the heartbeat stood still for at least two watchdog thirds.
  ASSERT_TRUE(wait_until([&] { return watchdog()["withheld"].get<int>() >= 3; }, 60));
  const json w1 = watchdog();
  const auto ticks1 =
      c.request({{"cmd", "status"}})["result"]["loop"]["ticks"].get<std::uint64_t>();
  ns.drain();
  const int sent1 = ns.count("WATCHDOG=1");
  EXPECT_EQ(sent1, w1["feeds"].get<int>());  // every feed is one datagram
  // Three more withheld periods: not one more datagram, not one more tick.
  const int withheld1 = w1["withheld"].get<int>();
  ASSERT_TRUE(wait_until([&] { return watchdog()["withheld"].get<int>() >= withheld1 + 3; }, 60));
  ns.drain();
  EXPECT_EQ(ns.count("WATCHDOG=1"), sent1);
  EXPECT_EQ(watchdog()["feeds"], w1["feeds"]);
  EXPECT_EQ(c.request({{"cmd", "status"}})["result"]["loop"]["ticks"].get<std::uint64_t>(), ticks1);
  // Resumed: the loop ticks again and the watchdog is fed again. Meanwhile the robot program's
  // own input watchdog (its period, action "stop") ended the program: program_not_running, and
  // reset sends the program again.
  ASSERT_TRUE(c.request({{"cmd", "sim_fault"}, {"fault", "control_resume"}})["ok"]);
  ASSERT_TRUE(wait_until([&] { return watchdog()["feeds"] > w1["feeds"]; }, 60));
  const json s = c.request({{"cmd", "status"}})["result"];
  EXPECT_GT(s["loop"]["ticks"].get<std::uint64_t>(), ticks1);
  EXPECT_EQ(s["fault"], "program_not_running");
  EXPECT_FALSE(s["robot"]["program_running"]);
  // The fault's black box shows why: no control tick, so no command, for longer than the
  // program's watchdog period (the sim counts that period in its own 2 ms cycles, which never
  // run faster than real time).
  const json f = sub.wait_event("fault");
  EXPECT_EQ(f["fault"], "program_not_running");
  EXPECT_GE(f["longest_tick_gap_ms"].get<double>(), 1000.0 / std::stod(test::test_watchdog_hz()))
      << f.dump();
  EXPECT_TRUE(reset_recovers(c, "control program sent again")["robot"]["program_running"]);
}

namespace {
/// Run robocutctl against `sock`; its exit code and standard output.
std::pair<int, std::string> ctl(const std::string& sock, const std::string& args) {
  const std::string cmd =
      std::string(ROBOCUT_BIN_DIR "/robocutctl --socket ") + sock + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  std::string out;
  char b[4096];
  std::size_t n;
  while ((n = std::fread(b, 1, sizeof b, p)) > 0) out.append(b, n);
  const int st = ::pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}
}  // namespace

TEST(Robocutctl, ExitCodesAndOutputThatScriptsCanUse) {
  SimDaemon d("ctl");
  const std::string s = d.socket();
  auto [rc, out] = ctl(s, "--json status");
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(json::parse(out)["result"]["phase"], "idle");
  std::tie(rc, out) = ctl(s, "home");
  EXPECT_EQ(rc, 0) << out;
  std::tie(rc, out) = ctl(s, "cut --slices 1");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_THAT(out, ::testing::HasSubstr("| 1 | cut |"));
  std::tie(rc, out) = ctl(s, "cut --fz -40");
  EXPECT_EQ(rc, 1);
  EXPECT_THAT(out, ::testing::HasSubstr("allowed [-30, 0] N"));
  std::tie(rc, out) = ctl(s, "reset");  // nothing latched
  EXPECT_EQ(rc, 1);
  std::tie(rc, out) = ctl(s, "cut --slices 1 --no-wait");
  EXPECT_EQ(rc, 0) << out;
  std::tie(rc, out) = ctl(s, "home");
  EXPECT_EQ(rc, 5) << out;  // busy
  std::tie(rc, out) = ctl(s, "stop");
  EXPECT_EQ(rc, 0) << out;
  std::tie(rc, out) = ctl(s, "frobnicate");
  EXPECT_EQ(rc, 64);
  // The socket from a configuration file (paths.socket).
  const std::string cfgp = d.dir() + "/ctl.toml";
  std::ofstream(cfgp) << "[paths]\nsocket = \"" << s << "\"\n";
  const std::string cmd =
      std::string(ROBOCUT_BIN_DIR "/robocutctl --config ") + cfgp + " status > /dev/null 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  std::tie(rc, out) = ctl(d.dir() + "/no-such.sock", "status");
  EXPECT_EQ(rc, 2);
  EXPECT_THAT(out, ::testing::HasSubstr("is robocutd running?"));
}

// watch: the events as text lines (local time, job, what happened) by default, as the daemon's
// JSON lines with --json; both end when the daemon goes away (exit 2).
TEST(Robocutctl, WatchPrintsEventsAsTextAndWithJsonAsJsonLines) {
  SimDaemon d("ctl_watch");
  const std::string s = d.socket();
  struct Watcher {
    FILE* p = nullptr;
    std::thread reader;
    std::mutex m;
    std::string out;
    int rc = -1;
    void start(const std::string& sock, const std::string& args) {
      const std::string cmd =
          std::string(ROBOCUT_BIN_DIR "/robocutctl --socket ") + sock + " " + args + " 2>&1";
      p = ::popen(cmd.c_str(), "r");
      reader = std::thread([this] {
        char b[4096];
        ssize_t n;  // read(2), not fread: an event must not wait for 4 kB to follow it
        while ((n = ::read(::fileno(p), b, sizeof b)) > 0 || (n < 0 && errno == EINTR)) {
          const std::lock_guard<std::mutex> l(m);
          if (n > 0) out.append(b, static_cast<std::size_t>(n));
        }
        const int st = ::pclose(p);
        rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
      });
    }
    bool has(const std::string& what) {
      const std::lock_guard<std::mutex> l(m);
      return out.find(what) != std::string::npos;
    }
  };
  Watcher text, js;
  text.start(s, "watch");
  js.start(s, "--json watch");
  // Until both have subscribed, a home's events reach neither or one: send homes until both
  // have seen one (the arm is already home after the first: each is a short job).
  bool seen = false;
  for (int i = 0; i < 200 && !seen; ++i) {
    ASSERT_EQ(ctl(s, "home").first, 0);
    seen = wait_until([&] { return text.has("phase idle") && js.has("\"phase\":\"idle\""); }, 2);
  }
  ASSERT_TRUE(seen) << text.out << js.out;
  EXPECT_EQ(d.stop(), 0);
  text.reader.join();
  js.reader.join();
  EXPECT_EQ(text.rc, 2) << text.out;  // the daemon closed the connection
  EXPECT_EQ(js.rc, 2) << js.out;
  const std::regex line(R"(\d\d:\d\d:\d\d\.\d\d\d  job \d+  (phase (home|idle)|done))");
  int events = 0;
  std::istringstream ts(text.out);
  for (std::string l; std::getline(ts, l);) {
    if (l.rfind("robocutctl:", 0) == 0) continue;  // the closing message
    EXPECT_TRUE(std::regex_match(l, line)) << l;
    ++events;
  }
  EXPECT_GE(events, 3);
  int objects = 0;
  std::istringstream jss(js.out);
  for (std::string l; std::getline(jss, l);) {
    if (l.rfind("robocutctl:", 0) == 0) continue;
    const json e = json::parse(l);
    EXPECT_TRUE(e.contains("event")) << l;
    ++objects;
  }
  EXPECT_GE(objects, 3);
}

// The global options work after the subcommand too (as in systemctl): --json and --config
// against the running daemon here; every subcommand and --socket in
// tests/apps/check_ctl_options.sh.
TEST(Robocutctl, GlobalOptionsWorkBeforeAndAfterTheSubcommand) {
  SimDaemon d("ctl_opts");
  const std::string s = d.socket();
  for (const std::string args :
       {"--json status", "status --json", "--json version", "version --json"}) {
    auto [rc, out] = ctl(s, args);
    EXPECT_EQ(rc, 0) << args << ": " << out;
    const json j = json::parse(out);  // JSON in both positions
    EXPECT_TRUE(j["ok"].get<bool>()) << args;
  }
  const std::string cfgp = d.dir() + "/ctl.toml";
  std::ofstream(cfgp) << "[paths]\nsocket = \"" << s << "\"\n";
  for (const std::string& args :
       {"--config " + cfgp + " --json status", "status --json --config " + cfgp}) {
    const std::string cmd = std::string(ROBOCUT_BIN_DIR "/robocutctl ") + args + " 2>&1";
    FILE* p = ::popen(cmd.c_str(), "r");
    std::string out;
    char b[4096];
    std::size_t n;
    while ((n = std::fread(b, 1, sizeof b, p)) > 0) out.append(b, n);
    EXPECT_EQ(::pclose(p), 0) << args << ": " << out;
    EXPECT_EQ(json::parse(out)["result"]["phase"], "idle") << args;
  }
}

// [telemetry]: the status snapshot as one JSON object per UDP datagram, to a kernel-assigned
// loopback port here; counted in status.
TEST(Daemon, TelemetryStreamsTheStatusAsJsonDatagramsThatDecode) {
  const int rx = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(rx, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(rx, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  ASSERT_EQ(::getsockname(rx, reinterpret_cast<sockaddr*>(&a), &len), 0);
  const int port = ntohs(a.sin_port);
  SimDaemon d("telemetry", "cucumber", "", "", "",
              {{"enabled", "true"}, {"udp_port", std::to_string(port)}});
  std::vector<json> got;
  while (got.size() < 20) {
    pollfd p{rx, POLLIN, 0};
    ASSERT_GT(::poll(&p, 1, 10000), 0) << "no telemetry datagram within 10 s";
    char b[4096];
    const ssize_t n = ::recv(rx, b, sizeof b, 0);
    ASSERT_GT(n, 0);
    got.push_back(json::parse(std::string(b, static_cast<std::size_t>(n))));  // one object each
  }
  ::close(rx);
  for (std::size_t i = 0; i < got.size(); ++i) {
    const json& j = got[i];
    for (const char* k : {"timestamp", "t_s", "seq", "tick", "phase", "fz_n", "fx_n", "tcp_z_m",
                          "target_fz_n", "target_vs_cm_s", "sensor_age_ms"})
      ASSERT_TRUE(j.contains(k)) << k << " in " << j.dump();
    EXPECT_EQ(j["phase"], "idle");
    if (i > 0) {
      EXPECT_GT(j["seq"].get<std::uint64_t>(), got[i - 1]["seq"].get<std::uint64_t>());
      EXPECT_GE(j["tick"].get<std::uint64_t>(), got[i - 1]["tick"].get<std::uint64_t>());
      EXPECT_GE(j["t_s"].get<double>(), got[i - 1]["t_s"].get<double>());
    }
  }
  EXPECT_GT(got.back()["tick"].get<std::uint64_t>(), got.front()["tick"].get<std::uint64_t>());
  ApiClient c(d.socket());
  // The count follows each send: the 20th datagram can be here before it is counted.
  json t;
  ASSERT_TRUE(wait_until([&] {
    t = c.request({{"cmd", "status"}})["result"]["telemetry"];
    return t["sent"].get<std::uint64_t>() >= 20U;
  })) << t.dump();
  EXPECT_TRUE(t["enabled"].get<bool>());
  EXPECT_EQ(t["target"], "127.0.0.1:" + std::to_string(port));
}

TEST(Daemon, TheControlTickPhaseLocksToTheSensorStreamUnlessTurnedOff) {
  // Issue 16, item 11: the tick wakes threads.sensor_phase_us after an F/T sample instead of
  // wherever its free-running timer falls in the sample period.
  {
    SimDaemon d("phase", "cucumber");
    ApiClient c(d.socket());
    ASSERT_TRUE(wait_until(
        [&] {
          return c.request({{"cmd", "status"}})["result"]["loop"]["sensor_phase"]["locked"] == true;
        },
        60))
        << c.request({{"cmd", "status"}})["result"]["loop"].dump();
    const json ph = c.request({{"cmd", "status"}})["result"]["loop"]["sensor_phase"];
    EXPECT_EQ(ph["lock"], true);
    EXPECT_EQ(ph["offset_us"], 100);
    EXPECT_LT(std::abs(ph["error_us"].get<double>()), 500.0);  // within half a sample period
  }
  {
    SimDaemon d("phasefree", "cucumber", "", "", "", {{"sensor_phase_us", "-1"}});
    ApiClient c(d.socket());
    let_ticks_pass(c, 100);
    const json ph = c.request({{"cmd", "status"}})["result"]["loop"]["sensor_phase"];
    EXPECT_EQ(ph["lock"], false) << ph.dump();
    EXPECT_EQ(ph["locked"], false);
    EXPECT_EQ(ph["offset_us"], nullptr);
    EXPECT_EQ(ph["adjustments"], 0);
  }
}
