// robocut-ft-calib record: the raw six-axis wrench at a set of static poses, with the sensor
// orientation from the controller, for `robocut-ft-calib fit`. It reads RTDE as an observer
// (no command recipe) and opens the sensor itself, so robocutd must be stopped (the Net F/T
// streams to one client, and the fit needs the raw, uncompensated reading). The operator moves
// the arm in freedrive; a pose is taken once the tool has turned away from the previous one and
// held still.
#include "ft_calib_record.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "exit_codes.hpp"
#include "robocut/common/clock.hpp"
#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/control/sensor_frame.hpp"
#include "robocut/ft/source_factory.hpp"
#include "robocut/ur/command_map.hpp"
#include "robocut/ur/rtde_client.hpp"

namespace robocut::ftcalib {

namespace {

struct Reading {
  Eigen::Matrix3d r_bs = Eigen::Matrix3d::Identity();
  double speed = 0;  ///< |TCP linear speed| + 0.1 m x |angular speed|
  bool ok = false;
};

Reading robot_now(const ur::RtdeClient& rtde, const control::SensorMount& mount) {
  ur::RobotState s;
  Reading r;
  if (!rtde.rt_latest(s)) return r;
  const auto fb = ur::feedback_of(s, 0, 0);
  r.r_bs = control::sensor_pose(fb, mount).r_bs;
  r.speed = std::sqrt(s.tcp_speed[0] * s.tcp_speed[0] + s.tcp_speed[1] * s.tcp_speed[1] +
                      s.tcp_speed[2] * s.tcp_speed[2]) +
            0.1 * std::sqrt(s.tcp_speed[3] * s.tcp_speed[3] + s.tcp_speed[4] * s.tcp_speed[4] +
                            s.tcp_speed[5] * s.tcp_speed[5]);
  r.ok = true;
  return r;
}

double angle_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180.0 / M_PI;
}

}  // namespace

int record_main(int argc, char** argv) {
  CLI::App app{
      "robocut-ft-calib record: move the arm in freedrive through static poses (tilted about "
      "two axes); each is taken once the tool has turned at least --min-turn-deg from the last "
      "one and held still for --settle-s, and the mean raw wrench is written with the sensor "
      "orientation. Stop robocutd first: the sensor streams to one client."};
  app.footer(apps::kExitCodesHelp);
  std::string config = "/etc/robocut/robocut.toml", out;
  int poses = 12, samples = 500;
  double settle_s = 1.0, still = 0.002, min_turn = 10.0, pose_timeout = 300.0;
  bool json = false;
  app.add_option("-c,--config", config, "robocut.toml (robot address, sensor, mount)")
      ->capture_default_str();
  app.add_option("-o,--output", out, "Poses CSV to write (atomically, when all are taken)")
      ->required();
  app.add_option("--poses", poses, "Poses to take")
      ->check(CLI::Range(3, 200))
      ->capture_default_str();
  app.add_option("--samples", samples, "Raw samples averaged per pose")
      ->check(CLI::Range(10, 100000))
      ->capture_default_str();
  app.add_option("--settle-s", settle_s, "Still for this long before a pose is taken [s]")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  app.add_option("--still", still, "Still: TCP speed below this [m/s] (+ 0.1 m x rad/s)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--min-turn-deg", min_turn, "A new pose turns at least this far [deg]")
      ->check(CLI::Range(1.0, 180.0))
      ->capture_default_str();
  app.add_option("--pose-timeout-s", pose_timeout, "Give up when no new pose comes [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--json", json, "One JSON line per pose taken, and a summary");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return apps::parse_exit(app, e);
  }
  try {
    auto cfg = common::load_config(config);
    // The fit needs the raw reading: no gravity model, no tare (the source applies neither).
    cfg.sensor.gravity_file.clear();
    const auto mount = control::SensorMount::from_config(cfg.sensor);
    ur::RtdeClientOptions ro;
    ro.host = cfg.robot.host;
    ro.port = cfg.robot.rtde_port;
    ro.command_inputs = false;
    ro.outputs = {"timestamp", "actual_TCP_pose", "actual_TCP_speed", "tcp_offset"};
    ro.read_timeout_ms = 1000;
    ur::RtdeClient rtde(ro);
    rtde.connect();
    auto sensor = ft::make_wrench_source(cfg.sensor);
    sensor->start();
    const common::MonotonicClock clock;
    const auto wait_for = [&](auto done, double seconds, const char* what) {
      const auto t0 = clock.now_ns();
      while (!done()) {
        if (common::ns_to_s(clock.now_ns() - t0) > seconds) throw IoError(what);
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    };
    wait_for([&] { return robot_now(rtde, mount).ok; }, 3.0,
             "no robot state over RTDE within 3 s (is the controller reachable?)");
    ft::FtSample probe;
    wait_for([&] { return sensor->rt_latest(probe); }, 3.0,
             "no F/T samples within 3 s: is robocutd running? It holds the sensor's stream; stop "
             "it first (systemctl stop robocutd)");

    std::string csv = "rx,ry,rz,fx,fy,fz,tx,ty,tz\n";
    std::vector<Eigen::Matrix3d> taken;
    for (int k = 0; k < poses; ++k) {
      if (!json) {
        std::fprintf(stderr, "pose %d/%d: turn the tool (freedrive) and let go\n", k + 1, poses);
      }
      // A new orientation, held still for settle_s.
      const auto t_pose = clock.now_ns();
      common::TimeNs still_since = -1;
      Eigen::Matrix3d at = Eigen::Matrix3d::Identity();
      for (;;) {
        if (common::ns_to_s(clock.now_ns() - t_pose) > pose_timeout) {
          throw IoError("pose " + std::to_string(k + 1) + ": no new static pose within " +
                        std::to_string(pose_timeout) + " s (" + std::to_string(k) +
                        " taken, nothing written)");
        }
        const Reading r = robot_now(rtde, mount);
        const bool new_pose = taken.empty() || angle_deg(taken.back(), r.r_bs) >= min_turn;
        const bool steady = still_since >= 0 && angle_deg(at, r.r_bs) < 0.2;
        if (r.ok && new_pose && r.speed < still && (still_since < 0 || steady)) {
          if (still_since < 0) {
            still_since = clock.now_ns();
            at = r.r_bs;
          } else if (common::ns_to_s(clock.now_ns() - still_since) >= settle_s) {
            break;
          }
        } else {
          still_since = -1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      // Average fresh samples while the pose holds.
      double sum[6] = {};
      int n = 0;
      std::uint32_t last_seq = probe.sequence;
      const auto t_avg = clock.now_ns();
      while (n < samples) {
        if (common::ns_to_s(clock.now_ns() - t_avg) > 30.0)
          throw IoError("the F/T stream stopped while averaging pose " + std::to_string(k + 1));
        ft::FtSample s;
        if (sensor->rt_latest(s) && s.sequence != last_seq) {
          last_seq = s.sequence;
          for (int i = 0; i < 6; ++i) sum[i] += s.raw[i];
          ++n;
        } else {
          std::this_thread::sleep_for(std::chrono::microseconds(200));
        }
        const Reading r = robot_now(rtde, mount);
        if (r.ok && (r.speed >= still || angle_deg(at, r.r_bs) >= 0.2)) {
          n = 0;  // it moved: start the pose again once it is still
          for (double& v : sum) v = 0;
          at = r.r_bs;
        }
      }
      const Eigen::AngleAxisd aa(at);
      const Eigen::Vector3d rv = aa.axis() * aa.angle();
      char line[256];
      std::snprintf(line, sizeof line, "%.9f,%.9f,%.9f,%.6f,%.6f,%.6f,%.7f,%.7f,%.7f\n", rv.x(),
                    rv.y(), rv.z(), sum[0] / n, sum[1] / n, sum[2] / n, sum[3] / n, sum[4] / n,
                    sum[5] / n);
      csv += line;
      taken.push_back(at);
      if (json) {
        std::cout << nlohmann::json{{"pose", k + 1},
                                    {"of", poses},
                                    {"rotvec", {rv.x(), rv.y(), rv.z()}},
                                    {"force_n", {sum[0] / n, sum[1] / n, sum[2] / n}},
                                    {"torque_nm", {sum[3] / n, sum[4] / n, sum[5] / n}},
                                    {"samples", n}}
                         .dump()
                  << std::endl;
      } else {
        std::fprintf(stderr, "  taken: |F| %.2f N, %d samples\n",
                     std::sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]) / n, n);
      }
    }
    sensor->stop();
    common::write_file_atomic(out, csv);
    if (json) {
      std::cout << nlohmann::json{{"poses", poses}, {"output", out}}.dump() << std::endl;
    } else {
      std::printf("%d poses written to %s; fit with: robocut-ft-calib %s -o gravity.toml\n", poses,
                  out.c_str(), out.c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    return apps::report_error("robocut-ft-calib record", e);
  }
}

}  // namespace robocut::ftcalib
