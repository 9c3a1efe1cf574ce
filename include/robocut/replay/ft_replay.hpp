// A recorded force stream (with its motion, when there is one) through the daemon's measurement
// path and the paper's metrics: `robocut-replay --ft FILE [--pose FILE]` (docs/operations.md,
// "Replaying F/T files"). For recordings that are not robocut session logs: another lab's ROS
// bag export of a wrist F/T sensor, with the arm's pose from the same bag.
//
// The samples at their own (irregular) stamps feed control::Measurement (the daemon's filter,
// designed at the recording's rate, and the sensor-to-task rotation), read at the control rate
// as the control tick reads it. The pose is interpolated to the ticks. A cut is where the
// measured push exceeds control.contact_force_n; the reward and metrics of each are the shared
// meter's (learn::SliceMeter). A robocut session log already carries the measured task-frame wrench
// and the TCP pose: it is read as is.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/ft/file_source.hpp"
#include "robocut/learn/metrics.hpp"

namespace robocut::replay {

/// A TCP position track with timestamps: ROS `rostopic echo -p` of geometry_msgs/PoseStamped
/// (field.header.stamp, field.pose.position.x/y/z) or plain CSV `t,x,y,z` (seconds, metres;
/// t from the F/T recording's first sample).
struct PoseTrack {
  std::string format;  ///< "ros-posestamped" or "plain"
  struct Point {
    double t_s, x, y, z;
  };
  std::vector<Point> points;  ///< t from the track's own first sample, increasing
  std::int64_t t0_ns = 0;     ///< ROS: the first stamp (epoch ns); plain: 0
  std::uint64_t rejected_rows = 0, out_of_order = 0;
  double median_dt_s = 0, max_dt_s = 0;
  std::uint64_t gaps = 0;  ///< intervals longer than 3 x the median
  /// Throws IoError / FormatError naming the file and line; refuses a track without 2 rows.
  static PoseTrack load(const std::string& path);
};

struct FtReplayOptions {
  /// Sensor-to-base rotation of a sensor-frame recording (roll, pitch, yaw [deg], R = Rz Ry Rx):
  /// default (180, 0, 0), a wrist sensor whose z points down along the tool.
  double sensor_rpy_deg[3] = {180.0, 0.0, 0.0};
  bool tare = true;       ///< zero over the first sensor.tare_samples samples (sensor frame)
  double diameter_m = 0;  ///< for CR; 0: the measured descent
};

struct FtReplayReport {
  std::string ft_path, ft_format, pose_path, pose_format;
  std::size_t ft_samples = 0;
  std::uint64_t ft_rejected_rows = 0, ft_out_of_order = 0, ft_gaps = 0;
  double ft_rate_hz = 0, ft_median_dt_ms = 0, ft_max_dt_ms = 0, span_s = 0;
  std::size_t pose_points = 0;
  std::uint64_t pose_rejected_rows = 0, pose_gaps = 0;
  std::uint64_t ticks = 0;
  std::uint64_t ticks_without_pose = 0;  ///< outside the pose track's span (held at its ends)
  double filter_hz = 0;
  double peak_fz_n = 0, peak_fx_n = 0;  ///< magnitudes, task frame, filtered
  bool have_motion = false;
  /// One cut: a run of ticks with the push above the contact force (runs less than
  /// kMergeGapS apart are one cut).
  struct Cut {
    double start_s = 0, end_s = 0;
    double mean_fz_n = 0, peak_fz_n = 0;
    learn::SliceMetrics metrics;  ///< when have_motion
  };
  static constexpr double kMergeGapS = 0.3;
  /// Shorter contacts, and (with motion) contacts without 1 mm of descent, are touches, not cuts
  /// (the tare transient, the knife dragged by the food on the way up).
  static constexpr double kMinCutS = 0.2, kMinDepthM = 0.001;
  std::vector<Cut> cuts;
  std::uint64_t touches = 0;
};

/// Throws IoError / FormatError (unreadable or unusable files, no usable rows).
FtReplayReport replay_ft(const std::string& ft_path, const std::string& pose_path,
                         const common::Config& cfg, const FtReplayOptions& opt = {});

}  // namespace robocut::replay
