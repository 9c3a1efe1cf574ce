// The simulated controller reads the contract facts of a program from its text and rejects
// programs whose block structure does not compile, with the line, as the controller does.
#include <gtest/gtest.h>

#include "robocut/common/files.hpp"
#include "robocut/sim/program_model.hpp"
#include "robocut/ur/command_map.hpp"
#include "sim_fixture.hpp"

using namespace robocut;
using sim::parse_program;

TEST(ProgramModel, TheShippedProgramObeysItsTokenKillsMovesAndStepsSpeedlEveryCycle) {
  const auto p = parse_program(test::shipped_program_text(31337));
  ASSERT_TRUE(p.complete);
  ASSERT_FALSE(p.error) << p.error->text;
  EXPECT_EQ(p.model.name, "robocut_control");
  EXPECT_TRUE(p.model.token_rule);
  EXPECT_EQ(p.model.token, 31337);
  EXPECT_FALSE(p.model.moves_block);
  EXPECT_DOUBLE_EQ(p.model.speedl_block_s, 0.002);
  EXPECT_DOUBLE_EQ(p.model.stop_decel_mps2, test::config().control.stop_decel_mps2);
}

TEST(ProgramModel, TheInputWatchdogPeriodIsReadFromTheProgramAsTheControllerEvaluatesIt) {
  // The shipped program at the shipped robot.watchdog_hz, and at another one.
  EXPECT_DOUBLE_EQ(parse_program(test::shipped_program_text(7)).model.watchdog_s, 0.1);
  const std::string text =
      common::read_file(ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut_control.script");
  const auto slow = parse_program(ur::prepare_control_program(text, "p", 7, 2.0, 2.0));
  ASSERT_FALSE(slow.error) << slow.error->text;
  EXPECT_DOUBLE_EQ(slow.model.watchdog_s, 0.5);
  // A number, and a variable the program never assigns (the controller's compile error).
  const auto lit =
      parse_program("def f():\n  rtde_set_watchdog(\"input_int_register_25\", 4, \"stop\")\nend\n");
  ASSERT_FALSE(lit.error);
  EXPECT_DOUBLE_EQ(lit.model.watchdog_s, 0.25);
  const auto bad = parse_program(
      "def f():\n  rtde_set_watchdog(\"input_int_register_25\", WD, \"stop\")\nend\n");
  ASSERT_TRUE(bad.error);
  EXPECT_EQ(bad.error->text, "compile_error_name_not_found:WD:");
}

TEST(ProgramModel, TheOldProgramBlockedItsLoopInMovesAndInTwentyMillisecondSpeedl) {
  const auto p =
      parse_program(common::read_file(ROBOCUT_SOURCE_DIR "/tests/data/robocut_control_v1.script"));
  ASSERT_TRUE(p.complete);
  ASSERT_FALSE(p.error);
  EXPECT_FALSE(p.model.token_rule);
  EXPECT_TRUE(p.model.moves_block);
  EXPECT_DOUBLE_EQ(p.model.speedl_block_s, 0.02);
}

TEST(ProgramModel, AProgramIsCompleteOnlyWhenItsTopLevelEndArrived) {
  EXPECT_FALSE(parse_program("def f():\n  while True:\n    sync()\n  end\n").complete);
  const auto p = parse_program("def f():\n  while True:\n    sync()\n  end\nend\n");
  EXPECT_TRUE(p.complete);
  EXPECT_FALSE(p.error);
  EXPECT_EQ(p.model.name, "f");
}

TEST(ProgramModel, SyntaxErrorsNameTheirLine) {
  struct Case {
    const char* text;
    int line;
  };
  for (const auto& c :
       {Case{"def f():\n  while True\n    sync()\n  end\nend\n", 2},
        Case{"def f():\n  x = (1 + 2\nend\n", 2}, Case{"def f():\n  sync()\n  end\nend\n", 4},
        Case{"def f():\n  else:\nend\n", 2}, Case{"movel(p[0,0,0,0,0,0])\n", 1},
        Case{"def f():\n  sync()\nend\nsync()\n", 4}}) {
    const auto p = parse_program(c.text);
    ASSERT_TRUE(p.error) << c.text;
    EXPECT_EQ(p.error->line, c.line) << c.text;
    EXPECT_EQ(p.error->text.rfind("syntax_error_on_line:" + std::to_string(c.line) + ":", 0), 0U)
        << p.error->text;
  }
}

TEST(ProgramModel, AProgramUsingAnUndefinedTokenDoesNotCompile) {
  const auto p = parse_program(
      "def f():\n  while read_input_integer_register(26) != SESSION_TOKEN:\n    sync()\n  "
      "end\nend\n");
  ASSERT_TRUE(p.error);
  EXPECT_NE(p.error->text.find("SESSION_TOKEN"), std::string::npos);
}
