#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cmath>

#include <Eigen/Geometry>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include "../sim/sim_fixture.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/random.hpp"
#include "robocut/ft/file_source.hpp"
#include "robocut/ft/gravity.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/sim/sensor.hpp"

using namespace robocut;
using ::testing::HasSubstr;

namespace {
std::string tmp(const std::string& n) { return ::testing::TempDir() + "/" + n; }
}  // namespace

TEST(RecordedWrenches, ReplaysARosExportRetimedFromHeaderStamps) {
  // The layout `rostopic echo -p /ft_sensor` writes for geometry_msgs/WrenchStamped; %time is
  // when rostopic printed (jittery), field.header.stamp when the sensor sampled.
  const auto path = tmp("ros.csv");
  std::ofstream f(path);
  f << "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.wrench.force.x,"
       "field.wrench.force.y,field.wrench.force.z,field.wrench.torque.x,field.wrench.torque.y,"
       "field.wrench.torque.z\n";
  f << "1589000000120000000,1,1589000000100000000,ft,0.1,0.2,-3.0,0.01,0.02,0.03\n";
  f << "1589000000190000000,2,1589000000104761904,ft,0.1,0.2,-3.5,0.01,0.02,0.03\n";
  f << "1589000000191000000,3,1589000000109523809,ft,0.1,nan,-4.0,0.01,0.02,0.03\n";  // NaN:
                                                                                      // dropped
  f << "1589000000192000000,4,1589000000114285714,ft,0.1,0.2\n";  // short: dropped
  f << "1589000000200000000,5,1589000000119047619,ft,0.1,0.2,-4.5,0.01,0.02,0.03\n";
  f.close();
  const auto r = ft::RecordedWrenches::load(path);
  EXPECT_EQ(r.format, "ros-wrenchstamped");
  ASSERT_EQ(r.samples.size(), 3U);
  EXPECT_EQ(r.rejected_rows, 2U);
  EXPECT_EQ(r.samples[0].t_ns, 0);
  EXPECT_EQ(r.samples[1].t_ns, 4761904);  // 210 Hz from the stamps, not the print times
  EXPECT_DOUBLE_EQ(r.samples[2].wrench().force_n.z(), -4.5);

  common::VirtualClock clock;
  ft::FileWrenchSource src(r, clock);
  src.start();
  ft::FtSample s;
  ASSERT_TRUE(src.rt_latest(s));
  EXPECT_DOUBLE_EQ(s.wrench().force_n.z(), -3.0);
  clock.advance(5'000'000);
  ASSERT_TRUE(src.rt_latest(s));
  EXPECT_DOUBLE_EQ(s.wrench().force_n.z(), -3.5);
  clock.advance(100'000'000);
  ASSERT_TRUE(src.rt_latest(s));
  EXPECT_TRUE(src.finished());
}

TEST(RecordedWrenches, ReplaysASessionLogAndRejectsOtherFiles) {
  const auto path = tmp("sess.csv");
  {
    log::SessionLogWriter w(path, {});
    for (int i = 0; i < 10; ++i) {
      log::LogRecord r;
      r.t_s = 1.0 + i * 0.01;
      r.wrench[2] = -i;
      w.write(r);
    }
  }
  const auto r = ft::RecordedWrenches::load(path);
  EXPECT_EQ(r.format, "robocut-session");
  ASSERT_EQ(r.samples.size(), 10U);
  EXPECT_EQ(r.samples[3].t_ns, 30'000'000);
  std::ofstream(tmp("junk.csv")) << "a,b,c\n1,2,3\n";
  EXPECT_THAT(
      [&] {
        try {
          ft::RecordedWrenches::load(tmp("junk.csv"));
        } catch (const robocut::FormatError& e) {
          return std::string(e.what());
        }
        return std::string();
      }(),
      HasSubstr("neither a robocut session log"));
}

namespace {
/// Mass and centre of mass of everything hanging on the sensor (mount and both knives).
struct Load {
  double m;
  common::Vec3 c;
};
Load true_load() {
  const auto& k = test::knives();
  const auto& fk = k.get(sim::KnifeId::kFruit);
  const auto& sk = k.get(sim::KnifeId::kSerrated);
  const double m = k.mount_mass_kg + fk.mass_kg + sk.mass_kg;
  common::Vec3 mc(0, 0, k.mount_mass_kg * k.mount_com_m);
  mc += common::Vec3(0, fk.mass_kg * fk.com_offset_m, fk.mass_kg * fk.lateral_offset_m);
  mc += common::Vec3(0, -sk.mass_kg * sk.com_offset_m, sk.mass_kg * sk.lateral_offset_m);
  return {m, mc / m};
}

/// Static poses as a calibration routine records them: the simulated sensor (its bias and noise)
/// with the flange turned through n orientations, 100 samples averaged per pose.
std::vector<ft::CalibrationPose> simulated_poses(int n, std::uint64_t seed, double noise) {
  sim::SensorParams sp;
  sp.noise_force_n = noise;
  sp.noise_torque_nm = noise * 0.02;
  sp.drift_force_n_sqrt_s = 0;
  sp.drift_torque_nm_sqrt_s = 0;
  sim::SimSensor sensor(test::knives(), sp, seed);
  const Load load = true_load();
  const common::Wrench g_nominal = sensor.gravity_wrench(0.0);
  common::Rng rng(seed);
  std::vector<ft::CalibrationPose> poses;
  for (int i = 0; i < n; ++i) {
    const common::Vec3 rv(rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-3, 3));
    const Eigen::Matrix3d r = ft::rotvec_to_matrix(rv);
    const common::Vec3 fg = load.m * (r.transpose() * common::Vec3(0, 0, -9.80665));
    common::Wrench mean;
    for (int k = 0; k < 100; ++k) {
      // The sensor's reading at its nominal pose is gravity + bias + noise; swap in the gravity
      // of pose r.
      const common::Wrench w = sensor.rt_sample(0.0, 0.0, 0.0, 0.001);
      mean.force_n += (w.force_n - g_nominal.force_n + fg) / 100.0;
      mean.torque_nm += (w.torque_nm - g_nominal.torque_nm + load.c.cross(fg)) / 100.0;
    }
    poses.push_back({r, mean});
  }
  return poses;
}
}  // namespace

TEST(GravityCalibration, RecoversMassCentreOfMassAndBiasFromNoisySimulatedPoses) {
  auto poses = simulated_poses(20, 4, 0.4);
  // One pose knocked by a hand: the robust loss must shrug it off.
  poses[5].reading.force_n.x() += 8.0;
  const auto r = ft::calibrate_gravity(poses);
  const Load load = true_load();
  const double m = load.m;
  sim::SensorParams sp;
  sim::SimSensor truth(test::knives(), sp, 4);  // same seed: same bias draw
  EXPECT_TRUE(r.converged);
  // Tolerances: 20 poses x 100 samples at 0.4 N noise; mass within 1 %, bias within 0.1 N,
  // centre of mass within 5 mm.
  EXPECT_NEAR(r.model.mass_kg, m, 0.01 * m);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.model.force_bias_n[i], truth.bias()[i], 0.1) << i;
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(r.model.torque_bias_nm[i], truth.bias()[i + 3], 0.01) << i;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r.model.com_m[i], load.c[i], 0.005) << i;
  EXPECT_GT(r.pose_residual[5], 5.0);  // the knocked pose stands out in the report
  EXPECT_LT(r.force_rms_n, 2.5);
}

// Too few poses, or poses that do not turn the sensor, cannot give a result: too little data
// (robocut-ft-calib exits 1), not a wrong command line.
TEST(GravityCalibration, RefusesTooFewOrDegeneratePosesAsTooLittleData) {
  auto poses = simulated_poses(2, 1, 0.1);
  EXPECT_THROW(ft::calibrate_gravity(poses), robocut::InsufficientDataError);
  std::vector<ft::CalibrationPose> same(10, poses[0]);
  try {
    ft::calibrate_gravity(same);
    FAIL();
  } catch (const robocut::InsufficientDataError& e) {
    EXPECT_THAT(e.what(), HasSubstr("do not turn the sensor enough"));
  }
}

TEST(GravityModel, CompensatesOnlineAndRoundTripsThroughItsFile) {
  ft::GravityModel g;
  g.mass_kg = 0.5;
  g.com_m = {0.01, 0.02, 0.1};
  g.force_bias_n = {1, -2, 0.5};
  g.torque_bias_nm = {0.01, 0, -0.02};
  const Eigen::Matrix3d r = ft::rotvec_to_matrix({0.3, -0.4, 1.0});
  const auto load = g.load(r);
  const common::Wrench contact{{0, 0, -7}, {0.1, 0, 0}};
  common::Wrench reading{load.force_n + contact.force_n, load.torque_nm + contact.torque_nm};
  const auto c = g.rt_compensate(reading, r);
  EXPECT_NEAR((c.force_n - contact.force_n).norm(), 0, 1e-12);
  const auto path = tmp("gravity.toml");
  std::ofstream(path) << g.to_toml(0.1, 0.01, 20);
  const auto l = ft::GravityModel::load(path);
  EXPECT_NEAR(l.mass_kg, 0.5, 1e-6);
  EXPECT_NEAR(l.com_m.z(), 0.1, 1e-6);
  std::ofstream(tmp("g2.toml")) << "[gravity]\nmass_kg = 0.5\n";
  EXPECT_THROW(ft::GravityModel::load(tmp("g2.toml")), robocut::ConfigError);
}

namespace {

void write_poses_csv(const std::string& path, const std::vector<ft::CalibrationPose>& poses) {
  std::ofstream f(path);
  f << "rx,ry,rz,fx,fy,fz,tx,ty,tz\n";
  f.precision(10);
  for (const auto& p : poses) {
    const Eigen::AngleAxisd aa(p.r_bs);
    const Eigen::Vector3d rv = aa.axis() * aa.angle();
    f << rv.x() << ',' << rv.y() << ',' << rv.z() << ',' << p.reading.force_n.x() << ','
      << p.reading.force_n.y() << ',' << p.reading.force_n.z() << ',' << p.reading.torque_nm.x()
      << ',' << p.reading.torque_nm.y() << ',' << p.reading.torque_nm.z() << '\n';
  }
}

int run_calib(const std::string& args) {
  const int rc = std::system(
      (ROBOCUT_BIN_DIR "/robocut-ft-calib " + args + " >" + tmp("calib.out") + " 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string slurp_file(const std::string& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST(GravityCalibrationTool, AFitThatDidNotConvergeOrExplainsNothingWritesNothing) {
  const std::string good = tmp("good_poses.csv"), out = tmp("gravity_out.toml");
  write_poses_csv(good, simulated_poses(20, 4, 0.4));
  // The working file an operator already has: a refused fit must leave it as it was.
  std::ofstream(out) << "# the working calibration\n";
  EXPECT_EQ(run_calib(good + " -o " + out + " --max-iterations 1"), 1);
  EXPECT_THAT(slurp_file(tmp("calib.out")), HasSubstr("did not converge"));
  EXPECT_EQ(slurp_file(out), "# the working calibration\n");

  // Readings that no mass and centre of mass explain (random forces of tens of newtons).
  auto garbage = simulated_poses(20, 5, 0.4);
  common::Rng rng(11);
  for (auto& p : garbage) {
    for (int i = 0; i < 3; ++i) p.reading.force_n[i] = rng.uniform(-30, 30);
  }
  write_poses_csv(tmp("garbage_poses.csv"), garbage);
  EXPECT_EQ(run_calib(tmp("garbage_poses.csv") + " -o " + out), 1);
  EXPECT_THAT(slurp_file(tmp("calib.out")), HasSubstr("--max-residual-n"));
  EXPECT_EQ(slurp_file(out), "# the working calibration\n");

  // The good poses within the bounds: written.
  EXPECT_EQ(run_calib(good + " -o " + out + " --max-residual-n 2.5"), 0)
      << slurp_file(tmp("calib.out"));
  EXPECT_THAT(slurp_file(out), HasSubstr("mass_kg"));
}
