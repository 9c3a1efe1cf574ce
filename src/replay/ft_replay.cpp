#include "robocut/replay/ft_replay.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <fstream>
#include <sstream>

#include "robocut/common/csv_fields.hpp"
#include "robocut/common/error.hpp"
#include "robocut/control/measurement.hpp"
#include "robocut/ft/file_player.hpp"
#include "robocut/log/session_log.hpp"

namespace robocut::replay {
namespace {

void finish_timing(PoseTrack& p) {
  std::vector<double> dt;
  for (std::size_t i = 1; i < p.points.size(); ++i)
    dt.push_back(p.points[i].t_s - p.points[i - 1].t_s);
  if (dt.empty()) return;
  std::vector<double> s = dt;
  std::nth_element(s.begin(), s.begin() + static_cast<long>(s.size() / 2), s.end());
  p.median_dt_s = s[s.size() / 2];
  p.max_dt_s = *std::max_element(dt.begin(), dt.end());
  for (const double d : dt)
    if (d > 3 * p.median_dt_s) ++p.gaps;
}

}  // namespace

PoseTrack PoseTrack::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open the pose file '" + path + "'");
  std::string header;
  if (!std::getline(in, header)) throw FormatError(path + ":1: empty pose file");
  if (!header.empty() && header.back() == '\r') header.pop_back();
  const auto cols = common::split_csv(header);
  auto find = [&](const std::string& n) -> int {
    for (std::size_t i = 0; i < cols.size(); ++i)
      if (cols[i] == n) return static_cast<int>(i);
    return -1;
  };
  PoseTrack p;
  int it = -1, ix = -1, iy = -1, iz = -1;
  bool ros = false;
  if (header.rfind("%time", 0) == 0) {
    ros = true;
    p.format = "ros-posestamped";
    it = find("field.header.stamp");
    if (it < 0) it = find("%time");
    ix = find("field.pose.position.x");
    iy = find("field.pose.position.y");
    iz = find("field.pose.position.z");
    if (ix < 0 || iy < 0 || iz < 0)
      throw FormatError(path +
                        ":1: ROS export lacks field.pose.position.x/y/z (a PoseStamped topic "
                        "exported with rostopic echo -p is expected)");
    // A header that starts with "%time" but has no such column (found by recorded_csv_fuzz:
    // the stamp index was -1 and every row read before its fields).
    if (it < 0)
      throw FormatError(path + ":1: ROS export has neither field.header.stamp nor a %time column");
  } else {
    p.format = "plain";
    it = find("t") >= 0 ? find("t") : find("t_s");
    ix = find("x") >= 0 ? find("x") : find("x_m");
    iy = find("y") >= 0 ? find("y") : find("y_m");
    iz = find("z") >= 0 ? find("z") : find("z_m");
    if (it < 0 || ix < 0 || iy < 0 || iz < 0)
      throw FormatError(path + ":1: header '" + header +
                        "': neither a ROS PoseStamped export ('%time,...') nor plain 't,x,y,z' "
                        "(seconds, metres)");
  }
  std::string line;
  bool first = true;
  std::int64_t t0 = 0, last = INT64_MIN;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto f = common::split_csv(line);
    std::int64_t tns = 0;
    double x = 0, y = 0, z = 0;
    if (f.size() != cols.size() || !common::parse_stamp_ns(f[static_cast<std::size_t>(it)], tns) ||
        !common::parse_finite(f[static_cast<std::size_t>(ix)], x) ||
        !common::parse_finite(f[static_cast<std::size_t>(iy)], y) ||
        !common::parse_finite(f[static_cast<std::size_t>(iz)], z) || std::abs(x) > 10 ||
        std::abs(y) > 10 || std::abs(z) > 10) {
      ++p.rejected_rows;
      continue;
    }
    if (tns <= last) {
      ++p.out_of_order;
      continue;
    }
    last = tns;
    if (first) {
      t0 = ros ? tns : 0;  // a plain track's t is already relative to the F/T recording
      first = false;
    }
    p.points.push_back({static_cast<double>(tns - t0) * 1e-9, x, y, z});
  }
  p.t0_ns = t0;
  if (p.points.size() < 2) {
    throw FormatError(path + ": " + std::to_string(p.points.size()) + " usable pose rows (" +
                      std::to_string(p.rejected_rows) + " malformed, " +
                      std::to_string(p.out_of_order) + " out of order): nothing to follow");
  }
  finish_timing(p);
  return p;
}

FtReplayReport replay_ft(const std::string& ft_path, const std::string& pose_path,
                         const common::Config& cfg, const FtReplayOptions& opt) {
  FtReplayReport rep;
  rep.ft_path = ft_path;
  const auto rec = ft::RecordedWrenches::load(ft_path);
  rep.ft_format = rec.format;
  rep.ft_rejected_rows = rec.rejected_rows;
  rep.ft_out_of_order = rec.out_of_order;
  rep.ft_samples = rec.samples.size();
  const auto timing = ft::RecordingTiming::of(rec);
  if (rec.samples.size() < 2 || timing.span_s <= 0) {
    throw FormatError(ft_path + ": " + std::to_string(rec.samples.size()) + " usable F/T rows (" +
                      std::to_string(rec.rejected_rows) + " malformed, " +
                      std::to_string(rec.out_of_order) +
                      " out of order): no usable force stream to replay");
  }
  rep.ft_rate_hz = timing.rate_hz;
  rep.ft_median_dt_ms = timing.median_dt_s * 1e3;
  rep.ft_max_dt_ms = timing.max_dt_s * 1e3;
  rep.ft_gaps = timing.gaps;
  rep.span_s = timing.span_s;
  const bool session = rec.format == "robocut-session";

  PoseTrack pose;
  bool have_pose = false;
  double pose_offset_s = 0;  // pose time of the F/T recording's first sample
  if (!pose_path.empty()) {
    pose = PoseTrack::load(pose_path);
    have_pose = true;
    rep.pose_path = pose_path;
    if (pose.format == "ros-posestamped" && rec.format == "ros-wrenchstamped")
      pose_offset_s = static_cast<double>(rec.t0_ns - pose.t0_ns) * 1e-9;
  } else if (session) {
    // A session log carries its own motion: the TCP pose of every row.
    log::SessionLogReader rd(ft_path);
    log::LogRecord r;
    double t0 = std::nan("");
    pose.format = "session-log";
    while (rd.next(r)) {
      if (std::isnan(t0)) t0 = r.t_s;
      const double t = r.t_s - t0;
      if (!pose.points.empty() && t <= pose.points.back().t_s) continue;
      pose.points.push_back({t, r.tcp_pose[0], r.tcp_pose[1], r.tcp_pose[2]});
    }
    have_pose = pose.points.size() >= 2;
    if (have_pose) finish_timing(pose);
    rep.pose_path = ft_path;
  }
  rep.have_motion = have_pose;
  if (have_pose) {
    rep.pose_format = pose.format;
    rep.pose_points = pose.points.size();
    rep.pose_rejected_rows = pose.rejected_rows;
    rep.pose_gaps = pose.gaps;
  }

  // The daemon's measurement path: filter at the recording's rate, sensor to task frame.
  control::Measurement m;
  m.design(cfg.sensor.filter_cutoff_hz, timing.rate_hz);
  rep.filter_hz = m.cutoff_hz();
  const double d2r = M_PI / 180;
  const Eigen::Matrix3d r_bs =
      (Eigen::AngleAxisd(opt.sensor_rpy_deg[2] * d2r, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(opt.sensor_rpy_deg[1] * d2r, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(opt.sensor_rpy_deg[0] * d2r, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  m.rt_orient(r_bs);
  double bias[6] = {};
  if (opt.tare && !session) {
    const std::size_t n = std::min<std::size_t>(rec.samples.size(),
                                                static_cast<std::size_t>(cfg.sensor.tare_samples));
    for (std::size_t i = 0; i < n; ++i)
      for (int a = 0; a < 6; ++a) bias[a] += rec.samples[i].raw[a] / static_cast<double>(n);
  }

  // The control ticks: the newest filter output, the pose interpolated to the tick.
  const double period = cfg.control.period_ms * 1e-3;
  const auto n_ticks = static_cast<std::size_t>(std::floor(timing.span_s / period)) + 1;
  struct Tick {
    double t, w[6], x, y, z;
  };
  std::vector<Tick> ticks(n_ticks);
  std::size_t i = 0, j = 0;
  double last_w[6] = {};
  for (std::size_t k = 0; k < n_ticks; ++k) {
    Tick& tk = ticks[k];
    tk.t = static_cast<double>(k) * period;
    while (i < rec.samples.size() &&
           static_cast<double>(rec.samples[i].t_ns) * 1e-9 <= tk.t + 1e-9) {
      double w[6];
      for (int a = 0; a < 6; ++a) w[a] = rec.samples[i].raw[a] - bias[a];
      if (session) {
        std::copy(w, w + 6, last_w);  // already the measured, task-frame wrench
      } else {
        m.rt_push(w);
      }
      ++i;
    }
    const double* w = session ? last_w : m.wrench();
    std::copy(w, w + 6, tk.w);
    tk.x = tk.y = tk.z = 0;
    if (have_pose) {
      const double tp = tk.t + pose_offset_s;
      const auto& pts = pose.points;
      if (tp <= pts.front().t_s || tp >= pts.back().t_s) {
        const auto& e = tp <= pts.front().t_s ? pts.front() : pts.back();
        tk.x = e.x;
        tk.y = e.y;
        tk.z = e.z;
        if (tp < pts.front().t_s - 1e-9 || tp > pts.back().t_s + 1e-9) ++rep.ticks_without_pose;
      } else {
        while (j + 1 < pts.size() && pts[j + 1].t_s < tp) ++j;
        const auto& a = pts[j];
        const auto& b = pts[j + 1];
        const double u = (tp - a.t_s) / (b.t_s - a.t_s);
        tk.x = a.x + u * (b.x - a.x);
        tk.y = a.y + u * (b.y - a.y);
        tk.z = a.z + u * (b.z - a.z);
      }
    }
  }
  rep.ticks = n_ticks;

  // The cuts: runs of ticks where the measured push exceeds the contact force.
  const double thr = cfg.control.contact_force_n;
  const auto merge = static_cast<std::size_t>(std::llround(FtReplayReport::kMergeGapS / period));
  std::vector<std::pair<std::size_t, std::size_t>> runs;
  for (std::size_t k = 0; k < n_ticks; ++k) {
    rep.peak_fz_n = std::max(rep.peak_fz_n, std::abs(ticks[k].w[2]));
    rep.peak_fx_n = std::max(rep.peak_fx_n, std::abs(ticks[k].w[0]));
    if (-ticks[k].w[2] <= thr) continue;
    if (!runs.empty() && k - runs.back().second <= merge) {
      runs.back().second = k;
    } else {
      runs.emplace_back(k, k);
    }
  }
  std::vector<bool> in_cut(n_ticks, false);
  for (const auto& [a, b] : runs) {
    FtReplayReport::Cut c;
    c.start_s = ticks[a].t;
    c.end_s = ticks[b].t;
    double sum = 0;
    for (std::size_t k = a; k <= b; ++k) {
      sum += ticks[k].w[2];
      c.peak_fz_n = std::max(c.peak_fz_n, std::abs(ticks[k].w[2]));
      in_cut[k] = true;
    }
    c.mean_fz_n = sum / static_cast<double>(b - a + 1);
    rep.cuts.push_back(c);
  }
  if (have_pose && !runs.empty()) {
    // Contact-delimited cuts, no sequencer: a time-out is judged by the cut's duration.
    learn::SliceMeter meter(learn::RewardParams::from_config(cfg), opt.diameter_m,
                            learn::SliceMeter::TimeoutFrom::kDuration);
    std::size_t next = 0;
    int slice = -1;
    for (std::size_t k = 0; k < n_ticks; ++k) {
      log::LogRecord r;
      r.t_s = ticks[k].t;
      std::copy(ticks[k].w, ticks[k].w + 6, r.wrench);
      r.tcp_pose[0] = ticks[k].x;
      r.tcp_pose[1] = ticks[k].y;
      r.tcp_pose[2] = ticks[k].z;
      if (k > 0) {
        r.tcp_speed[0] = (ticks[k].x - ticks[k - 1].x) / period;
        r.tcp_speed[2] = (ticks[k].z - ticks[k - 1].z) / period;
      }
      if (in_cut[k] && (k == 0 || !in_cut[k - 1])) ++slice;
      r.phase = in_cut[k] ? common::Phase::kCutting : common::Phase::kRetract;
      r.slice = in_cut[k] ? slice : -1;
      if (meter.rt_add(r) && next < rep.cuts.size()) rep.cuts[next++].metrics = meter.last();
    }
    if (meter.rt_finish() && next < rep.cuts.size()) rep.cuts[next++].metrics = meter.last();
  }
  const auto touch = [&](const FtReplayReport::Cut& c) {
    return c.end_s - c.start_s < FtReplayReport::kMinCutS ||
           (have_pose && c.metrics.depth_m < FtReplayReport::kMinDepthM);
  };
  const auto before = rep.cuts.size();
  std::erase_if(rep.cuts, touch);
  rep.touches = before - rep.cuts.size();
  return rep;
}

}  // namespace robocut::replay
