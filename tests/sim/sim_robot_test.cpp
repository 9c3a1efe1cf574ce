// The simulated controller honours the control program's contract (docs/protocols.md) with the
// program's own timing, on the controller's 2 ms cycle (virtual time: cycle() is called here).
// The shipped program passes; the program robocut shipped before (tests/data/
// robocut_control_v1.script: moves in the main loop, speedl with t = 0.02, no session token)
// fails the same checks, which is what the arm would have done.
#include <gtest/gtest.h>

#include <cmath>

#include "robocut/common/files.hpp"
#include "robocut/sim/program_model.hpp"
#include "robocut/sim/sim_robot.hpp"
#include "robocut/ur/register_map.hpp"
#include "robocut/ur/rtde_codec.hpp"
#include "sim_fixture.hpp"

using namespace robocut;
namespace regs = ur::regs;

namespace {

sim::ProgramModel old_program() {
  const auto p = sim::parse_program(
      common::read_file(ROBOCUT_SOURCE_DIR "/tests/data/robocut_control_v1.script"));
  EXPECT_TRUE(p.complete && !p.error);
  return p.model;
}

/// A simulated UR5e written to as the RTDE server does, one 2 ms cycle at a time.
struct Controller {
  sim::Plant plant{test::foods(), test::knives(), sim::PlantConfig{}, 1};
  sim::SimRobot robot{plant};
  double t = 0;
  std::int32_t cmd = 0, seq = 0, token = 0;
  double p[8] = {};
  bool streaming = true;  // an RTDE client sends an input package every cycle

  Controller() {
    plant.load_food("potato", 1, false);
    plant.place_edge_above_food(0.05);
  }
  void write() {
    std::uint8_t b[8];
    ur::rtde::put_u32(b, static_cast<std::uint32_t>(cmd));
    robot.input_value("input_int_register_24", b);
    ur::rtde::put_u32(b, static_cast<std::uint32_t>(seq));
    robot.input_value("input_int_register_25", b);
    ur::rtde::put_u32(b, static_cast<std::uint32_t>(token));
    robot.input_value("input_int_register_26", b);
    for (int i = 0; i < 8; ++i) {
      ur::rtde::put_f64(b, p[i]);
      robot.input_value("input_double_register_" + std::to_string(24 + i), b);
    }
  }
  void cycle(int n = 1) {
    for (int i = 0; i < n; ++i) {
      if (streaming) write();
      t += 0.002;
      robot.cycle(t, streaming);
    }
  }
  std::int32_t out(int reg) {
    std::uint8_t b[8];
    robot.output_value("output_int_register_" + std::to_string(reg), b);
    return static_cast<std::int32_t>(ur::rtde::get_u32(b));
  }
  void speedl(double vz) {
    cmd = regs::kCmdSpeedL;
    p[0] = p[1] = 0;
    p[2] = vz;
    p[3] = 1.0;
  }
  void movel_up(double dz) {
    cmd = regs::kCmdMoveL;
    const auto& x = plant.arm().position();
    p[0] = x.x();
    p[1] = x.y();
    p[2] = x.z() + dz;
    p[3] = 0.1;
    p[4] = 0.5;
    ++seq;
  }
  void stop() {
    cmd = regs::kCmdStop;
    p[0] = 2.0;
    ++seq;
  }
  [[nodiscard]] double speed() const { return plant.arm().velocity().norm(); }
};

/// Cycles until the arm's speed falls below `v`, at most `max` cycles; how many it took.
int cycles_until_slower_than(Controller& c, double v, int max) {
  for (int i = 1; i <= max; ++i) {
    c.cycle();
    if (c.speed() < v) return i;
  }
  return max + 1;
}

}  // namespace

TEST(SimRobot, AProgramStartedAfterACrashDoesNotExecuteWhatTheDeadSessionLeftInTheRegisters) {
  Controller c;
  // The dead session's last package: speedl down at 2 cm/s with its token. Registers keep it.
  c.token = 111;
  c.speedl(-0.02);
  c.cycle();
  c.streaming = false;  // the client died; nothing more arrives
  ASSERT_EQ(c.robot.request_program(test::shipped_program(222)), "");
  c.cycle(500);  // 1 s of controller time
  EXPECT_EQ(c.speed(), 0.0);
  EXPECT_EQ(c.out(regs::kState), regs::kStateWaiting);
  EXPECT_TRUE(c.robot.program_running()) << "waiting for its token, its watchdog not armed yet";
  EXPECT_EQ(c.out(regs::kProgramToken), 222);
  // The new session streams an explicit stop with its token: the program takes it, no motion.
  c.streaming = true;
  c.token = 222;
  c.stop();
  c.cycle(50);
  EXPECT_EQ(c.speed(), 0.0);
  EXPECT_TRUE(c.robot.token_seen());
  EXPECT_EQ(c.out(regs::kState), regs::kStateReady);
  // Only a command of this session moves it, within one cycle.
  c.speedl(0.01);
  c.cycle(2);
  EXPECT_GT(c.plant.arm().velocity().z(), 0.0);
}

TEST(SimRobot, TheOldProgramMovedAgainAtTheDeadSessionsVelocity) {
  Controller c;
  c.speedl(-0.02);
  c.cycle();
  ASSERT_EQ(c.robot.request_program(old_program()), "");
  c.cycle(25);
  EXPECT_LT(c.plant.arm().velocity().z(), -0.01) << "v1 ran speedl from stale registers";
}

TEST(SimRobot, TheWatchdogIsArmedWhenTheTokenIsReadAndStopsTheProgramAfterASilence) {
  Controller c;
  c.token = 5;
  ASSERT_EQ(c.robot.request_program(test::shipped_program(5)), "");
  c.cycle(10);
  ASSERT_TRUE(c.robot.token_seen());
  c.speedl(0.01);
  c.cycle(20);
  ASSERT_GT(c.speed(), 0.0);
  c.streaming = false;
  c.cycle(49);  // 98 ms: within the 0.1 s watchdog
  EXPECT_TRUE(c.robot.program_running());
  c.cycle(3);
  EXPECT_FALSE(c.robot.program_running());
  EXPECT_EQ(c.robot.watchdog_stops(), 1U);
  EXPECT_EQ(c.out(regs::kState), regs::kStateNotRunning);
}

TEST(SimRobot, AStopPreemptsAMoveWithinTwoCyclesAndTheOldProgramFinishedTheMoveFirst) {
  for (const bool shipped : {true, false}) {
    Controller c;
    c.token = 9;
    ASSERT_EQ(c.robot.request_program(shipped ? test::shipped_program(9) : old_program()), "");
    c.stop();
    c.cycle(10);
    c.movel_up(0.05);  // 5 cm at 0.1 m/s: half a second
    c.cycle(100);
    ASSERT_GT(c.speed(), 0.09) << (shipped ? "v2" : "v1");
    const double v_before = c.speed();
    c.stop();
    c.cycle(2);
    if (shipped) {
      EXPECT_LT(c.speed(), v_before) << "decelerating within 2 cycles";
      EXPECT_LE(cycles_until_slower_than(c, 1e-3, 200), 200);
      EXPECT_EQ(c.out(regs::kState), regs::kStateStopped);
      EXPECT_EQ(c.out(regs::kAckSeq), c.seq);
    } else {
      EXPECT_GE(c.speed(), v_before - 1e-9) << "v1: the move runs on";
    }
  }
}

TEST(SimRobot, AStopPreemptsAKnifeSwitchWithinTwoCycles) {
  Controller c;
  c.token = 9;
  ASSERT_EQ(c.robot.request_program(test::shipped_program(9)), "");
  c.stop();
  c.cycle(10);
  c.cmd = regs::kCmdMoveWrist;
  c.p[0] = M_PI;
  c.p[1] = 1.0;
  ++c.seq;
  c.cycle(200);  // 0.4 s at 1 rad/s
  const double q_mid = c.plant.arm().wrist();
  ASSERT_GT(q_mid, 0.3);
  ASSERT_LT(q_mid, M_PI - 0.3);
  c.stop();
  c.cycle(2);
  const double q_stopped = c.plant.arm().wrist();
  c.cycle(100);
  EXPECT_NEAR(c.plant.arm().wrist(), q_stopped, 1e-9) << "the wrist stays where the stop left it";
  EXPECT_LT(q_stopped, q_mid + 2 * 0.002 * 1.0 + 1e-9);
}

TEST(SimRobot, ANewSpeedlReachesTheArmWithinOneCycleAndTheOldProgramTookUpToTen) {
  for (const bool shipped : {true, false}) {
    Controller c;
    c.token = 3;
    ASSERT_EQ(c.robot.request_program(shipped ? test::shipped_program(3) : old_program()), "");
    c.stop();
    c.cycle(5);
    c.speedl(0.01);
    c.cycle(50);
    // A new velocity at every possible phase of the program's loop: the worst case counts.
    int worst = 0;
    for (int phase = 0; phase < 10; ++phase) {
      c.speedl(phase % 2 == 0 ? -0.01 : 0.01);
      const double sign = phase % 2 == 0 ? -1.0 : 1.0;
      int n = 0;
      double v0 = c.plant.arm().velocity().z();
      while (n < 50) {
        c.cycle();
        ++n;
        if ((c.plant.arm().velocity().z() - v0) * sign > 1e-6) break;
      }
      worst = std::max(worst, n);
      c.cycle(phase + 3);  // shift the phase
    }
    if (shipped) {
      EXPECT_LE(worst, 1);
    } else {
      EXPECT_GE(worst, 5) << "v1: speedl(..., 0.02) reads the registers every 10 cycles";
    }
  }
}

TEST(SimRobot, AnotherSessionsTokenStopsTheArmAndEndsTheProgram) {
  Controller c;
  c.token = 7;
  ASSERT_EQ(c.robot.request_program(test::shipped_program(7)), "");
  c.stop();
  c.cycle(5);
  c.speedl(0.01);
  c.cycle(30);
  ASSERT_GT(c.speed(), 0.0);
  c.token = 8;
  c.cycle(2);
  EXPECT_FALSE(c.robot.program_running());
  EXPECT_LE(cycles_until_slower_than(c, 1e-6, 200), 200);
}

TEST(SimRobot, EachSafetyStateStopsTheArmAndReducedModeDoesNot) {
  for (auto e : {sim::SafetyEvent::kSafeguardStop, sim::SafetyEvent::kEmergencyStop,
                 sim::SafetyEvent::kSafetyFault, sim::SafetyEvent::kReducedMode}) {
    Controller c;
    c.token = 4;
    ASSERT_EQ(c.robot.request_program(test::shipped_program(4)), "");
    c.stop();
    c.cycle(5);
    c.speedl(0.01);
    c.cycle(30);
    c.robot.inject_safety(e);
    c.cycle(100);
    if (e == sim::SafetyEvent::kReducedMode) {
      EXPECT_EQ(c.robot.safety_mode(), 2);
      EXPECT_TRUE(c.robot.program_running());
    } else {
      EXPECT_LT(c.speed(), 1e-4);  // the arm model's 25 ms lag leaves a tail below 0.1 mm/s
      EXPECT_FALSE(c.robot.program_running());
      EXPECT_NE(c.robot.request_program(test::shipped_program(4)), "")
          << "no program starts in a safety stop";
    }
    c.robot.clear_safety(e);
    EXPECT_EQ(c.robot.safety_mode(), 1);
    if (e == sim::SafetyEvent::kEmergencyStop || e == sim::SafetyEvent::kSafetyFault) {
      EXPECT_EQ(c.robot.robot_mode(), 3) << "powered off until a person powers it on";
    }
  }
}
