// The human rig on rendered data: a tag drawn with perspective, blur and noise, a simulated
// robot log for the calibration, a synthetic F/T log with a tap (docs/human-evaluation.md).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>
#include <set>
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/human/calibration.hpp"
#include "robocut/human/render.hpp"
#include "robocut/human/session.hpp"
#include "robocut/human/tracking.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/sim/netft_server.hpp"

using namespace robocut;
using namespace robocut::human;

namespace {

// A fresh directory per test, removed afterwards.
struct TempDir {
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ =
        ::testing::TempDir() + "/robocut-human-" + info->name() + "-" + std::to_string(::getpid());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  ~TempDir() { std::filesystem::remove_all(dir_); }
  [[nodiscard]] const std::string& path() const { return dir_; }
  std::string dir_;
};

// Rendered frames of a tip path, one per entry, as a FrameSource.
class RenderedFrames final : public FrameSource {
 public:
  RenderedFrames(const RigRenderer& rr, std::vector<Eigen::Vector2d> path, double fps, double blur,
                 double noise, unsigned seed)
      : rr_(rr), path_(std::move(path)), fps_(fps), blur_(blur), noise_(noise), rng_(seed) {}
  bool next(Frame& out) override {
    if (i_ >= path_.size()) return false;
    out.index = static_cast<int>(i_);
    out.t_s = static_cast<double>(i_) / fps_;
    out.gray = blank_.count(i_)
                   ? cv::Mat(rr_.render(path_[i_].x(), path_[i_].y(), 0, 0, rng_).size(), CV_8UC1,
                             cv::Scalar(90))
                   : rr_.render(path_[i_].x(), path_[i_].y(), blur_, noise_, rng_);
    ++i_;
    return true;
  }
  [[nodiscard]] double fps() const override { return fps_; }
  [[nodiscard]] int count() const override { return static_cast<int>(path_.size()); }
  [[nodiscard]] std::string describe() const override { return "rendered"; }
  std::set<std::size_t> blank_;  // frames drawn without the knife

 private:
  const RigRenderer& rr_;
  std::vector<Eigen::Vector2d> path_;
  double fps_, blur_, noise_;
  std::mt19937 rng_;
  std::size_t i_ = 0;
};

RenderCamera camera(double tilt_deg) {
  RenderCamera c;  // 640 x 480, f = 900 px, 0.45 m: 0.5 mm per pixel on the knife plane
  c.tilt_deg = tilt_deg;
  return c;
}

// The calibration motion: a 3 x 3 grid 40 mm apart, 0.5 s moves and 0.8 s holds, at `dt`.
std::vector<std::array<double, 3>> grid_motion(double dt) {
  std::vector<std::array<double, 3>> m;  // t, x, z
  double t = 0, x = -0.04, z = 0.0;
  auto hold = [&](double d) {
    for (double s = 0; s < d; s += dt) m.push_back({t += dt, x, z});
  };
  auto move = [&](double x1, double z1) {
    const double x0 = x, z0 = z;
    const int n = static_cast<int>(std::lround(0.5 / dt));  // ends on the target
    for (int k = 1; k <= n; ++k) {
      const double a = 0.5 - 0.5 * std::cos(M_PI * k / n);
      x = x0 + a * (x1 - x0);
      z = z0 + a * (z1 - z0);
      m.push_back({t += dt, x, z});
    }
  };
  hold(0.8);
  for (double zz : {0.0, 0.03, 0.06}) {
    for (double xx : {-0.04, 0.0, 0.04}) {
      if (zz == 0.0 && xx == -0.04) continue;
      move(xx, zz);
      hold(0.8);
    }
  }
  return m;
}

// A calibration made the way the rig makes it: the robot's log, the rendered video, calibrate().
PlaneCalibration calibrate_rendered(const RigRenderer& rr, const RenderCamera& cam,
                                    const std::string& dir, bool give_intrinsics) {
  const auto robot = grid_motion(0.01);
  log::Metadata meta;
  log::add_standard_metadata(meta);
  const std::string robot_log = dir + "/robot.csv";
  {
    log::SessionLogWriter w(robot_log, meta);
    for (const auto& [t, x, z] : robot) {
      log::LogRecord r;
      r.t_s = t;
      r.tcp_pose[0] = x;
      r.tcp_pose[2] = z;
      w.write(r);
    }
  }
  // The camera runs at 10 fps and started 0.4 s before the robot log.
  std::vector<Eigen::Vector2d> path;
  const auto motion = grid_motion(1.0 / 10.0);
  for (int i = 0; i < 4; ++i) path.emplace_back(motion.front()[1], motion.front()[2]);
  for (const auto& [t, x, z] : motion) path.emplace_back(x, z);
  RenderedFrames frames(rr, path, 10.0, 0.8, 3.0, 7);
  TagDetector det({});
  const Track t = track_frames(frames, det);
  CalibrationOptions o;
  if (give_intrinsics) o.camera = cam.intrinsics();
  return calibrate(t, robot_log, o);
}

}  // namespace

TEST(HumanTracking, FollowsARenderedKnifeWithinOneMillimetreRmsAtTheWorkingDistance) {
  TempDir dir;
  const auto cam = camera(10.0);
  const RigRenderer rr(cam, RenderTag{});
  const auto calib = calibrate_rendered(rr, cam, dir.path(), false);
  // A slice: sawing +-15 mm at 1 Hz while descending 35 mm, 30 fps.
  std::vector<Eigen::Vector2d> path;
  for (int i = 0; i < 75; ++i) {
    const double t = i / 30.0;
    path.emplace_back(0.015 * std::sin(2 * M_PI * t), 0.035 - 0.014 * t);
  }
  RenderedFrames frames(rr, path, 30.0, 0.8, 3.0, 11);
  TagDetector det({});
  const Track t = track_frames(frames, det, &calib);
  ASSERT_EQ(t.detected(), 75);
  double ss = 0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    ss += std::pow(t.points[i].x_m - path[i].x(), 2) + std::pow(t.points[i].z_m - path[i].y(), 2);
  }
  const double rms_mm = std::sqrt(ss / static_cast<double>(path.size())) * 1e3;
  EXPECT_LT(rms_mm, 1.0);
  RecordProperty("rms_mm", std::to_string(rms_mm));
}

TEST(HumanTracking, ReportsFramesWithoutATagInsteadOfInterpolatingThem) {
  const auto cam = camera(0.0);
  const RigRenderer rr(cam, RenderTag{});
  std::vector<Eigen::Vector2d> path(10, Eigen::Vector2d(0.0, 0.02));
  RenderedFrames frames(rr, path, 30.0, 0.5, 2.0, 3);
  frames.blank_ = {3, 4, 5, 8};
  TagDetector det({});
  const Track t = track_frames(frames, det);
  EXPECT_EQ(t.detected(), 6);
  const auto runs = t.missing_runs();
  ASSERT_EQ(runs.size(), 2U);
  EXPECT_EQ(runs[0], std::make_pair(3, 5));
  EXPECT_EQ(runs[1], std::make_pair(8, 8));
  EXPECT_FALSE(t.points[4].detected);
  // The CSV leaves the missing frames empty.
  const std::string csv = track_csv(t);
  EXPECT_NE(csv.find("\n4,0.133333333,0,,,,,\n"), std::string::npos) << csv;
}

TEST(HumanTracking, RefusesAnUnknownTagFamilyOrIdNamingTheKnownOnes) {
  TagDetectorOptions o;
  o.family = "tag99h1";
  try {
    TagDetector d(o);
    FAIL() << "no throw";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("tag36h11"), std::string::npos) << e.what();
  }
  o.family = "tag16h5";
  o.tag_id = 500;
  EXPECT_THROW(TagDetector{o}, UsageError);
}

TEST(HumanTracking, RefusesAnUnreadableVideoAndAFolderWithoutARate) {
  TempDir dir;
  const std::string bad = dir.path() + "/session.mp4";
  std::ofstream(bad) << "this is not a video\n";
  try {
    open_frames(bad)->fps();
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
  EXPECT_THROW(open_frames(dir.path() + "/missing.mp4"), IoError);
  std::filesystem::create_directories(dir.path() + "/frames");
  EXPECT_THROW(open_frames(dir.path() + "/frames"), UsageError);     // no --fps
  EXPECT_THROW(open_frames(dir.path() + "/frames", 30.0), IoError);  // no frames in it
}

TEST(HumanCalibration, RecoversAKnownScaleWithinHalfAPercent) {
  TempDir dir;
  const auto cam = camera(0.0);
  const RigRenderer rr(cam, RenderTag{});
  const auto c = calibrate_rendered(rr, cam, dir.path(), false);
  const double truth = cam.distance_m / cam.fx * 1e3;  // mm per pixel, fronto-parallel
  EXPECT_EQ(c.points, 9);
  EXPECT_NEAR(c.centre_mm_per_px_x / truth, 1.0, 0.005);
  EXPECT_NEAR(c.centre_mm_per_px_z / truth, 1.0, 0.005);
  EXPECT_NEAR(std::abs(c.sx_m_per_px) * 1e3 / truth, 1.0, 0.005);  // the paper's model
  EXPECT_NEAR(std::abs(c.sz_m_per_px) * 1e3 / truth, 1.0, 0.005);
  EXPECT_LT(c.rms_mm, 0.2);
}

TEST(HumanCalibration, RecoversAKnownCameraTiltAndDistance) {
  TempDir dir;
  const auto cam = camera(12.0);
  const RigRenderer rr(cam, RenderTag{});
  const auto c = calibrate_rendered(rr, cam, dir.path(), true);
  ASSERT_TRUE(c.tilt_deg.has_value());
  EXPECT_NEAR(*c.tilt_deg, 12.0, 0.5);
  // The perpendicular distance from the camera to the knife plane (D along the optical axis).
  const double perpendicular = cam.distance_m * std::cos(12.0 * M_PI / 180.0);
  EXPECT_NEAR(*c.distance_m, perpendicular, 0.01 * perpendicular);
  // With tilt the homography fits where the per-axis scale cannot.
  EXPECT_LT(c.rms_mm, 0.2);
  EXPECT_GT(c.scale_rms_mm, 2 * c.rms_mm);
}

TEST(HumanCalibration, RefusesARecordingWithoutMotion) {
  TempDir dir;
  const std::string robot_log = dir.path() + "/still.csv";
  {
    log::Metadata meta;
    log::add_standard_metadata(meta);
    log::SessionLogWriter w(robot_log, meta);
    for (int i = 0; i < 500; ++i) {
      log::LogRecord r;
      r.t_s = i * 0.01;
      r.tcp_pose[0] = 0.1;
      r.tcp_pose[2] = 0.02;
      w.write(r);
    }
  }
  const RigRenderer rr(camera(0), RenderTag{});
  RenderedFrames frames(rr, std::vector<Eigen::Vector2d>(30, {0.1, 0.02}), 15.0, 0.5, 2.0, 5);
  TagDetector det({});
  const Track t = track_frames(frames, det);
  try {
    calibrate(t, robot_log, {});
    FAIL() << "no throw";
  } catch (const InsufficientDataError& e) {
    EXPECT_NE(std::string(e.what()).find("without motion"), std::string::npos) << e.what();
  }
}

TEST(HumanCalibration, RefusesAVideoInWhichNoTagWasSeen) {
  TempDir dir;
  const RigRenderer rr(camera(0), RenderTag{});
  RenderedFrames frames(rr, std::vector<Eigen::Vector2d>(5, {0.0, 0.02}), 15.0, 0.5, 2.0, 5);
  frames.blank_ = {0, 1, 2, 3, 4};
  TagDetector det({});
  const Track t = track_frames(frames, det);
  try {
    calibrate(t, dir.path() + "/unused.csv", {});
    FAIL() << "no throw";
  } catch (const InsufficientDataError& e) {
    EXPECT_NE(std::string(e.what()).find("no tag detected"), std::string::npos) << e.what();
  }
}

TEST(HumanCalibration, FileRoundTripsAndACorruptOneIsRefusedByKey) {
  TempDir dir;
  std::vector<PlanePoint> pts;
  for (double x : {-0.04, 0.0, 0.04})
    for (double z : {0.0, 0.03, 0.06}) pts.push_back({320 + x * 2000, 240 - z * 2000, x, z});
  const auto c = fit_calibration(pts, {});
  const std::string path = dir.path() + "/calib.json";
  save_calibration(path, c);
  const auto back = load_calibration(path);
  EXPECT_NEAR((back.to_plane(400, 200) - c.to_plane(400, 200)).norm(), 0.0, 1e-12);
  std::string text = common::read_file(path);
  const auto at = text.find("\"x_m_per_px\"");
  ASSERT_NE(at, std::string::npos);
  text.replace(text.find(':', at) + 1, 1, " \"oops\", \"was\":");
  std::ofstream(path) << text;
  try {
    load_calibration(path);
    FAIL() << "no throw";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("scale.x_m_per_px"), std::string::npos) << e.what();
  }
  std::ofstream(path) << "{\"format\": \"robocut-human-calib/1\", \"model\": ";
  EXPECT_THROW(load_calibration(path), FormatError);
}

namespace {

// A calibrated track (metres) of a person's session at `fps`: hold, a tap on the board at
// t_tap, then one slice of a cucumber-sized food from 40 mm at 2 cm/s.
Track synthetic_track(double fps, double t_tap, double& slice_contact) {
  Track t;
  t.source = "synthetic";
  t.fps = fps;
  t.calibrated = true;
  const double v_tap = 0.3, z_hold = 0.06, t_down = t_tap - z_hold / v_tap;
  const double t_lift = t_tap + 0.5, t_above = t_lift + 0.5;  // lifted to 50 mm
  slice_contact = t_above + 0.5 + 0.010 / 0.02;               // 50 -> 40 mm at 2 cm/s
  const double t_end = slice_contact + 0.040 / 0.02 + 1.0;
  for (int i = 0; i / fps < t_end; ++i) {
    const double s = i / fps;
    double z = z_hold;
    if (s >= t_down && s < t_tap) z = z_hold - v_tap * (s - t_down);
    if (s >= t_tap && s < t_lift) z = 0;
    if (s >= t_lift && s < t_above) z = 0.05 * (s - t_lift) / 0.5;
    if (s >= t_above) z = std::max(0.0, 0.05 - 0.02 * std::max(0.0, s - t_above - 0.5));
    TrackPoint p;
    p.frame = i;
    p.t_s = s;
    p.detected = true;
    p.x_m = 0.01;
    p.z_m = z;
    t.points.push_back(p);
  }
  return t;
}

FtTrace synthetic_ft(double rate, double offset, double t_tap, double contact, double t_end) {
  FtTrace f;
  for (int i = 0; i / rate < t_end + offset; ++i) {
    const double tf = i / rate, tv = tf - offset;
    double fz = -0.3;
    if (tv >= t_tap && tv < t_tap + 0.02) fz = -25.0;
    if (tv >= contact && tv < contact + 2.0) fz = -10.0;        // the food, down to the board
    if (tv >= contact + 2.0 && tv < contact + 2.3) fz = -14.0;  // pressed on the board
    f.t.push_back(tf);
    f.fx.push_back(0.0);
    f.fz.push_back(fz);
  }
  return f;
}

}  // namespace

TEST(HumanSync, RecoversAKnownOffsetWithinOneFrame) {
  for (double offset : {3.217, -0.731}) {
    double contact = 0;
    const Track t = synthetic_track(30.0, 1.2345, contact);
    const FtTrace f = synthetic_ft(1000.0, offset + 1.0, 1.2345, contact, t.points.back().t_s);
    // The log above starts `offset + 1` s before the video.
    const double found = find_tap_ft(f, {}) - find_tap_track(t, {});
    EXPECT_NEAR(found, offset + 1.0, 1.0 / 30.0) << offset;
  }
}

TEST(HumanSync, SaysSoWhenThereIsNoTap) {
  FtTrace f;
  for (int i = 0; i < 1000; ++i) {
    f.t.push_back(i * 0.001);
    f.fx.push_back(0);
    f.fz.push_back(i > 300 ? -12.0 : 0.0);  // one long press: not a tap
  }
  try {
    find_tap_ft(f, {});
    FAIL() << "no throw";
  } catch (const InsufficientDataError& e) {
    EXPECT_NE(std::string(e.what()).find("--offset-s"), std::string::npos) << e.what();
  }
}

TEST(HumanEvaluate, MatchesTheMetricsComputedByHand) {
  double contact = 0;
  const Track t = synthetic_track(50.0, 1.0, contact);
  const FtTrace f = synthetic_ft(1000.0, 2.5, 1.0, contact, t.points.back().t_s);
  EvalOptions o;
  o.diameter_m = 0.04;
  const auto s = evaluate(t, f, o);
  EXPECT_EQ(s.offset_source, "tap");
  EXPECT_NEAR(s.offset_s, 2.5, 1.0 / 50.0);
  ASSERT_EQ(s.slices.size(), 1U);  // the tap is not a slice
  const auto& m = s.slices[0].m;
  ASSERT_TRUE(s.slices[0].measured);
  // By hand: contact at 40 mm, the slice ends 1 mm above the board (board_tol_m).
  const double depth = 0.039, time = depth / 0.02;             // 1.95 s
  const double energy = 10.0 * depth;                          // |E^z| = 0.39 J, E^x = 0
  const double steps = std::floor(time / 0.1 + 1e-9) + 1;      // 10-row steps at 100 Hz
  const double r = (-10.0 * energy + 1000.0 * depth) / steps;  // K_e 10, K_z 1000
  EXPECT_NEAR(m.depth_m, depth, 0.0005);
  EXPECT_NEAR(m.time_s, time, 0.03);
  EXPECT_NEAR(m.energy_j / energy, 1.0, 0.03);
  EXPECT_NEAR(m.reward / r, 1.0, 0.03);
  EXPECT_NEAR(m.ce / ((depth * 100 / time) / energy), 1.0, 0.03);
  EXPECT_NEAR(m.cr_cm_s / (4.0 / time), 1.0, 0.03);
  // The results file carries them for robocut-eval paper --human.
  const auto j =
      results_json(nullptr, s, "cucumber", "synthetic", nlohmann::json::object(), "test");
  EXPECT_EQ(j["format"], "robocut-human-results/1");
  EXPECT_NEAR(j["foods"]["cucumber"]["r"].get<double>(), m.reward, 1e-12);
  EXPECT_EQ(j["foods"]["cucumber"]["slices"], 1);
  // Appending a second session pools both.
  const auto j2 = results_json(j, s, "cucumber", "other", nlohmann::json::object(), "test");
  EXPECT_EQ(j2["sessions"].size(), 2U);
  EXPECT_EQ(j2["foods"]["cucumber"]["slices"], 2);
  EXPECT_EQ(j2["foods"]["cucumber"]["subjects"], 2);
}

TEST(HumanEvaluate, DoesNotMeasureASliceWhileTheTagWasLost) {
  double contact = 0;
  Track t = synthetic_track(50.0, 1.0, contact);
  for (auto& p : t.points)
    if (p.t_s > contact + 0.5 && p.t_s < contact + 1.0) p.detected = false;
  const FtTrace f = synthetic_ft(1000.0, 2.5, 1.0, contact, t.points.back().t_s);
  EvalOptions o;
  o.diameter_m = 0.04;
  const auto s = evaluate(t, f, o);
  ASSERT_EQ(s.slices.size(), 1U);
  EXPECT_FALSE(s.slices[0].measured);
  EXPECT_NE(s.slices[0].excluded.find("lost"), std::string::npos);
}

TEST(HumanRecord, WritesEverySampleOfTheSimulatedSensorWithItsStamps) {
  TempDir dir;
  sim::NetFtServerOptions so;
  so.rate_hz = 1000;
  std::atomic<int> k{0};
  sim::NetFtServer server(so, [&](std::int32_t c[6]) {
    const int n = k.fetch_add(1);
    for (int i = 0; i < 6; ++i) c[i] = 1'000'000 * (i + 1) + n;
  });
  server.start();
  common::SensorConfig sc;
  sc.transport = "netft_udp";
  sc.netft.port = server.port();
  sc.netft.calibration = "config";
  RecordOptions ro;
  ro.max_samples = 500;
  std::atomic<bool> stop{false};
  const std::string out = dir.path() + "/handle.csv";
  const auto st = record_ft(sc, out, ro, stop);
  EXPECT_EQ(st.samples, 500U);
  log::SessionLogReader reader(out);
  EXPECT_EQ(reader.metadata().at("source"), "robocut-human record");
  EXPECT_EQ(reader.metadata().at("tare"), "none");
  log::LogRecord r;
  int rows = 0;
  double prev = -1;
  while (reader.next(r)) {
    EXPECT_GT(r.t_s, prev);  // the sensor's counter: never two samples at one time
    prev = r.t_s;
    EXPECT_NEAR(r.wrench[2], 3.0, 0.01);  // 3e6 counts at 1e6 counts/N (+ a count per sample)
    ++rows;
  }
  EXPECT_EQ(rows, 500);
  const auto ft = load_ft(out);
  EXPECT_EQ(ft.t.size(), 500U);
}

TEST(HumanRecord, SaysWhatToCheckWhenTheSensorIsSilent) {
  TempDir dir;
  common::SensorConfig sc;
  sc.transport = "netft_udp";
  sc.netft.port = 9;  // discard: nothing answers
  sc.netft.calibration = "config";
  RecordOptions ro;
  ro.no_data_timeout_s = 0.3;
  std::atomic<bool> stop{false};
  const std::string out = dir.path() + "/none.csv";
  try {
    record_ft(sc, out, ro, stop);
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("robocutd"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(out));  // nothing half-written
}

TEST(HumanRecord, ACanSensorWithoutSocketCanAndARecordedSensorAreRefusedWithoutAFile) {
  TempDir dir;
  std::atomic<bool> stop{false};
  common::SensorConfig sc;
  sc.transport = "can";
  sc.can.interface = "rcnocan2";
  const std::string out = dir.path() + "/can.csv";
  try {
    record_ft(sc, out, {}, stop);
    FAIL() << "no throw";
  } catch (const IoError& e) {
    // This kernel has no AF_CAN; one that has it has no such interface: both name it.
    EXPECT_NE(std::string(e.what()).find("rcnocan2"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(out));
  sc.transport = "file";
  try {
    record_ft(sc, out, {}, stop);
    FAIL() << "no throw";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("live sensor"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(out));
}
