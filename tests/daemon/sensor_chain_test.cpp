// The sensor chain as the daemon installs it: a gravity file from the cell's true load model,
// the start-up static check against a wrong mount, the measured-rate check against a sensor that
// streams at another rate than configured, and the calibration read from the sensor over HTTP.
// Facts asserted: forces at rest, refusals and the messages that name their values.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>

#include "child_process.hpp"
#include "daemon_fixture.hpp"
#include "robocut/common/error.hpp"

using namespace robocut;
using test::ApiClient;
using test::Child;
using test::json;

namespace {

/// `robocut-sim gravity`: the simulated cell's true load model, as a perfect calibration.
std::string write_gravity_file(const std::string& dir, const std::string& mount = "0 0 0") {
  const std::string out = dir + "/gravity-" + std::to_string(::getpid()) + ".toml";
  const std::string cmd = std::string(ROBOCUT_BIN_DIR "/robocut-sim gravity --seed 1 ") +
                          "--sensor-mount-rpy " + mount + " -o " + out + " >/dev/null";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("robocut-sim gravity failed");
  return out;
}

double idle_fz(ApiClient& c) {
  const json s = c.request({{"cmd", "status"}})["result"];
  return s["wrench"]["fz_n"].get<double>();
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST(SensorChain, WithAGravityFileTheIdleVerticalForceIsWithinNoiseOfZeroThroughHomeAndSwitch) {
  const std::string dir = test::fresh_dir("gravity-idle-calibration");
  const std::string g = write_gravity_file(dir);
  test::SimDaemon d("gravity-idle", "cucumber", "", "", "", {{"gravity_file", "\"" + g + "\""}});
  ApiClient c(d.socket());
  // The mount weighs about 0.5 kg: an uncompensated or wrongly tared reading is ~5 N off.
  EXPECT_LT(std::abs(idle_fz(c)), 0.5) << "at start-up";
  ASSERT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
  EXPECT_LT(std::abs(idle_fz(c)), 0.5) << "at home";
  ASSERT_TRUE(c.request({{"cmd", "switch_knife"}, {"wait", true}})["ok"]);
  EXPECT_LT(std::abs(idle_fz(c)), 0.5) << "after the knife switch (wrist 3 turned 180 deg)";
}

TEST(SensorChain, AClockedSensorConfiguredAsSuchReadsTheRestingLoadAsZero) {
  // The adapter turns the sensor 90 deg about z and the configuration says so.
  const std::string dir = test::fresh_dir("gravity-clocked-calibration");
  const std::string g = write_gravity_file(dir, "0 0 90");
  test::SimDaemon d("gravity-clocked", "cucumber", "", "", "",
                    {{"gravity_file", "\"" + g + "\""}, {"mount_rpy_deg", "[0.0, 0.0, 90.0]"}});
  ApiClient c(d.socket());
  ASSERT_TRUE(c.request({{"cmd", "home"}, {"wait", true}})["ok"]);
  const json w = c.request({{"cmd", "status"}})["result"]["wrench"];
  EXPECT_LT(std::abs(w["fx_n"].get<double>()), 0.5);
  EXPECT_LT(std::abs(w["fy_n"].get<double>()), 0.5);
  EXPECT_LT(std::abs(w["fz_n"].get<double>()), 0.5);
}

TEST(SensorChain, AMountRotationTheConfigurationDoesNotKnowIsRefusedByTheStaticCheck) {
  const std::string dir = test::fresh_dir("gravity-wrong-mount-calibration");
  const std::string g = write_gravity_file(dir);
  // The sensor hangs as calibrated; the configuration claims a 90 deg roll.
  try {
    test::SimDaemon d("gravity-wrong-mount", "cucumber", "", "", "",
                      {{"gravity_file", "\"" + g + "\""}, {"mount_rpy_deg", "[90.0, 0.0, 0.0]"}},
                      [](daemon::DaemonOptions& o) {
                        o.sim_sensor_mount_rpy_deg = std::array<double, 3>{0, 0, 0};
                      });
    FAIL() << "the daemon started with a wrong mount";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("F/T static check failed"), std::string::npos) << m;
    EXPECT_NE(m.find("sensor.mount_rpy_deg"), std::string::npos) << m;
    EXPECT_NE(m.find(g), std::string::npos) << "names the gravity file: " << m;
  }
}

TEST(SensorChain, ASensorStreamingAt7kHzAgainst1kHzConfiguredIsRefusedNamingBothRates) {
  const std::string dir = test::fresh_dir("rate-mismatch");
  const std::string cfg = dir + "/live.toml";
  Child sim(test::sim_serve_argv(cfg, {"--netft-rate", "7000"}), true, dir + "/sim.err");
  const json hello = json::parse(sim.line());
  ASSERT_GT(hello.value("netft_port", 0), 0);
  // The written configuration says what the sensor streams at; the integrator's says 1 kHz.
  test::relax(cfg, dir, {{"sensor.netft.rate_hz", "1000.0"}});
  Child d({ROBOCUT_BIN_DIR "/robocutd", "--config", cfg, "--socket", dir + "/d.sock", "--log-dir",
           dir + "/logs"},
          false, dir + "/d.err");
  EXPECT_EQ(d.wait_exit(60), 2) << "exit 2: a configuration error\n" << slurp(dir + "/d.err");
  const std::string err = slurp(dir + "/d.err");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      err, m, std::regex(R"(streams at (\d+) Hz, the configuration says 1000 Hz)")))
      << err;
  const double measured = std::stod(m[1].str());
  EXPECT_GT(measured, 6300);
  EXPECT_LT(measured, 7700);
  EXPECT_NE(err.find("sensor.netft.rate_hz"), std::string::npos) << err;
}

TEST(SensorChain, TheCalibrationIsReadFromTheSensorAndLoggedBesideTheConfiguredOne) {
  const std::string dir = test::fresh_dir("netft-calibration");
  const std::string cfg = dir + "/live.toml";
  Child sim(test::sim_serve_argv(cfg, {"--netft-http-port", "0"}), true, dir + "/sim.err");
  const json hello = json::parse(sim.line());
  ASSERT_GT(hello.value("netft_port", 0), 0);
  // A configuration whose counts are wrong: the sensor's own (1e6) must win.
  test::relax(
      cfg, dir,
      {{"sensor.netft.counts_per_force", "1000.0"}, {"sensor.netft.counts_per_torque", "1000.0"}});
  Child d({ROBOCUT_BIN_DIR "/robocutd", "--config", cfg, "--socket", dir + "/d.sock", "--log-dir",
           dir + "/logs"},
          false, dir + "/d.err");
  std::unique_ptr<ApiClient> c;
  try {
    c = test::connect_when_ready(dir + "/d.sock");
  } catch (const std::exception& e) {
    FAIL() << e.what() << "\n" << slurp(dir + "/d.err");
  }
  const std::string err = slurp(dir + "/d.err");
  EXPECT_NE(err.find("counts/N"), std::string::npos) << err;
  EXPECT_NE(err.find("robocut.toml says 1000"), std::string::npos) << err;
  // With 1000 counts/N the resting load would read 1000 times too large; the device's is used.
  EXPECT_LT(std::abs(idle_fz(*c)), 1.0);
  const json cal = c->request({{"cmd", "status"}})["result"]["sensor"]["calibration"];
  EXPECT_EQ(cal.value("source", ""), "device") << cal.dump();
  EXPECT_DOUBLE_EQ(cal.value("counts_per_force", 0.0), 1e6);
  EXPECT_TRUE(cal["error"].is_null()) << cal.dump();
}

TEST(SensorChain, ASensorWhoseWebServerRefusesIsReadWithTheConfiguredCountsAndStatusSaysWhy) {
  const std::string dir = test::fresh_dir("netft-calibration-refused");
  const std::string cfg = dir + "/live.toml";
  Child sim(test::sim_serve_argv(cfg), true, dir + "/sim.err");
  const json hello = json::parse(sim.line());
  ASSERT_GT(hello.value("netft_port", 0), 0);
  // A port that is bound but not listening: every connection to it is refused, at once.
  struct Socket {
    int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    ~Socket() { ::close(fd); }
  } bound;
  const int fd = bound.fd;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  const int refusing = ntohs(a.sin_port);
  // The configuration's counts are the sensor's own (the simulated sensor's 1e6), as an
  // integrator who copied them from the web page has them.
  test::relax(cfg, dir, {{"sensor.netft.http_port", std::to_string(refusing)}});
  Child d({ROBOCUT_BIN_DIR "/robocutd", "--config", cfg, "--socket", dir + "/d.sock", "--log-dir",
           dir + "/logs"},
          false, dir + "/d.err");
  std::unique_ptr<ApiClient> c;
  try {
    c = test::connect_when_ready(dir + "/d.sock");
  } catch (const std::exception& e) {
    FAIL() << e.what() << "\n" << slurp(dir + "/d.err");
  }
  const std::string err = slurp(dir + "/d.err");
  EXPECT_NE(err.find("attempt 1 of 3 failed"), std::string::npos) << err;
  EXPECT_NE(err.find("attempt 2 of 3 failed"), std::string::npos) << err;
  EXPECT_NE(err.find("using robocut.toml's counts_per_force"), std::string::npos) << err;
  const json cal = c->request({{"cmd", "status"}})["result"]["sensor"]["calibration"];
  EXPECT_EQ(cal.value("source", ""), "config") << cal.dump();
  EXPECT_DOUBLE_EQ(cal.value("counts_per_force", 0.0), 1e6);
  ASSERT_TRUE(cal["error"].is_string()) << cal.dump();
  EXPECT_NE(cal["error"].get<std::string>().find("attempt 3 of 3"), std::string::npos)
      << cal.dump();
  EXPECT_NE(cal["error"].get<std::string>().find(std::to_string(refusing)), std::string::npos)
      << "names the address: " << cal.dump();
  EXPECT_LT(std::abs(idle_fz(*c)), 1.0);
}

namespace {

double toml_mass(const std::string& path) {
  std::smatch m;
  const std::string t = slurp(path);
  if (!std::regex_search(t, m, std::regex(R"(mass_kg = ([0-9.]+))")))
    throw std::runtime_error("no mass_kg in " + path);
  return std::stod(m[1].str());
}

}  // namespace

TEST(SensorChain, RecordTakesAPoseAtEveryFreedriveTiltAndTheFitFindsTheMountsMass) {
  const std::string dir = test::fresh_dir("ft-calib-record");
  const std::string cfg = dir + "/live.toml";
  Child sim(test::sim_serve_argv(cfg, {"--control-stdin"}), true, dir + "/sim.err",
            /*pipe_stdin=*/true);
  ASSERT_GT(json::parse(sim.line()).value("netft_port", 0), 0);
  test::relax(cfg, dir);
  const int poses = 12;
  Child rec(
      {ROBOCUT_BIN_DIR "/robocut-ft-calib", "record", "--config", cfg, "-o", dir + "/poses.csv",
       "--poses", std::to_string(poses), "--samples", "200", "--settle-s", "0.2", "--json"},
      true, dir + "/record.err");
  // Pose 1 is the tool as it hangs; then the operator tilts it about both horizontal axes.
  json first = json::parse(rec.line());
  ASSERT_EQ(first.value("pose", 0), 1) << slurp(dir + "/record.err");
  for (int k = 2; k <= poses; ++k) {
    const double a = 0.35 + 0.05 * k, th = 2.1 * k;  // 0.45..0.95 rad, spread around
    json q{{"cmd", "freedrive"},
           {"tilt_rotvec", {a * std::cos(th), a * std::sin(th), 0.1 * (k % 3)}}};
    sim.send_line(q.dump());
    ASSERT_TRUE(json::parse(sim.line()).value("ok", false));
    const json p = json::parse(rec.line());
    ASSERT_EQ(p.value("pose", 0), k) << slurp(dir + "/record.err");
    EXPECT_EQ(p.value("samples", 0), 200);
  }
  const json done = json::parse(rec.line());
  EXPECT_EQ(done.value("poses", 0), poses);
  EXPECT_EQ(rec.wait_exit(30), 0) << slurp(dir + "/record.err");
  // The fit of what was recorded against the simulated cell's true load.
  const std::string fit_cmd = std::string(ROBOCUT_BIN_DIR "/robocut-ft-calib ") + dir +
                              "/poses.csv -o " + dir + "/fitted.toml > " + dir + "/fit.out 2>&1";
  ASSERT_EQ(std::system(fit_cmd.c_str()), 0) << slurp(dir + "/fit.out");
  const std::string truth = write_gravity_file(test::fresh_dir("ft-calib-record-truth"));
  const double m_fit = toml_mass(dir + "/fitted.toml"), m_true = toml_mass(truth);
  EXPECT_NEAR(m_fit, m_true, 0.02 * m_true) << slurp(dir + "/fit.out");
}

// [sensor] transport = "file": a recorded ROS WrenchStamped file is the daemon's sensor (the arm
// in the simulated cell). It starts at the recording's own rate, streams its samples, and when
// the file ends (end = "stop") the daemon sees what it would see of a sensor that stopped
// sending: sensor_stale.
TEST(SensorChain, ARecordedFileIsTheSensorUntilItEndsThenTheSensorIsStale) {
  const std::string file = test::fresh_dir("file_sensor_data") + "/wrench.csv";
  {
    std::ofstream f(file);
    f << "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.wrench.force.x,"
         "field.wrench.force.y,field.wrench.force.z,field.wrench.torque.x,field.wrench.torque.y,"
         "field.wrench.torque.z\n";
    const long long t0 = 1'600'000'000'000'000'000LL;
    for (int i = 0; i < 2000; ++i) {  // 4 s at 500 Hz, a resting load of 0.3 N
      const long long t = t0 + i * 2'000'000LL;
      f << t << ',' << i << ',' << t << ",ft,0.01,0.02,0.3,0,0,0\n";
      if (i == 10) f << "garbage\n";
    }
  }
  test::SimDaemon d("file_sensor", "cucumber", "", "", "",
                    {{"transport", "\"file\""}, {"path", "\"" + file + "\""}});
  ApiClient c(d.socket()), sub(d.socket());
  ASSERT_TRUE(sub.request({{"cmd", "subscribe"}})["ok"]);
  const json st = c.request({{"cmd", "status"}})["result"];
  EXPECT_NEAR(st["sensor"]["rate_hz"].get<double>(), 500.0, 50.0) << st["sensor"].dump();
  EXPECT_EQ(st["sensor"]["transport"], "file");
  EXPECT_GT(st["sensor"]["samples"].get<double>(), 0);
  EXPECT_EQ(st["sensor"]["rejected"], 1);  // the garbage row
  // The tare took the resting load: the idle vertical force reads about zero.
  EXPECT_NEAR(st["wrench"]["fz_n"].get<double>(), 0.0, 0.05);
  const json f = sub.wait_event("fault", 30);
  EXPECT_EQ(f["fault"], "sensor_stale") << f.dump();
}
