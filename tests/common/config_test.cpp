#include "robocut/common/config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "robocut/common/error.hpp"

using robocut::ConfigError;
using robocut::common::Config;
using robocut::common::load_config;
using robocut::common::parse_config;
using ::testing::HasSubstr;

namespace {

std::string error_of(const std::string& text) {
  try {
    parse_config(text, "t.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Config, ShippedFileLoadsWithPaperBounds) {
  const Config c = load_config(ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut.toml");
  EXPECT_DOUBLE_EQ(c.control.target_force_min_n, -30.0);
  EXPECT_DOUBLE_EQ(c.control.saw_speed_max_cm_s, 2.0);
  EXPECT_DOUBLE_EQ(c.control.period_ms, 10.0);
  EXPECT_EQ(c.robot.rtde_port, 30004);
  EXPECT_EQ(c.threads.sensor.priority, 85);
}

TEST(Config, ShippedFileEqualsBuiltInDefaults) {
  // Every key in the shipped file documents the built-in default: the two must not drift.
  Config shipped = load_config(ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut.toml");
  Config defaults = parse_config("", "empty.toml");
  EXPECT_EQ(robocut::common::to_toml(shipped), robocut::common::to_toml(defaults));
}

TEST(Config, RejectsTargetForceOutsidePaperRangeNamingLineKeyAndRange) {
  const auto e = error_of("[control]\n\ntarget_force_min_n = -31.0\n");
  EXPECT_THAT(e, HasSubstr("t.toml:3: control.target_force_min_n = -31: must be in [-30, 0]"));
}

TEST(Config, RejectsSawSpeedAboveTwoCentimetresPerSecond) {
  EXPECT_THAT(error_of("[control]\nsaw_speed_max_cm_s = 2.5\n"),
              HasSubstr("control.saw_speed_max_cm_s = 2.5: must be in [0, 2]"));
}

TEST(Config, RejectsAProgramWatchdogOutsideOneToOneHundredHertz) {
  EXPECT_THAT(error_of("[robot]\nwatchdog_hz = 0.5\n"),
              HasSubstr("robot.watchdog_hz = 0.5: must be in [1, 100]"));
  EXPECT_THAT(error_of("[robot]\nwatchdog_hz = 200.0\n"), HasSubstr("[1, 100]"));
}

TEST(Config, RejectsPriorityOutsideOneToNinetyNine) {
  EXPECT_THAT(error_of("[threads.rtde]\npriority = 0\n"),
              HasSubstr("threads.rtde.priority = 0: must be an integer in [1, 99]"));
  EXPECT_THAT(error_of("[threads.rtde]\npriority = 100\n"), HasSubstr("[1, 99]"));
}

TEST(Config, RejectsControlPeriodUnderOneMillisecondAndAbove500Hz) {
  EXPECT_THAT(error_of("[control]\nperiod_ms = 0.5\n"), HasSubstr("must be in [1, 100]"));
  EXPECT_THAT(error_of("[control]\nperiod_ms = 1.5\n"), HasSubstr("at most 500 Hz"));
}

TEST(Config, RejectsUnknownKeyAndListsKnownOnes) {
  const auto e = error_of("[safety]\nforce_limt_n = 60.0\n");
  EXPECT_THAT(e, HasSubstr("t.toml:2: unknown key 'safety.force_limt_n'"));
  EXPECT_THAT(e, HasSubstr("force_limit_n"));
}

TEST(Config, RejectsUnknownSection) {
  EXPECT_THAT(error_of("[sensr]\nx = 1\n"), HasSubstr("unknown key 'sensr'"));
}

TEST(Config, RejectsWrongTypeShowingTheValue) {
  EXPECT_THAT(error_of("[control]\nperiod_ms = \"ten\"\n"),
              HasSubstr("control.period_ms: expected a number, got \"ten\""));
  EXPECT_THAT(error_of("[threads.control]\npriority = 80.5\n"), HasSubstr("expected an integer"));
}

TEST(Config, ReadsBooleansAndRejectsAnythingElse) {
  EXPECT_FALSE(parse_config("[paths]\nlog_rotate = false\n", "t.toml").paths.log_rotate);
  EXPECT_TRUE(parse_config("", "t.toml").paths.log_rotate);
  EXPECT_THAT(error_of("[paths]\nlog_rotate = \"yes\"\n"),
              HasSubstr("paths.log_rotate: expected true or false, got \"yes\""));
  EXPECT_THAT(error_of("[paths]\nlog_rotate = 1\n"), HasSubstr("expected true or false"));
}

TEST(Config, RejectsEnumValueNotInList) {
  EXPECT_THAT(error_of("[sensor]\ntransport = \"serial\"\n"),
              HasSubstr("must be one of \"netft_udp\", \"can\""));
}

TEST(Config, ReportsEveryErrorInOneMessage) {
  const auto e = error_of("[control]\nperiod_ms = 0.1\nkp = 3\n[threads]\nrt_policy = \"x\"\n");
  EXPECT_THAT(e, HasSubstr("3 configuration errors"));
}

TEST(Config, RejectsInconsistentBounds) {
  EXPECT_THAT(error_of("[control]\ntarget_force_min_n = -5.0\ntarget_force_max_n = -10.0\n"),
              HasSubstr("must be below control.target_force_max_n"));
  EXPECT_THAT(error_of("[safety]\nforce_limit_n = 20.0\n"), HasSubstr("must exceed"));
  EXPECT_THAT(error_of("[safety]\nworkspace_min_m = [0, 0, 1]\nworkspace_max_m = [1, 1, 0.5]\n"),
              HasSubstr("workspace_min_m[2] must be below"));
}

TEST(Config, ReportsTomlSyntaxErrorWithPosition) {
  EXPECT_THAT(error_of("[control\nperiod_ms = 1\n"), HasSubstr("t.toml:1:"));
}

TEST(Config, MissingFileIsAnIoErrorNamingThePath) {
  try {
    load_config("/nonexistent/robocut.toml");
    FAIL() << "expected IoError";
  } catch (const robocut::IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/robocut.toml"));
    EXPECT_THAT(e.what(), HasSubstr("ENOENT"));
  }
}

TEST(Config, DigestChangesWithAnyValue) {
  const Config a = parse_config("", "a");
  const Config b = parse_config("[control.pid]\nkp = 0.003\n", "b");
  EXPECT_NE(robocut::common::config_digest(a), robocut::common::config_digest(b));
  EXPECT_EQ(robocut::common::config_digest(a),
            robocut::common::config_digest(parse_config("", "c")));
}

TEST(Config, EffectiveConfigRoundTrips) {
  const Config a = parse_config("[control.pid]\nkp = 0.003\n[robot]\nhost = \"10.0.0.2\"\n", "a");
  const Config b = parse_config(robocut::common::to_toml(a), "b");
  EXPECT_EQ(robocut::common::to_toml(a), robocut::common::to_toml(b));
  EXPECT_EQ(b.robot.host, "10.0.0.2");
}

TEST(Config, AFileSensorNeedsAPathAndAKnownEnd) {
  EXPECT_THAT(error_of("[sensor]\ntransport = \"file\"\n"),
              HasSubstr("sensor.transport = \"file\" needs sensor.file.path"));
  EXPECT_THAT(error_of("[sensor]\ntransport = \"file\"\n[sensor.file]\npath = \"a.csv\"\n"
                       "end = \"rewind\"\n"),
              HasSubstr("sensor.file.end"));
  const Config c = parse_config(
      "[sensor]\ntransport = \"file\"\n[sensor.file]\npath = \"a.csv\"\nend = "
      "\"loop\"\n",
      "t.toml");
  EXPECT_EQ(c.sensor.file.path, "a.csv");
  EXPECT_EQ(c.sensor.file.end, "loop");
}

TEST(Config, TelemetryNeedsAnIpv4AddressAndAPortAndRateInRange) {
  EXPECT_THAT(error_of("[telemetry]\nudp_host = \"plotter.local\"\n"),
              HasSubstr("telemetry.udp_host = \"plotter.local\": an IPv4 address is expected"));
  EXPECT_THAT(error_of("[telemetry]\nudp_port = 0\n"), HasSubstr("telemetry.udp_port"));
  EXPECT_THAT(error_of("[telemetry]\nrate_hz = 1000.0\n"), HasSubstr("telemetry.rate_hz"));
  const Config c =
      parse_config("[telemetry]\nenabled = true\nudp_host = \"192.168.1.20\"\n", "t.toml");
  EXPECT_TRUE(c.telemetry.enabled);
  EXPECT_EQ(c.telemetry.udp_port, 9870);
}

TEST(Config, TheSensorPhaseOffsetMustLieInsideOneSamplePeriodOfTheStream) {
  EXPECT_EQ(parse_config("", "t.toml").threads.sensor_phase_us, 100);
  // 1 kHz RDT: 1000 us per sample.
  EXPECT_THAT(error_of("[threads]\nsensor_phase_us = 1000\n"),
              HasSubstr("t.toml:2: threads.sensor_phase_us = 1000 is not inside one sample period "
                        "of the sensor stream (1000 us at 1000 Hz)"));
  EXPECT_EQ(error_of("[threads]\nsensor_phase_us = 999\n"), "");
  EXPECT_THAT(error_of("[sensor]\ntransport = \"can\"\n[sensor.can]\nrate_hz = 2000\n"
                       "[threads]\nsensor_phase_us = 600\n"),
              HasSubstr("(500 us at 2000 Hz)"));
  EXPECT_EQ(parse_config("[threads]\nsensor_phase_us = -1\n", "t.toml").threads.sensor_phase_us,
            -1);
  EXPECT_THAT(error_of("[threads]\nsensor_phase_us = -2\n"), HasSubstr("[-1, 100000]"));
  // A recorded sensor has no stream period: any offset passes (the daemon runs the timer free).
  EXPECT_EQ(error_of("[sensor]\ntransport = \"file\"\n[sensor.file]\npath = \"x.csv\"\n"
                     "[threads]\nsensor_phase_us = 5000\n"),
            "");
}
