// Dashboard client and the protective-stop recovery against the simulator's servers.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "../support/wait.hpp"

#include <algorithm>
#include <ctime>
#include <functional>

#include "../sim/sim_fixture.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/sim/dashboard_server.hpp"
#include "robocut/sim/rtde_server.hpp"
#include "robocut/ur/dashboard_client.hpp"
#include "robocut/ur/primary_client.hpp"
#include "robocut/ur/register_map.hpp"
#include "robocut/ur/rtde_client.hpp"

using namespace robocut;
using robocut::test::wait_until;

namespace {
struct Cell {
  sim::Plant plant{test::foods(), test::knives(), sim::PlantConfig{}, 1};
  sim::SimRobot robot{plant};
  sim::RtdeServer rtde{sim::RtdeServerOptions{}, robot};
  sim::DashboardServer dash{robot};
  Cell() {
    plant.load_food("cucumber", 1, false);
    plant.place_edge_above_food(0.05);
    rtde.start();
    dash.start();
  }
};
}  // namespace

TEST(DashboardServer, AnswersWithTheRealReplyStrings) {
  Cell cell;
  EXPECT_EQ(cell.dash.handle("play"), "Failed to execute: play");  // no program loaded yet
  ASSERT_EQ(cell.robot.request_program(test::shipped_program(5)), "");
  EXPECT_EQ(cell.dash.handle("robotmode"), "Robotmode: RUNNING");
  EXPECT_EQ(cell.dash.handle("safetystatus"), "Safetystatus: NORMAL");
  EXPECT_EQ(cell.dash.handle("power off"), "Powering off");
  EXPECT_EQ(cell.dash.handle("robotmode"), "Robotmode: POWER_OFF");
  EXPECT_EQ(cell.dash.handle("play"), "Failed to execute: play");
  EXPECT_EQ(cell.dash.handle("power on"), "Powering on");
  EXPECT_EQ(cell.dash.handle("robotmode"), "Robotmode: IDLE");
  EXPECT_EQ(cell.dash.handle("brake release"), "Brake releasing");
  EXPECT_EQ(cell.dash.handle("robotmode"), "Robotmode: RUNNING");
  EXPECT_EQ(cell.dash.handle("play"), "Starting program");
  ASSERT_TRUE(
      wait_until([&] { return cell.dash.handle("programState") == "PLAYING robocut_control"; }));
  EXPECT_EQ(cell.dash.handle("is in remote control"), "true");
  EXPECT_EQ(cell.dash.handle("make coffee"), "could not understand: 'make coffee'");
}

TEST(DashboardClient, ParsesRepliesAndRejectsUnexpectedOnes) {
  Cell cell;
  ASSERT_EQ(cell.robot.request_program(test::shipped_program(5)), "");
  ur::DashboardClient d("127.0.0.1", cell.dash.dashboard_port());
  d.connect();
  EXPECT_EQ(d.robot_mode(), ur::RobotMode::kRunning);
  EXPECT_EQ(d.safety_status(), ur::SafetyStatus::kNormal);
  EXPECT_TRUE(d.is_in_remote_control());
  d.power_off();
  EXPECT_EQ(d.robot_mode(), ur::RobotMode::kPowerOff);
  EXPECT_THROW(d.play(), robocut::FormatError);  // "Failed to execute: play"
  d.power_on();
  d.brake_release();
  d.play();
  EXPECT_TRUE(wait_until([&] { return d.program_running(); }));
}

TEST(PrimaryInterface, TheControlProgramStartsWhenItsScriptArrivesAndTheStartIsReported) {
  Cell cell;
  ASSERT_FALSE(cell.robot.program_running());
  ur::PrimaryClient p("127.0.0.1", cell.dash.primary_port());
  p.connect();
  p.upload(test::shipped_program_text(77), "robocut_control", 5000);  // returns on STARTED
  EXPECT_TRUE(cell.robot.program_running());
  EXPECT_EQ(cell.dash.scripts_received(), 1);
  EXPECT_THAT(p.controller_version(), ::testing::HasSubstr("URControl 5.15"));
  // The connection stays open: the program's end is reported too.
  cell.robot.stop_program();
  ASSERT_TRUE(wait_until([&] {
    for (const auto& m : p.drain())
      if (m.title == "PROGRAM_XXX_STOPPED" && m.text == "robocut_control") return true;
    return false;
  }));
}

TEST(PrimaryInterface, AScriptWithASyntaxErrorIsRefusedWithItsLine) {
  Cell cell;
  ur::PrimaryClient p("127.0.0.1", cell.dash.primary_port());
  p.connect();
  std::string text = test::shipped_program_text(77);
  // Drop the colon of the first while: line numbers count from the file's first line.
  const auto at = text.find("while read_input_integer_register(26) != SESSION_TOKEN:");
  ASSERT_NE(at, std::string::npos);
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
  text.erase(text.find(':', at), 1);
  try {
    p.upload(text, "robocut_control", 5000);
    FAIL() << "a program with a syntax error started";
  } catch (const robocut::RobotError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("line " + std::to_string(line)));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("syntax_error_on_line:" + std::to_string(line)));
  }
  EXPECT_FALSE(cell.robot.program_running());
  EXPECT_EQ(cell.dash.scripts_refused(), 1);
}

TEST(PrimaryInterface, AProgramSentInLocalControlIsRefusedAsC210) {
  Cell cell;
  cell.dash.set_local_control(true);
  ur::PrimaryClient p("127.0.0.1", cell.dash.primary_port());
  p.connect();
  try {
    p.upload(test::shipped_program_text(77), "robocut_control", 5000);
    FAIL() << "a program started in local control";
  } catch (const robocut::RobotError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("C210"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("local control"));
  }
  EXPECT_FALSE(cell.robot.program_running());
}

TEST(Recovery, AProtectiveStopIsReportedOverRtdeAndRecoveredThroughTheDashboard) {
  Cell cell;
  ASSERT_EQ(cell.robot.request_program(test::shipped_program(5)), "");
  ASSERT_TRUE(wait_until([&] { return cell.robot.program_running(); }));
  ur::RtdeClientOptions o;
  o.port = cell.rtde.port();
  // The recovery waits out the 5 s rule. With the default 50 ms read deadline one scheduling
  // stall of the simulated controller's thread on a loaded machine ended this client's stream
  // (its reader stops on a deadline fault), so it never saw NORMAL and the test failed by the
  // machine's load (issue 16, item 12). The deadline is not what this test is about.
  o.read_timeout_ms = 20000;
  ur::RtdeClient c(o);
  c.connect();
  cell.robot.protective_stop_at(0.0);
  ur::RobotState s;
  ASSERT_TRUE(
      wait_until([&] { return c.rt_latest(s) && s.safety_mode == ur::kSafetyProtectiveStop; }));
  // A 0.3 s pause of the stream, as a loaded machine produces: the client must ride it out.
  cell.rtde.skip_cycles(150);
  ur::DashboardClient d("127.0.0.1", cell.dash.dashboard_port());
  // Inside the 5 s rule the unlock is refused, as on the robot.
  EXPECT_EQ(d.unlock_protective_stop(), ur::UnlockResult::kTooEarly);
  common::MonotonicClock clock;
  std::vector<std::string> steps;
  ur::RecoveryOptions ro;
  ro.progress = [&](const std::string& st) { steps.push_back(st); };
  ur::recover_from_protective_stop(d, clock, ro);
  EXPECT_EQ(steps.back(), "recovered");
  ASSERT_TRUE(wait_until([&] { return c.rt_latest(s) && s.safety_mode == ur::kSafetyNormal; }));
  EXPECT_TRUE(d.program_running());
  EXPECT_GE(cell.robot.time_s() - cell.robot.protective_stop_time(), 5.0);
  EXPECT_TRUE(c.connected());
  EXPECT_EQ(c.stats().deadline_faults, 0U);
  // Without a protective stop there is nothing to recover.
  EXPECT_THROW(ur::recover_from_protective_stop(d, clock), robocut::UsageError);
}
