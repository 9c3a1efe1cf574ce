// The frames between the base and the sensor (control/sensor_frame.hpp), and the control step
// on a sensor that is not mounted the way the TCP is.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>

#include "../sim/sim_fixture.hpp"
#include "robocut/control/butterworth.hpp"
#include "robocut/control/control_step.hpp"
#include "robocut/control/sensor_frame.hpp"
#include "robocut/sim/lockstep_cell.hpp"

using namespace robocut;
using common::Phase;

namespace {
void set_rotvec(double* out, const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  const Eigen::Vector3d v = aa.axis() * aa.angle();
  for (int i = 0; i < 3; ++i) out[i] = v[i];
}
}  // namespace

TEST(SensorFrame, TheSensorPoseChainsTcpPoseToolOffsetAndTheAdapter) {
  common::RobotFeedback f;
  const Eigen::Matrix3d r_bt =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Matrix3d r_ft = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX())
                                   .toRotationMatrix();  // an integrator's tool rotation
  set_rotvec(f.tcp_pose + 3, r_bt);
  set_rotvec(f.tcp_offset + 3, r_ft);
  f.tcp_offset[2] = 0.2;  // TCP 20 cm out along the flange's z
  common::SensorConfig sc;
  sc.mount_rpy_deg = {0.0, 0.0, 90.0};  // the adapter clocks the sensor by 90 deg about z
  sc.mount_offset_m = {0.0, 0.0, 0.05};
  const auto m = control::SensorMount::from_config(sc);
  const auto p = control::sensor_pose(f, m);
  const Eigen::Matrix3d r_bf = r_bt * r_ft.transpose();
  const Eigen::Matrix3d r_fs =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((p.r_bs - r_bf * r_fs).norm(), 1e-12);
  // The sensor sits 15 cm behind the TCP along the flange's z.
  EXPECT_LT((p.lever_b - r_bf * Eigen::Vector3d(0, 0, -0.15)).norm(), 1e-12);
  // Identity everywhere: the sensor is the TCP (the assumption robocut made before).
  const auto id = control::sensor_pose(common::RobotFeedback{}, control::SensorMount{});
  EXPECT_TRUE(id.r_bs.isIdentity(1e-15));
}

TEST(SensorFrame, TheCachedPoseIsThePoseOfEveryStateItIsGiven) {
  common::SensorConfig sc;
  sc.mount_rpy_deg = {2.0, -1.0, 90.0};
  sc.mount_offset_m = {0.0, 0.01, 0.05};
  const auto m = control::SensorMount::from_config(sc);
  control::SensorPoseCache cache;
  common::RobotFeedback f;
  f.tcp_offset[2] = 0.2;
  const auto same = [&](const char* what) {
    const auto& c = cache.rt_update(f, m);
    const auto p = control::sensor_pose(f, m);
    // Bit for bit, not within a tolerance (and NaN as NaN).
    EXPECT_EQ(std::memcmp(c.r_bs.data(), p.r_bs.data(), sizeof(double) * 9), 0) << what;
    EXPECT_EQ(std::memcmp(c.lever_b.data(), p.lever_b.data(), sizeof(double) * 3), 0) << what;
  };
  same("first state");
  f.tcp_pose[0] = 0.3;  // a translation: the cached pose stays right
  same("translated");
  set_rotvec(f.tcp_pose + 3, Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix());
  same("turned");
  set_rotvec(f.tcp_pose + 3,
             Eigen::AngleAxisd(0.4 + 1e-12, Eigen::Vector3d::UnitZ()).toRotationMatrix());
  same("turned by 1e-12 rad");
  f.tcp_offset[1] = 0.01;  // another tool offset
  same("new tool offset");
  f.tcp_pose[5] = -0.0;
  same("a signed zero");
  f.tcp_pose[3] = std::nan("");
  same("NaN in the state");
}

TEST(SensorFrame, TheMeasurementFiltersEachAxisExactlyAsButterworth2Does) {
  // The six axes share one design and are stepped together: the same arithmetic as six
  // Butterworth2 filters, so the outputs agree bit for bit.
  control::Measurement m;
  m.design(30, 1000);
  m.rt_orient(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix(),
              Eigen::Vector3d(0.01, -0.02, 0.1));
  control::Butterworth2 f[6];
  for (auto& x : f) x.design(30, 1000);
  for (int k = 0; k < 500; ++k) {
    const double w[6] = {std::sin(0.01 * k), 2 * std::cos(0.03 * k),
                         -5 + 0.01 * k,      0.1 * std::sin(0.2 * k),
                         0.02 * k,           -0.3};
    m.rt_push(w);
    // The task-frame wrench before filtering, as the measurement defines it.
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
    const Eigen::Vector3d l(0.01, -0.02, 0.1);
    const double f0 = -(r(0, 0) * w[0] + r(0, 1) * w[1] + r(0, 2) * w[2]);
    const double f1 = -(r(1, 0) * w[0] + r(1, 1) * w[1] + r(1, 2) * w[2]);
    const double f2 = -(r(2, 0) * w[0] + r(2, 1) * w[1] + r(2, 2) * w[2]);
    const double t[6] = {
        f0,
        f1,
        f2,
        -(r(0, 0) * w[3] + r(0, 1) * w[4] + r(0, 2) * w[5]) + (l[1] * f2 - l[2] * f1),
        -(r(1, 0) * w[3] + r(1, 1) * w[4] + r(1, 2) * w[5]) + (l[2] * f0 - l[0] * f2),
        -(r(2, 0) * w[3] + r(2, 1) * w[4] + r(2, 2) * w[5]) + (l[0] * f1 - l[1] * f0)};
    for (int i = 0; i < 6; ++i) {
      if (k == 0) f[i].reset(t[i]);
      ASSERT_EQ(m.wrench()[i], f[i].rt_step(t[i])) << "axis " << i << ", sample " << k;
    }
  }
}

TEST(SensorFrame, TorquesAreReportedAboutTheTcp) {
  control::Measurement m;
  m.design(30, 1000);
  // Sensor 10 cm above the TCP (base z), a sideways force of 10 N on the tool along base x.
  m.rt_orient(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.1));
  const double w[6] = {10, 0, 0, 0, 0, 0};
  for (int i = 0; i < 200; ++i) m.rt_push(w);
  // Task frame: -F, and the moment of that force about the TCP: r x F with r = (0,0,0.1).
  EXPECT_NEAR(m.wrench()[0], -10, 1e-9);
  EXPECT_NEAR(m.wrench()[4], -(0.1 * 10), 1e-9);
}

TEST(SensorFrame, AClockedSensorReadsTheCutOnZOnlyWhenTheConfigurationSaysSo) {
  // The simulated sensor sits on a 90-degree adapter: the vertical force arrives on another
  // channel. With sensor.mount_rpy_deg saying so, the cut sees it on z; with the old assumption
  // (sensor frame = TCP frame) it would see it on x, the sawing axis.
  for (const bool configured : {true, false}) {
    auto cfg = test::config();
    if (configured) cfg.sensor.mount_rpy_deg = {0.0, 0.0, 90.0};
    sim::LockstepOptions o;
    o.seed = 3;
    o.knife = sim::KnifeId::kFruit;
    o.start_gap_m = 0.03;
    o.plant.sensor.mount_rpy_deg = {0.0, 0.0, 90.0};
    sim::LockstepCell c(test::foods(), test::knives(), cfg, "potato", o);
    control::SetPointSource src;
    src.fixed = {-20.0, 0.0};
    ASSERT_TRUE(c.sequencer().request_cut(1, src));
    double peak_z = 0, peak_xy = 0;
    Phase ph = Phase::kIdle;
    for (int i = 0; i < 1500 && ph != Phase::kFault && ph != Phase::kDone; ++i) {
      const auto out = c.rt_tick();
      ph = out.seq.phase;
      if (ph == Phase::kCutting) {
        peak_z = std::max(peak_z, std::abs(out.wrench[2]));
        peak_xy = std::max(peak_xy, std::max(std::abs(out.wrench[0]), std::abs(out.wrench[1])));
      }
    }
    if (configured) {
      EXPECT_GT(peak_z, 15.0) << "the force loop holds the 20 N target on z";
      EXPECT_LT(peak_xy, 5.0) << "no vertical force leaks into x or y";
    } else {
      // Contact is never seen on z: the knife presses on until the force limit trips on x.
      EXPECT_LT(peak_z, 5.0);
      EXPECT_EQ(c.sequencer().safety().latched(), common::Fault::kForceLimit);
    }
  }
}

namespace {
/// A ControlIo whose sensor transport reports a fault (CAN bus-off) and nothing else.
class BusOffIo final : public control::ControlIo {
 public:
  bool bus_off = false;
  bool rt_robot(common::RobotFeedback& f) noexcept override {
    f.stamp_ns = now;
    f.robot_running = true;
    f.program_running = true;
    f.tcp_pose[2] = 0.3;
    return true;
  }
  [[nodiscard]] bool rt_robot_connected() const noexcept override { return true; }
  bool rt_command(const common::MotionCommand&) noexcept override { return true; }
  bool rt_safe_stop(double) noexcept override { return true; }
  bool rt_next_ft(ft::FtSample& s) noexcept override {
    if (sent_ >= now) return false;
    sent_ = now;
    s.t_ns = now;
    return true;
  }
  void rt_tare(int) noexcept override {}
  [[nodiscard]] common::Fault rt_sensor_fault() const noexcept override {
    return bus_off ? common::Fault::kSensorBusOff : common::Fault::kNone;
  }
  common::TimeNs now = 1'000'000'000;

 private:
  common::TimeNs sent_ = 0;
};
}  // namespace

TEST(ControlStep, ABusOffSensorLatchesItsOwnNamedFault) {
  const auto cfg = test::config();
  control::SequencerConfig sc = control::SequencerConfig::from_config(cfg);
  control::ControlStep step(cfg, sc, 1000);
  BusOffIo io;
  step.arm();
  for (int i = 0; i < 5; ++i) {
    io.now += 10'000'000;
    EXPECT_EQ(step.rt_tick(io.now, io).seq.phase, Phase::kIdle);
  }
  io.bus_off = true;
  io.now += 10'000'000;
  EXPECT_EQ(step.rt_tick(io.now, io).seq.phase, Phase::kFault);
  EXPECT_EQ(step.sequencer().safety().latched(), common::Fault::kSensorBusOff);
  EXPECT_EQ(common::fault_name(common::Fault::kSensorBusOff), "sensor_bus_off");
}
