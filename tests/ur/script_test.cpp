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
            (std::set<int>{regs::kCommand, regs::kCommandSeq}));
  std::set<int> params;
  for (int i = 0; i < regs::kParamCount; ++i) params.insert(regs::kParam0 + i);
  EXPECT_EQ(uses(s, "read_input_float_register"), params);
}

TEST(ControlScript, WritesExactlyTheOutputRegistersOfTheMap) {
  EXPECT_EQ(uses(script(), "write_output_integer_register"),
            (std::set<int>{regs::kState, regs::kAckSeq, regs::kMotionDone}));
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
    EXPECT_NE(s.find("cmd == " + std::to_string(c) + ":"), std::string::npos) << c;
  }
}
