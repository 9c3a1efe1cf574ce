// The control program uses exactly the register map of include/robocut/ur/register_map.hpp.
#include <gtest/gtest.h>

#include <regex>
#include <set>

#include "robocut/common/files.hpp"
#include "robocut/ur/register_map.hpp"
#include "robocut/ur/robot_state.hpp"

using namespace robocut::ur;

namespace {
std::set<int> uses(const std::string& text, const std::string& fn) {
  std::set<int> out;
  const std::regex re(fn + R"(\((\d+))");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator();
       ++it) {
    out.insert(std::stoi((*it)[1]));
  }
  return out;
}
std::string script() {
  // Comments describe the map in prose; only code counts.
  std::string t =
      robocut::common::read_file(ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut_control.script");
  return std::regex_replace(t, std::regex("#[^\n]*"), "");
}
}  // namespace

TEST(ControlScript, ReadsExactlyTheInputRegistersOfTheMap) {
  const auto s = script();
  EXPECT_EQ(uses(s, "read_input_integer_register"),
            (std::set<int>{regs::kCommand, regs::kCommandSeq, regs::kSessionToken}));
  std::set<int> params;
  for (int i = 0; i < regs::kParamCount; ++i) params.insert(regs::kParam0 + i);
  EXPECT_EQ(uses(s, "read_input_float_register"), params);
}

TEST(ControlScript, WritesExactlyTheOutputRegistersOfTheMap) {
  EXPECT_EQ(uses(script(), "write_output_integer_register"),
            (std::set<int>{regs::kState, regs::kAckSeq, regs::kMotionDone, regs::kProgramToken}));
}

TEST(ControlScript, WatchesTheCommandSequenceRegisterTheClientSends) {
  const auto s = script();
  EXPECT_NE(
      s.find("rtde_set_watchdog(\"input_int_register_" + std::to_string(regs::kCommandSeq) + "\""),
      std::string::npos);
  // ... which the client's input recipe contains.
  const auto& f = command_input_fields();
  EXPECT_NE(
      std::find(f.begin(), f.end(), "input_int_register_" + std::to_string(regs::kCommandSeq)),
      f.end());
  EXPECT_NE(s.find("def robocut_control():"), std::string::npos);
  // Registers in the external-client range only (24-47), so a fieldbus keeps 0-23.
  for (const char* fn : {"read_input_integer_register", "read_input_float_register",
                         "write_output_integer_register"}) {
    for (int r : uses(s, fn)) {
      EXPECT_GE(r, 24) << fn;
      EXPECT_LE(r, 47) << fn;
    }
  }
}

TEST(ControlScript, EveryCommandOfTheMapIsHandled) {
  const auto s = script();
  for (int c : {regs::kCmdSpeedL, regs::kCmdStop, regs::kCmdMoveL, regs::kCmdMoveWrist}) {
    EXPECT_TRUE(std::regex_search(s, std::regex("cmd == " + std::to_string(c) + "[: ]"))) << c;
  }
}

namespace {
/// The body of the program's main loop (after its last `while True:`).
std::string main_loop(const std::string& s) {
  const auto at = s.rfind("while True:");
  return at == std::string::npos ? "" : s.substr(at);
}
}  // namespace

TEST(ControlScript, ObeysNothingBeforeItsSessionTokenAndArmsTheWatchdogThen) {
  const auto s = script();
  const auto token_line = s.find(regs::kTokenLine);
  const auto wait = s.find("while read_input_integer_register(" +
                           std::to_string(regs::kSessionToken) + ") != SESSION_TOKEN:");
  const auto watchdog = s.find("rtde_set_watchdog(");
  const auto first_motion = s.find("speedl(");
  ASSERT_NE(token_line, std::string::npos);
  ASSERT_NE(wait, std::string::npos);
  ASSERT_NE(watchdog, std::string::npos);
  EXPECT_LT(token_line, wait);
  EXPECT_LT(wait, watchdog) << "the watchdog is armed once the token streams";
  EXPECT_LT(watchdog, first_motion);
  // The loop checks the token every cycle and ends the program on another one.
  const auto loop = main_loop(s);
  EXPECT_NE(loop.find("read_input_integer_register(" + std::to_string(regs::kSessionToken) +
                      ") != SESSION_TOKEN:"),
            std::string::npos);
  EXPECT_NE(loop.find("halt"), std::string::npos);
  EXPECT_NE(s.find(regs::kStopDecelLine), std::string::npos);
}

TEST(ControlScript, MovesRunInAMotionThreadThatANewCommandKills) {
  const auto s = script();
  EXPECT_NE(s.find("thread move_thread():"), std::string::npos);
  const auto thread_at = s.find("thread move_thread():");
  const auto thread_end = s.find("\n  end", thread_at);
  const std::string body = s.substr(thread_at, thread_end - thread_at);
  EXPECT_NE(body.find("movel("), std::string::npos);
  EXPECT_NE(body.find("movej("), std::string::npos);
  const auto loop = main_loop(s);
  EXPECT_EQ(loop.find("movel("), std::string::npos) << "no blocking move in the main loop";
  EXPECT_EQ(loop.find("movej("), std::string::npos);
  EXPECT_NE(loop.find("run move_thread()"), std::string::npos);
  EXPECT_NE(loop.find("kill mover"), std::string::npos);
  EXPECT_NE(loop.find("stopl("), std::string::npos);
  EXPECT_NE(loop.find("stopj("), std::string::npos);
}

TEST(ControlScript, SpeedlUsesTheControllersStepTime) {
  const auto loop = main_loop(script());
  const std::regex speedl(R"(speedl\(\[[^\]]*\],\s*p3,\s*get_steptime\(\)\))");
  EXPECT_TRUE(std::regex_search(loop, speedl));
}
