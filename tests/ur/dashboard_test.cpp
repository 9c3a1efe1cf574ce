// Dashboard client and the protective-stop recovery against the simulator's servers.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "../support/wait.hpp"

#include <ctime>
#include <functional>

#include "../sim/sim_fixture.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/sim/dashboard_server.hpp"
#include "robocut/sim/rtde_server.hpp"
#include "robocut/ur/dashboard_client.hpp"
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
  EXPECT_EQ(cell.dash.handle("programState"), "PLAYING robocut_control");
  EXPECT_EQ(cell.dash.handle("is in remote control"), "true");
  EXPECT_EQ(cell.dash.handle("make coffee"), "could not understand: 'make coffee'");
}

TEST(DashboardClient, ParsesRepliesAndRejectsUnexpectedOnes) {
  Cell cell;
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
  EXPECT_TRUE(d.program_running());
}

TEST(PrimaryInterface, TheControlProgramStartsWhenItsScriptArrives) {
  Cell cell;
  cell.robot.set_program_running(false);
  ur::send_script("127.0.0.1", cell.dash.primary_port(),
                  common::read_file(ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut_control.script"));
  ASSERT_TRUE(wait_until([&] { return cell.robot.program_running(); }, 10));
  EXPECT_EQ(cell.dash.scripts_received(), 1);
}

TEST(Recovery, AProtectiveStopIsReportedOverRtdeAndRecoveredThroughTheDashboard) {
  Cell cell;
  ur::RtdeClientOptions o;
  o.port = cell.rtde.port();
  ur::RtdeClient c(o);
  c.connect();
  cell.robot.protective_stop_at(0.0);
  ur::RobotState s;
  ASSERT_TRUE(
      wait_until([&] { return c.rt_latest(s) && s.safety_mode == ur::kSafetyProtectiveStop; }));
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
  // Without a protective stop there is nothing to recover.
  EXPECT_THROW(ur::recover_from_protective_stop(d, clock), robocut::UsageError);
}
