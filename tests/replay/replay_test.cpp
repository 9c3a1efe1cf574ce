// Replay of sessions recorded through the full protocol path (tests/data/sessions/README.md):
// the control step reproduces the recorded commands and phases; the slices stay inside two-sided
// bounds (a regression in either direction fails); a changed controller is detected; bad logs are
// errors that name the problem.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "../sim/sim_fixture.hpp"
#include "robocut/common/error.hpp"
#include "robocut/replay/replay.hpp"

using namespace robocut;

namespace {
std::string session(const std::string& name) {
  return ROBOCUT_SOURCE_DIR "/tests/data/sessions/" + name + ".csv";
}
struct Expect {
  const char* name;
  std::size_t slices;
  double time_lo, time_hi;  // s, per slice
  double peak_lo, peak_hi;  // |Fz| N
};
}  // namespace

TEST(Replay, RecordedSessionsAreReproducedWithinTwoSidedBounds) {
  // Peaks include the press on the board at the end of the slice (about the target force).
  // Recorded with the admittance force loop (kp 0.6 mm/s per N, 1.2 cm/s limit): measured
  // cucumber 2.89 s, potato 9.25 s (peak 28.8 N: the loop approaches the target from below),
  // tofu 3.47 and 3.30 s.
  for (const Expect& e : {Expect{"cucumber_fruit_chop", 1, 2.3, 3.6, 25.0, 40.0},
                          Expect{"potato_serrated_saw", 1, 7.0, 12.0, 27.0, 55.0},
                          Expect{"tofu_fruit_saw", 2, 2.6, 4.2, 15.0, 30.0}}) {
    const auto rep = replay::replay_session(session(e.name), test::config());
    EXPECT_FALSE(rep.diverged()) << e.name << ": "
                                 << (rep.divergences.empty() ? "" : rep.divergences[0].what);
    EXPECT_EQ(rep.phase_mismatches, 0U) << e.name;
    // Inputs and outputs are logged with 4 to 6 decimals: that is the whole difference.
    EXPECT_LE(rep.max_cmd_diff_mps, 2e-5) << e.name;
    EXPECT_TRUE(rep.injected_faults.empty()) << e.name;
    ASSERT_EQ(rep.slices.size(), e.slices) << e.name;
    for (const auto& s : rep.slices) {
      EXPECT_TRUE(s.replayed.cut) << e.name;
      EXPECT_NEAR(s.replayed.duration_s, s.recorded_time_s, 0.011) << e.name;
      EXPECT_LT(s.replayed.time_s, s.replayed.duration_s) << e.name << ": the board press";
      EXPECT_GE(s.replayed.time_s, e.time_lo) << e.name;
      EXPECT_LE(s.replayed.time_s, e.time_hi) << e.name;
      EXPECT_GE(s.replayed.peak_fz_n, e.peak_lo) << e.name;
      EXPECT_LE(s.replayed.peak_fz_n, e.peak_hi) << e.name;
    }
  }
}

TEST(Replay, AChangedControllerDiverges) {
  auto cfg = test::config();
  cfg.control.pid.kp *= 3;
  const auto rep = replay::replay_session(session("potato_serrated_saw"), cfg);
  EXPECT_TRUE(rep.diverged());
  EXPECT_GT(rep.command_mismatches, 10U);
  ASSERT_FALSE(rep.divergences.empty());
  EXPECT_THAT(rep.divergences[0].what, ::testing::HasSubstr("command"));
}

TEST(Replay, ARecordedOperatorStopIsInjectedAndTheRestReproduced) {
  // Cut the potato log at 2 s into the slice and append the rows a stop produces: the replay
  // must latch operator_stop at that row and then follow the fault phase.
  std::ifstream in(session("potato_serrated_saw"));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::string> lines;
  for (std::size_t a = 0, b; (b = text.find('\n', a)) != std::string::npos; a = b + 1)
    lines.push_back(text.substr(a, b - a));
  std::string out;
  int cutting = 0;
  for (const auto& l : lines) {
    if (l.find(",cutting,") != std::string::npos && ++cutting > 200) {
      // The same measurements, but the fault row: stop, zero command.
      std::string f = l;
      const auto p = f.find(",cutting,none,");
      f.replace(p, 14, ",fault,operator_stop,");
      // zero cmd_vx, cmd_vz (columns 22 and 23)
      std::vector<std::string> c;
      for (std::size_t a = 0, b;; a = b + 1) {
        b = f.find(',', a);
        c.push_back(f.substr(a, b == std::string::npos ? std::string::npos : b - a));
        if (b == std::string::npos) break;
      }
      c[21] = "0.000000";
      c[22] = "0.000000";
      std::string row;
      for (std::size_t i = 0; i < c.size(); ++i) row += (i ? "," : "") + c[i];
      out += row + "\n";
      break;
    }
    out += l + "\n";
  }
  const std::string path = ::testing::TempDir() + "/replay_stop.csv";
  std::ofstream(path) << out;
  const auto rep = replay::replay_session(path, test::config());
  ASSERT_EQ(rep.injected_faults.size(), 1U);
  EXPECT_THAT(rep.injected_faults[0], ::testing::HasSubstr("operator_stop"));
  EXPECT_EQ(rep.phase_mismatches, 0U);
  EXPECT_FALSE(rep.diverged()) << (rep.divergences.empty() ? "" : rep.divergences[0].what);
}

TEST(Replay, BadLogsAreErrorsNamingTheProblem) {
  const std::string dir = ::testing::TempDir();
  // Truncated by a crash mid-line: replays what is complete.
  {
    std::ifstream in(session("cucumber_fruit_chop"));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(dir + "/trunc.csv") << text.substr(0, text.size() / 2);
    const auto rep = replay::replay_session(dir + "/trunc.csv", test::config());
    EXPECT_GT(rep.rows, 100U);
  }
  // A malformed row: FormatError with the line.
  {
    std::ifstream in(session("cucumber_fruit_chop"));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto p = text.find(",approach,");
    text.replace(p, 10, ",approachh,");
    std::ofstream(dir + "/bad.csv") << text;
    try {
      (void)replay::replay_session(dir + "/bad.csv", test::config());
      FAIL();
    } catch (const FormatError& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr("unknown phase 'approachh'"));
    }
  }
  // Header values that are not what they say: errors naming key and value, not an abort.
  for (const std::string& bad :
       {std::string("# slices: abc"), std::string("# slices: 123456789012345678901"),
        std::string("# board_tcp_z_m: 0.19x"), std::string("# cell_start_m: 1,2")}) {
    std::ifstream in(session("cucumber_fruit_chop"));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string key = bad.substr(2, bad.find(':') - 2);
    const auto at = text.find("# " + key + ":");
    if (at == std::string::npos) {
      text.insert(text.find('\n') + 1, bad + "\n");
    } else {
      text.replace(at, text.find('\n', at) - at, bad);
    }
    std::ofstream(dir + "/hdr.csv") << text;
    try {
      (void)replay::replay_session(dir + "/hdr.csv", test::config());
      FAIL() << bad;
    } catch (const FormatError& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(key)) << bad;
    }
  }
  // Not a log at all.
  std::ofstream(dir + "/junk.csv") << "hello\n";
  EXPECT_THROW((void)replay::replay_session(dir + "/junk.csv", test::config()), FormatError);
  EXPECT_THROW((void)replay::replay_session(dir + "/missing.csv", test::config()), IoError);
}
