// The register contract from robocutd's side: packing commands, reading the program's state.
#include <gtest/gtest.h>

#include "robocut/common/error.hpp"
#include "robocut/ur/command_map.hpp"

using namespace robocut;
using common::SafetyState;
namespace regs = ur::regs;

TEST(CommandMap, UrSafetyModesMapToOneStateEach) {
  EXPECT_EQ(ur::safety_state_of(1), SafetyState::kNormal);
  EXPECT_EQ(ur::safety_state_of(2), SafetyState::kReduced);
  EXPECT_EQ(ur::safety_state_of(3), SafetyState::kProtectiveStop);
  for (int m : {5, 12, 13}) EXPECT_EQ(ur::safety_state_of(m), SafetyState::kSafeguardStop) << m;
  for (int m : {6, 7}) EXPECT_EQ(ur::safety_state_of(m), SafetyState::kEmergencyStop) << m;
  for (int m : {0, 4, 8, 9, 10, 11, 99})
    EXPECT_EQ(ur::safety_state_of(m), SafetyState::kFault) << m;
}

TEST(CommandMap, OurProgramRunsOnlyWithOurTokenAndTheControllersBit) {
  ur::RobotState s;
  s.robot_status_bits = 3;
  s.out_int[regs::kState - 24] = regs::kStateReady;
  s.out_int[regs::kProgramToken - 24] = 42;
  EXPECT_TRUE(ur::program_running(s, 42));
  EXPECT_FALSE(ur::program_running(s, 43)) << "a program a dead session left";
  s.out_int[regs::kState - 24] = regs::kStateWaiting;
  EXPECT_FALSE(ur::program_running(s, 42)) << "started, not yet obeying";
  s.out_int[regs::kState - 24] = regs::kStateMoving;
  s.robot_status_bits = 1;
  EXPECT_FALSE(ur::program_running(s, 42)) << "stopped by its watchdog: only the bit says so";
}

TEST(CommandMap, CommandsPackIntoTheRegisterMap) {
  common::MotionCommand c;
  c.kind = common::MotionCommand::kMoveL;
  c.target_m[0] = 0.1;
  c.target_m[1] = 0.2;
  c.target_m[2] = 0.3;
  c.speed = 0.05;
  c.accel = 0.5;
  const auto r = ur::to_registers(c);
  EXPECT_EQ(r.cmd, regs::kCmdMoveL);
  EXPECT_DOUBLE_EQ(r.p[2], 0.3);
  EXPECT_DOUBLE_EQ(r.p[3], 0.05);
  EXPECT_DOUBLE_EQ(r.p[4], 0.5);
  EXPECT_EQ(ur::stop_registers(2.0).cmd, regs::kCmdStop);
  EXPECT_LT(regs::own_stop_seq(5), 0);
  EXPECT_NE(regs::own_stop_seq(-1), -1);
  EXPECT_LT(regs::own_stop_seq(-1), 0);
}

TEST(CommandMap, TheProgramGetsTheTokenWrittenInAndAForeignProgramIsRefused) {
  const std::string text =
      "def p():\n  SESSION_TOKEN = 0\n  STOP_DECEL = 2.0\n  WATCHDOG_HZ = 10.0\nend\n";
  const auto out = ur::prepare_control_program(text, "p.script", 123456, 1.5);
  EXPECT_NE(out.find("SESSION_TOKEN = 123456\n"), std::string::npos);
  EXPECT_NE(out.find("STOP_DECEL = 1.5000\n"), std::string::npos);
  EXPECT_NE(out.find("WATCHDOG_HZ = 10.0000\n"), std::string::npos);  // robot.watchdog_hz default
  EXPECT_NE(
      ur::prepare_control_program(text, "p.script", 1, 1.5, 2.5).find("WATCHDOG_HZ = 2.5000\n"),
      std::string::npos);
  try {
    (void)ur::prepare_control_program("def p():\nend\n", "/etc/x.script", 1, 1.0);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/etc/x.script"), std::string::npos);
  }
  for (int i = 0; i < 100; ++i) EXPECT_GT(ur::draw_session_token(), 0);
}
