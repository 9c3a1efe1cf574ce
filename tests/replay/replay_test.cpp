// Replay of sessions recorded through the full protocol path (tests/data/sessions/README.md):
// the control step reproduces the recorded commands and phases; the slices stay inside two-sided
// bounds (a regression in either direction fails); a changed controller is detected; bad logs are
// errors that name the problem.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <utility>

#include "../sim/sim_fixture.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/random.hpp"
#include "robocut/replay/ft_replay.hpp"
#include "robocut/replay/replay.hpp"
#include "robocut/sim/lockstep.hpp"
#include "robocut/sim/lockstep_cell.hpp"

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
    // These v3 logs hold inputs and outputs with 4 to 6 decimals: that is the whole difference.
    EXPECT_LE(rep.max_cmd_diff_mps, 2e-5) << e.name;
    EXPECT_TRUE(rep.injected_faults.empty()) << e.name;
    ASSERT_EQ(rep.slices.size(), e.slices) << e.name;
    EXPECT_EQ(rep.outcome_mismatches, 0U) << e.name;
    for (const auto& s : rep.slices) {
      ASSERT_TRUE(s.have_recorded && s.have_replayed) << e.name;
      EXPECT_TRUE(s.sequencer.cut) << e.name;
      EXPECT_NEAR(s.sequencer.duration_s, s.recorded.time_s, 0.011) << e.name;
      EXPECT_LT(s.sequencer.time_s, s.sequencer.duration_s) << e.name << ": the board press";
      EXPECT_GE(s.sequencer.time_s, e.time_lo) << e.name;
      EXPECT_LE(s.sequencer.time_s, e.time_hi) << e.name;
      EXPECT_GE(s.sequencer.peak_fz_n, e.peak_lo) << e.name;
      EXPECT_LE(s.sequencer.peak_fz_n, e.peak_hi) << e.name;
      // The metrics over the replayed rows are the log's: the same inputs, the same phases.
      EXPECT_TRUE(s.recorded.cut && s.replayed.cut) << e.name;
      EXPECT_DOUBLE_EQ(s.replayed.time_s, s.recorded.time_s) << e.name;
      EXPECT_DOUBLE_EQ(s.replayed.reward, s.recorded.reward) << e.name;
      EXPECT_DOUBLE_EQ(s.replayed.energy_j, s.recorded.energy_j) << e.name;
      EXPECT_GT(s.recorded.steps, 0) << e.name;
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

TEST(Replay, ASliceTheReplayEndsAtTheTimeOutIsAnOutcomeDivergence) {
  // The potato log cuts its slice in 9.3 s; with a 2 s time-out the replayed sequencer ends it
  // stuck. The report says so for the slice, not only as rows whose phase differs. The log is
  // v4, so its own outcome comes from its rows (the sequencer's time-out flag), not from the
  // replay configuration's time-out.
  const std::string path = session("potato_serrated_saw");
  {
    std::ifstream in(path);
    std::string first;
    std::getline(in, first);
    ASSERT_EQ(first, "# robocut-session v4");
  }
  auto cfg = test::config();
  cfg.safety.slice_timeout_s = 2.0;
  const auto rep = replay::replay_session(path, cfg);
  EXPECT_TRUE(rep.diverged());
  EXPECT_EQ(rep.outcome_mismatches, 1U);
  ASSERT_GE(rep.slices.size(), 1U);
  EXPECT_TRUE(rep.slices[0].recorded.cut);
  EXPECT_TRUE(rep.slices[0].replayed.timed_out);
  EXPECT_NEAR(rep.slices[0].replayed.time_s, 2.0, 0.011);
  bool named = false;
  for (const auto& d : rep.divergences)
    named = named || (d.row == 0 && d.what == "slice 1: recorded cut, replayed stuck");
  EXPECT_TRUE(named);
}

TEST(Replay, ALogThatEndsMidCutReplaysAnUnfinishedSliceOnBothSides) {
  std::ifstream in(session("potato_serrated_saw"));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string out;
  int cutting = 0;
  for (std::size_t a = 0, b; (b = text.find('\n', a)) != std::string::npos; a = b + 1) {
    const std::string l = text.substr(a, b - a);
    if (l.find(",cutting,") != std::string::npos && ++cutting > 300) break;
    out += l + "\n";
  }
  const std::string path = ::testing::TempDir() + "/replay_midcut.csv";
  std::ofstream(path) << out;
  const auto rep = replay::replay_session(path, test::config());
  EXPECT_FALSE(rep.diverged()) << (rep.divergences.empty() ? "" : rep.divergences[0].what);
  ASSERT_EQ(rep.slices.size(), 1U);
  EXPECT_TRUE(rep.slices[0].recorded.unfinished);
  EXPECT_TRUE(rep.slices[0].replayed.unfinished);
  EXPECT_NEAR(rep.slices[0].recorded.time_s, 3.0, 0.011);
  EXPECT_EQ(rep.slices[0].sequencer.time_s, 0.0) << "the sequencer did not finish it";
}

namespace {
// A policy that changes both set-points at every policy tick, on a schedule: the replay cannot
// know it, only what the log recorded.
void schedule_policy(void* ctx, const control::PolicyObservation& /*obs*/, control::SetPoints& sp) {
  int& n = *static_cast<int*>(ctx);
  sp = {-30.0 + 4.0 * (n % 3), 0.01 * (1 + n % 2)};
  ++n;
}
}  // namespace

TEST(Replay, APolicySessionIsReproducedWithTheRecordedSetPointsAsThePolicysDecisions) {
  const std::string path = ::testing::TempDir() + "/replay_policy.csv";
  int calls = 0;
  {
    sim::LockstepCell cell(test::foods(), test::knives(), test::config(), "potato", 4,
                           sim::KnifeId::kSerrated);
    log::SessionLogWriter w(path, {{"food", "potato"}, {"knife", "serrated"}});
    ASSERT_TRUE(cell.sequencer().request_home());
    auto run = [&] {
      bool started = false;
      for (int k = 0; k < 6000; ++k) {
        const auto& o = cell.rt_tick();
        w.write(sim::log_record(o, cell.time_s()));
        started = started ||
                  !(o.seq.phase == common::Phase::kIdle || o.seq.phase == common::Phase::kDone);
        if (started && (o.seq.phase == common::Phase::kIdle || o.seq.phase == common::Phase::kDone))
          return;
      }
      FAIL() << "the request did not settle";
    };
    run();
    control::SetPointSource src;
    src.fixed = {-30.0, 0.0};
    src.policy = schedule_policy;
    src.ctx = &calls;
    ASSERT_TRUE(cell.sequencer().request_cut(1, src));
    run();
  }
  ASSERT_GT(calls, 20);
  const auto rep = replay::replay_session(path, test::config());
  EXPECT_FALSE(rep.diverged()) << (rep.divergences.empty() ? "" : rep.divergences[0].what);
  EXPECT_EQ(rep.target_mismatches, 0U);
  EXPECT_EQ(rep.command_mismatches, 0U);
  ASSERT_EQ(rep.requests.size(), 2U);
  EXPECT_THAT(rep.requests[1], ::testing::HasSubstr("recorded set-points"));
  ASSERT_EQ(rep.slices.size(), 1U);
  EXPECT_DOUBLE_EQ(rep.slices[0].replayed.reward, rep.slices[0].recorded.reward);

  // The log's set-points did change within the slice: a replay at the first row's set-points
  // (what it did before) would have diverged at the first policy tick.
  log::SessionLogReader rd(path);
  log::LogRecord r;
  std::set<std::pair<double, double>> seen;
  while (rd.next(r)) {
    if (r.phase == common::Phase::kCutting) seen.insert({r.target_fz_n, r.target_vs_mps});
  }
  EXPECT_GE(seen.size(), 4U);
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

// ---- robocut-replay --ft: a recorded force stream with its motion (replay/ft_replay.hpp)

namespace {

std::string ft_temp(const std::string& name) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("robocut_ft_replay_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

// A 4 s cut recorded by another lab's ROS bag: F/T at about 200 Hz with jitter (sensor frame,
// z down along the tool), nothing for 1 s, then -10 N (task frame) while the knife descends
// 2 cm in 2 s, then lifted; the pose topic at 100 Hz starts 0.25 s before the F/T topic.
void write_cut(const std::string& ft, const std::string& pose, bool plain_pose) {
  const std::int64_t t0 = 1'589'000'000'000'000'000LL;
  auto z_at = [](double t) {
    return t < 1 ? 0.05 : (t < 3 ? 0.05 - 0.01 * (t - 1) : 0.03 + 0.01 * (t - 3));
  };
  {
    std::ofstream f(ft);
    f << "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.wrench.force.x,"
         "field.wrench.force.y,field.wrench.force.z,field.wrench.torque.x,field.wrench.torque.y,"
         "field.wrench.torque.z\n";
    common::Rng rng(3);
    double t = 0;
    int i = 0;
    while (t < 4.0) {
      const double push = t >= 1 && t < 3 ? 10.0 : 0.0;
      // Sensor frame (R_bs = Rx(180)): task Fz = sensor Fz, task Fx = -sensor Fx. Offset 1.5 N.
      f << t0 + static_cast<std::int64_t>(t * 1e9) << ',' << i << ','
        << t0 + static_cast<std::int64_t>(t * 1e9) << ",ft," << -0.5 * push / 10 << ",0,"
        << 1.5 - push << ",0,0,0\n";
      if (i == 50) f << "1,2,3\n";  // malformed
      t += 0.005 + rng.uniform(-0.0015, 0.0015);
      ++i;
    }
  }
  std::ofstream p(pose);
  if (plain_pose) {
    p << "t,x,y,z\n";
    for (int k = 0; k <= 400; ++k) p << k * 0.01 << ",0.1,-0.4," << z_at(k * 0.01) << "\n";
  } else {
    p << "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.pose.position.x,"
         "field.pose.position.y,field.pose.position.z,field.pose.orientation.x,"
         "field.pose.orientation.y,field.pose.orientation.z,field.pose.orientation.w\n";
    for (int k = -25; k <= 400; ++k) {
      const double t = k * 0.01;
      p << t0 + static_cast<std::int64_t>(std::llround(t * 1e9)) << ',' << k << ','
        << t0 + static_cast<std::int64_t>(std::llround(t * 1e9)) << ",base,0.1,-0.4,"
        << z_at(std::max(0.0, t)) << ",0,0,0,1\n";
    }
  }
}

}  // namespace

TEST(FtReplay, ARosCutWithItsPoseGivesTheContactTheEnergyAndTheMetrics) {
  for (const bool plain : {false, true}) {
    const std::string ft = ft_temp("cut_ft.csv"), pose = ft_temp("cut_pose.csv");
    write_cut(ft, pose, plain);
    const auto r = replay::replay_ft(ft, pose, test::config());
    EXPECT_EQ(r.ft_format, "ros-wrenchstamped");
    EXPECT_EQ(r.pose_format, plain ? "plain" : "ros-posestamped");
    EXPECT_EQ(r.ft_rejected_rows, 1U);
    EXPECT_NEAR(r.ft_rate_hz, 200, 10);
    EXPECT_EQ(r.ticks, static_cast<std::uint64_t>(std::floor(r.span_s / 0.01)) + 1);
    ASSERT_EQ(r.cuts.size(), 1U);
    const auto& c = r.cuts[0];
    EXPECT_NEAR(c.start_s, 1.0, 0.03);  // the filter's lag, a tick
    EXPECT_NEAR(c.end_s, 3.0, 0.03);
    EXPECT_NEAR(c.mean_fz_n, -10.0, 0.5);  // tared: the 1.5 N offset is gone
    ASSERT_TRUE(r.have_motion);
    EXPECT_NEAR(c.metrics.depth_m, 0.02, 0.001);
    EXPECT_NEAR(c.metrics.energy_j, 0.2, 0.015);  // 10 N over 2 cm
    EXPECT_NEAR(c.metrics.time_s, 2.0, 0.05);
    EXPECT_GT(c.metrics.steps, 15);
    EXPECT_EQ(r.ticks_without_pose, 0U) << (plain ? "plain" : "ros");
  }
}

TEST(FtReplay, AForceStreamWithoutMotionGivesForcesButNoMetrics) {
  const std::string ft = ft_temp("alone_ft.csv"), pose = ft_temp("alone_pose.csv");
  write_cut(ft, pose, false);
  const auto r = replay::replay_ft(ft, "", test::config());
  EXPECT_FALSE(r.have_motion);
  ASSERT_EQ(r.cuts.size(), 1U);
  EXPECT_NEAR(r.peak_fz_n, 10.0, 0.8);  // the filter overshoots a step by a few per cent
  EXPECT_EQ(r.cuts[0].metrics.steps, 0);
}

TEST(FtReplay, ASessionLogThroughFtGivesOneCutPerSliceWithTheSlicesDescent) {
  const std::string log = ROBOCUT_SOURCE_DIR "/tests/data/sessions/tofu_fruit_saw.csv";
  const auto r = replay::replay_ft(log, "", test::config());
  EXPECT_EQ(r.ft_format, "robocut-session");
  EXPECT_TRUE(r.have_motion);  // the log's own TCP pose
  // Short contacts that are not cuts: the tare transient, the drag on the way up when the
  // noise lets it pass the threshold.
  EXPECT_LE(r.touches, 2U);
  const auto cfg = test::config();
  const auto recorded = learn::metrics_from_log(log, learn::RewardParams::from_config(cfg));
  ASSERT_EQ(recorded.size(), 2U);
  ASSERT_EQ(r.cuts.size(), recorded.size());
  for (std::size_t i = 0; i < r.cuts.size(); ++i) {
    // Contact-delimited cuts against the sequencer's cutting phase: the contact contains the
    // phase but for a millimetre or two at its start. Both look for the same 0.5 N, and tofu
    // resists 0.4-0.6 N on the approach, so either may see it first (the sequencer, with a fresh
    // baseline on every descent since 2026-12-25, saw it 1.1 mm before the F/T replay on this
    // recording), and it ends when the knife leaves the board (within 0.5 s). What the contact
    // adds is the same descent seen from both sides: no more depth than the knife can travel in
    // the added time, and no more time than the added depth at the approach speed plus the end.
    const double extra_depth = r.cuts[i].metrics.depth_m - recorded[i].depth_m;
    const double extra_time = r.cuts[i].metrics.time_s - recorded[i].time_s;
    EXPECT_GE(extra_depth, -0.002) << i;
    EXPECT_GE(extra_time, -0.05) << i;
    EXPECT_LE(extra_depth, std::max(extra_time, 0.0) * cfg.control.max_speed_z_mps + 0.001) << i;
    EXPECT_LE(extra_time, std::max(extra_depth, 0.0) / cfg.control.approach_speed_mps + 0.5) << i;
  }
}

TEST(FtReplay, RefusesFilesWithNoUsableRowsNamingThem) {
  const std::string ft = ft_temp("bad_ft.csv"), pose = ft_temp("bad_pose.csv");
  {
    std::ofstream f(ft);
    f << "%time,field.header.stamp,field.wrench.force.x,field.wrench.force.y,field.wrench.force.z,"
         "field.wrench.torque.x,field.wrench.torque.y,field.wrench.torque.z\n1,2,3\nx,y,z\n";
  }
  try {
    (void)replay::replay_ft(ft, "", test::config());
    FAIL() << "accepted";
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("0 usable F/T rows (2 malformed"));
  }
  const std::string good = ft_temp("good_ft.csv");
  write_cut(good, pose, true);
  {
    std::ofstream p(pose);
    p << "t,x,y,z\n0,nan,0,0\n";
  }
  try {
    (void)replay::replay_ft(good, pose, test::config());
    FAIL() << "accepted";
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("0 usable pose rows (1 malformed"));
  }
  {
    std::ofstream p(pose);
    p << "time;x;y;z\n";
  }
  EXPECT_THROW((void)replay::replay_ft(good, pose, test::config()), FormatError);
}

TEST(FtReplay, ARosPoseHeaderWithoutAStampColumnIsRefusedNotReadBeforeItsFields) {
  // Found by recorded_csv_fuzz: "%time" only as the start of a longer name, no
  // field.header.stamp: the stamp's column index was -1 and every row was read out of bounds.
  const std::string pose = ft_temp("nostamp_pose.csv");
  {
    std::ofstream p(pose);
    p << "%time3,field.header.seq,field.pose.position.x,field.pose.position.y,"
         "field.pose.position.z\n1,1,0.1,0.2,0.3\n2,2,0.1,0.2,0.29\n";
  }
  try {
    (void)replay::PoseTrack::load(pose);
    FAIL() << "accepted";
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("neither field.header.stamp nor a %time column"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr(pose + ":1:"));
  }
}
