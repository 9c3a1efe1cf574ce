// A recorded F/T file as the daemon's sensor: the player sends every usable sample in order at
// its recorded (irregular) time, counts what it could not use and the recording's gaps, loops
// with sequence numbers that keep counting, and refuses a file with nothing to play. The waits
// are on the player's counters (it plays in real time); the assertions are on counts and values.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/random.hpp"
#include "robocut/ft/file_player.hpp"
#include "robocut/ft/source_factory.hpp"

using namespace robocut;
using ::testing::HasSubstr;

namespace {

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("robocut_file_player_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

const char* kRosHeader =
    "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.wrench.force.x,"
    "field.wrench.force.y,field.wrench.force.z,field.wrench.torque.x,field.wrench.torque.y,"
    "field.wrench.torque.z";

// `n` samples at about 200 Hz with +-1.5 ms jitter (seeded), Fz = -(sample index), one 60 ms gap
// after sample 100, and three malformed rows plus one out of order row mixed in.
std::string ros_file(const std::string& name, int n, bool faults) {
  const std::string p = temp_path(name);
  std::ofstream f(p);
  f << kRosHeader << "\n";
  common::Rng rng(7);
  std::int64_t t = 1'589'000'000'000'000'000LL;
  for (int i = 0; i < n; ++i) {
    t += 5'000'000 + static_cast<std::int64_t>(rng.uniform(-1.5e6, 1.5e6));
    if (faults && i == 100) t += 60'000'000;
    f << t + 300 << ',' << i << ',' << t << ",ft_sensor,0.1," << 0.2 << ',' << -double(i)
      << ",0,0,0\n";
    if (faults && i == 20) f << t << ',' << i << ',' << t << ",ft_sensor,0.1,0.2\n";  // short
    if (faults && i == 40) f << t << ',' << i << ',' << t << ",ft_sensor,nan,0,0,0,0,0\n";
    if (faults && i == 60) f << t << ',' << i << ',' << t << ",ft_sensor,x,0,0,0,0,0\n";
    if (faults && i == 80) f << t << ',' << i << ',' << t - 9'000'000 << ",ft_sensor,0,0,0,0,0,0\n";
  }
  return p;
}

// Waits for a condition the player's thread makes true; bounded so a broken player fails.
template <typename F>
bool wait_for(F&& done, double max_s = 20) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(max_s);
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

}  // namespace

TEST(FilePlayer, PlaysEveryUsableSampleOfARosFileInOrderAndCountsTheRest) {
  auto rec = ft::RecordedWrenches::load(ros_file("irregular.csv", 300, true));
  EXPECT_EQ(rec.format, "ros-wrenchstamped");
  EXPECT_EQ(rec.rejected_rows, 3U);
  EXPECT_EQ(rec.out_of_order, 1U);
  ASSERT_EQ(rec.samples.size(), 300U);
  const auto timing = ft::RecordingTiming::of(rec);
  EXPECT_EQ(timing.gaps, 1U);
  EXPECT_NEAR(timing.median_dt_s, 0.005, 0.0005);
  std::vector<common::TimeNs> due;  // file times from the first sample
  for (const auto& x : rec.samples) due.push_back(x.t_ns - rec.samples.front().t_ns);
  ft::FilePlayerSource src(std::move(rec), false);
  common::MonotonicClock clock;
  const common::TimeNs before = clock.now_ns();
  src.start();
  std::vector<ft::FtSample> got;
  ASSERT_TRUE(wait_for([&] {
    ft::FtSample s;
    while (src.rt_next(s)) got.push_back(s);
    return src.finished() && got.size() >= 300;
  }));
  ASSERT_EQ(got.size(), 300U);
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i].sequence, i + 1);
    ASSERT_DOUBLE_EQ(got[i].raw[2], -static_cast<double>(i));  // in file order, none skipped
    if (i > 0) {
      ASSERT_GE(got[i].t_ns, got[i - 1].t_ns);  // host stamps, increasing
    }
  }
  // Never sent before its recorded time (the 60 ms gap before sample 100 included).
  for (std::size_t i = 0; i < got.size(); ++i) ASSERT_GE(got[i].t_ns - before, due[i]) << i;
  EXPECT_GT(due[100] - due[99], 50'000'000);
  const auto st = src.stats();
  EXPECT_EQ(st.received, 300U);
  EXPECT_EQ(st.rejected, 3U);
  EXPECT_EQ(st.reordered, 1U);
  EXPECT_EQ(st.lost, 1U);  // the gap
  EXPECT_GE(st.rate_estimates, 1U);
  // Stopped at the end: nothing more arrives, as from a sensor that stopped sending.
  ft::FtSample s;
  EXPECT_FALSE(src.rt_next(s));
  src.stop();
}

TEST(FilePlayer, LoopsWithSequenceNumbersThatKeepCounting) {
  auto rec = ft::RecordedWrenches::load(ros_file("loop.csv", 40, false));
  ft::FilePlayerSource src(std::move(rec), true);
  src.start();
  std::vector<ft::FtSample> got;
  ASSERT_TRUE(wait_for([&] {
    ft::FtSample s;
    while (src.rt_next(s)) got.push_back(s);
    return got.size() >= 100;
  }));
  src.stop();
  EXPECT_GE(src.laps(), 2U);
  EXPECT_FALSE(src.finished());
  for (std::size_t i = 0; i < 100; ++i) {
    ASSERT_EQ(got[i].sequence, i + 1);
    ASSERT_DOUBLE_EQ(got[i].raw[2], -static_cast<double>(i % 40));
  }
}

TEST(FilePlayer, TaresOverTheNextSamplesLikeEverySource) {
  auto rec = ft::RecordedWrenches::load(ros_file("tare.csv", 40, false));
  ft::FilePlayerSource src(std::move(rec), true);
  src.tare(40);  // one whole lap: Fz 0 .. -39, mean -19.5
  src.start();
  ASSERT_TRUE(wait_for([&] { return src.stats().tares >= 1; }));
  ft::FtSample s;
  std::vector<ft::FtSample> got;
  ASSERT_TRUE(wait_for([&] {
    while (src.rt_next(s)) got.push_back(s);
    return got.size() >= 80;
  }));
  src.stop();
  const auto& last = got.back();
  EXPECT_NEAR(last.comp[2], last.raw[2] + 19.5, 1e-9);
}

TEST(FilePlayer, RefusesARecordingWithNoUsableRows) {
  const std::string p = temp_path("empty.csv");
  {
    std::ofstream f(p);
    f << kRosHeader << "\n1,2,3,frame,a,b,c,d,e,f\n1,2\n";
  }
  auto rec = ft::RecordedWrenches::load(p);
  EXPECT_EQ(rec.rejected_rows, 2U);
  try {
    ft::FilePlayerSource src(std::move(rec), false);
    FAIL() << "a file without usable rows was accepted";
  } catch (const FormatError& e) {
    EXPECT_THAT(e.what(), HasSubstr("0 usable samples (2 rows rejected"));
  }
}

TEST(FilePlayer, TheSourceFactoryBuildsItForTransportFile) {
  common::SensorConfig sc;
  sc.transport = "file";
  sc.file.path = ros_file("factory.csv", 20, false);
  sc.file.end = "stop";
  auto src = ft::make_wrench_source(sc);
  EXPECT_NEAR(src->rate_hz(), 200.0, 20.0);  // the recording's own rate before it plays
  src->start();
  ASSERT_TRUE(wait_for([&] { return src->stats().received >= 20; }));
  src->stop();
  sc.file.path = temp_path("no_such_file.csv");
  EXPECT_THROW(ft::make_wrench_source(sc), IoError);
}
