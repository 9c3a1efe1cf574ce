// The robot side through robocutd --sim: each safety state is its own fault with its own
// recovery rule, a protective stop is unlocked only with a person's acknowledgement, a program
// the controller refuses stops start-up with the controller's text.
#include <fcntl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gmock/gmock.h>

#include <algorithm>
#include <cstring>
#include <fstream>

#include "daemon_fixture.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"

using namespace robocut;
using test::ApiClient;
using test::json;
using test::SimDaemon;
using ::testing::HasSubstr;

namespace {
json status(ApiClient& c) { return c.request({{"cmd", "status"}})["result"]; }
void inject(ApiClient& c, const std::string& f) {
  const json r = c.request({{"cmd", "sim_fault"}, {"fault", f}});
  ASSERT_TRUE(r["ok"]) << r.dump();
}
std::string refusal(ApiClient& c) {
  const json r = c.request({{"cmd", "reset"}});
  EXPECT_EQ(r["error"]["code"], "refused") << r.dump();
  return r["error"]["message"].get<std::string>();
}
}  // namespace

TEST(RobotSide, EachSafetyStateIsItsOwnFaultAndIsClearedOnlyByItsOwnRule) {
  SimDaemon d("safety", "cucumber");
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  struct Case {
    const char* inject;
    const char* fault;
    const char* refused_says;
    std::vector<const char*> at_the_cell;  // what a person does before the reset passes
    bool program_resent;
  };
  for (const auto& k :
       {Case{"safeguard_stop", "safeguard_stop", "safeguard", {"safeguard_reset"}, true},
        Case{"reduced_mode", "reduced_mode", "reduced mode", {"reduced_mode_end"}, false},
        Case{"emergency_stop",
             "emergency_stop",
             "emergency stop",
             {"emergency_release", "power_on"},
             true}}) {
    inject(c, k.inject);
    EXPECT_EQ(sub.wait_event("fault")["fault"], k.fault) << k.inject;
    EXPECT_EQ(status(c)["fault"], k.fault);
    EXPECT_THAT(refusal(c), HasSubstr(k.refused_says)) << k.inject;
    for (std::size_t i = 0; i < k.at_the_cell.size(); ++i) {
      inject(c, k.at_the_cell[i]);
      if (i + 1 < k.at_the_cell.size()) {
        // Released but not yet powered: still refused, naming what is left to do.
        EXPECT_THAT(refusal(c), HasSubstr("not RUNNING")) << k.inject;
      }
    }
    const json r = c.request({{"cmd", "reset"}});
    ASSERT_TRUE(r["ok"]) << k.inject << ": " << r.dump();
    EXPECT_EQ(r["result"]["steps"].dump().find("sent again") != std::string::npos, k.program_resent)
        << k.inject << ": " << r.dump();
    const json s = status(c);
    EXPECT_EQ(s["phase"], "idle");
    EXPECT_TRUE(s["robot"]["program_running"]);
    EXPECT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]) << k.inject;
  }
}

TEST(RobotSide, AProtectiveStopWithAButtonConfiguredNeedsTheButton) {
  SimDaemon d("pstop-button", "cucumber", "", "", "",
              {{"protective_stop_ack", "\"digital_input\""}, {"protective_stop_ack_input", "3"}});
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  inject(c, "protective_stop");
  EXPECT_EQ(sub.wait_event("fault")["fault"], "protective_stop");
  EXPECT_THAT(refusal(c), HasSubstr("digital input 3"));
  // Even root's --protective-stop is not the configured acknowledgement.
  EXPECT_EQ(c.request({{"cmd", "reset"}, {"protective_stop", true}})["error"]["code"], "refused");
  inject(c, "ack_button");
  const json r = c.request({{"cmd", "reset"}});
  ASSERT_TRUE(r["ok"]) << r.dump();
  EXPECT_THAT(r["result"]["steps"].dump(), HasSubstr("acknowledged at the cell"));
  EXPECT_EQ(status(c)["robot"]["safety_mode"], 1);
}

TEST(RobotSide, AGroupMemberCannotUnlockAProtectiveStopOnlyRootCan) {
  // nobody (65534) is in the command group "nogroup" here: it may move and reset, but a
  // protective stop's unlock is refused to it even with the flag.
  SimDaemon d("pstop-group", "cucumber", "nogroup");
  ASSERT_EQ(::chmod(d.socket().c_str(), 0666), 0);
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  inject(c, "protective_stop");
  EXPECT_EQ(sub.wait_event("fault")["fault"], "protective_stop");
  const std::string sock = d.socket();
  const pid_t pid = ::fork();
  if (pid == 0) {
    // Child: only async-signal-safe calls (the parent has threads).
    if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(10);
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, sock.c_str(), sizeof a.sun_path - 1);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) ::_exit(11);  // NOLINT
    const char req[] = "{\"cmd\":\"reset\",\"protective_stop\":true}\n";
    if (::write(fd, req, sizeof req - 1) < 0) ::_exit(12);
    char buf[8192];
    std::size_t got = 0;
    // Progress events come first: read until the reply (the line with "ok").
    buf[0] = 0;
    while (std::strstr(buf, "\"ok\"") == nullptr || buf[got - 1] != '\n') {
      const ssize_t n = ::read(fd, buf + got, sizeof buf - 1 - got);
      if (n <= 0) ::_exit(13);
      got += static_cast<std::size_t>(n);
      buf[got] = 0;
    }
    if (std::strstr(buf, "\"refused\"") == nullptr) {
      (void)!::write(2, buf, got);
      ::_exit(14);
    }
    if (std::strstr(buf, "as root") == nullptr) ::_exit(15);
    ::_exit(0);
  }
  int st = 0;
  ::waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 0);
  EXPECT_EQ(status(c)["fault"], "protective_stop");
}

TEST(RobotSide, AControlProgramWithASyntaxErrorStopsStartUpWithItsLine) {
  const std::string dir = test::fresh_dir("badscript");
  std::string text = common::read_file(ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut_control.script");
  const auto at = text.find("  while True:\n    if read_input_integer_register(26)");
  ASSERT_NE(at, std::string::npos);
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
  text.erase(at + std::strlen("  while True"), 1);  // the colon
  std::ofstream(dir + "/bad.script") << text;
  try {
    SimDaemon d("badscript-d", "cucumber", "", "", "",
                {{"control_script", "\"" + dir + "/bad.script\""}});
    FAIL() << "robocutd started with a program the controller refused";
  } catch (const RobotError& e) {
    EXPECT_THAT(e.what(), HasSubstr("line " + std::to_string(line)));
    EXPECT_THAT(e.what(), HasSubstr("syntax_error_on_line"));
  }
}

TEST(RobotSide, StartUpInLocalControlIsRefusedNamingThePendantSetting) {
  // The pendant in local control before robocutd starts: the dashboard says so first.
  SimDaemon d("local", "cucumber");
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  inject(c, "local_control");
  // A reset that must send the program again meets the controller's C210 refusal.
  inject(c, "safeguard_stop");
  EXPECT_EQ(sub.wait_event("fault")["fault"], "safeguard_stop");
  inject(c, "safeguard_reset");
  const json r = c.request({{"cmd", "reset"}});
  EXPECT_FALSE(r["ok"]) << r.dump();
  EXPECT_THAT(r.dump(), HasSubstr("local control"));
  inject(c, "remote_control");
  EXPECT_TRUE(c.request({{"cmd", "reset"}})["ok"]);
}
