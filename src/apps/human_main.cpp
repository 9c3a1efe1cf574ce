// robocut-human: the human evaluation rig (docs/human-evaluation.md). Record the handle F/T
// stream, track the knife's AprilTag in a video, calibrate the camera against the robot, find
// the video-to-F/T offset, and evaluate people's cuts with the robot's own reward, R, CE and CR
// into the file robocut-eval paper --human reads.
//
// Exit codes: 0 done, 1 the data do not allow it (no tag, no motion, no tap, no slice),
// 2 a file cannot be read or written, 64 usage.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "exit_codes.hpp"
#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/human/calibration.hpp"
#include "robocut/human/render.hpp"
#include "robocut/human/session.hpp"
#include "robocut/human/tracking.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/sim/food.hpp"

using nlohmann::json;
namespace h = robocut::human;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

struct TagArgs {
  h::TagDetectorOptions tag;
  double fps = 0;
  void add(CLI::App* c) {
    c->add_option("--family", tag.family, "AprilTag family of the knife's tag")
        ->capture_default_str();
    c->add_option("--tag-id", tag.tag_id, "The knife's tag id (-1: the best-decoded tag)")
        ->capture_default_str();
    c->add_option("--decimate", tag.decimate,
                  "libapriltag quad_decimate: >1 is faster, loses small tags")
        ->capture_default_str();
    c->add_option("--min-margin", tag.min_margin, "Refuse detections below this decision margin")
        ->capture_default_str();
    c->add_option("--fps", fps,
                  "Frame rate: needed for a folder of frames, overrides a video's own");
  }
};

// On a terminal one line redrawn; into a pipe or a journal one line per report (a "\r" there
// runs the reports together).
bool stderr_is_tty() {
  static const bool tty = ::isatty(STDERR_FILENO) != 0;
  return tty;
}

void progress_line(const char* what, int done, int total) {
  const char* lead = stderr_is_tty() ? "\r" : "";
  const char* tail = stderr_is_tty() ? "" : "\n";
  if (total > 0) {
    std::fprintf(stderr, "%s%s: %d/%d frames%s", lead, what, done, total, tail);
  } else {
    std::fprintf(stderr, "%s%s: %d frames%s", lead, what, done, tail);
  }
  std::fflush(stderr);
}

h::Track track_video(const std::string& video, TagArgs& ta, const h::PlaneCalibration* calib,
                     bool quiet) {
  auto src = h::open_frames(video, ta.fps);
  h::TagDetector det(ta.tag);
  auto t = h::track_frames(*src, det, calib, [&](int d, int n) {
    if (!quiet) progress_line("track", d, n);
  });
  if (!quiet && stderr_is_tty()) std::fprintf(stderr, "\n");
  return t;
}

json missing_json(const h::Track& t) {
  json m = json::array();
  for (const auto& [a, b] : t.missing_runs()) m.push_back({a, b});
  return m;
}

// ------------------------------------------------------------------------------------------
int cmd_record(const std::string& config, const std::string& out, const h::RecordOptions& o,
               bool as_json) {
  const auto cfg = robocut::common::load_config(config);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (!as_json)
    std::fprintf(stderr, "record: %s sensor -> %s (^C stops)\n", cfg.sensor.transport.c_str(),
                 out.c_str());
  double next_line_s = 0;  // not a terminal: a line every 10 s of recording
  const auto st = h::record_ft(cfg.sensor, out, o, g_stop, [&](const h::RecordStats& s) {
    if (as_json) return;
    if (!stderr_is_tty()) {
      if (s.seconds < next_line_s) return;
      next_line_s = s.seconds + 10.0;
    }
    std::fprintf(stderr, "%srecord: %8llu samples  %7.1f s  %6.1f Hz  %llu lost%s",
                 stderr_is_tty() ? "\r" : "", static_cast<unsigned long long>(s.samples), s.seconds,
                 s.rate_hz, static_cast<unsigned long long>(s.sequence_gaps),
                 stderr_is_tty() ? "" : "\n");
  });
  if (as_json) {
    std::cout << json{{"out", out},
                      {"samples", st.samples},
                      {"seconds", st.seconds},
                      {"rate_hz", st.rate_hz},
                      {"lost", st.sequence_gaps}}
                     .dump()
              << "\n";
  } else {
    std::fprintf(stderr, "\nrecord: %llu samples over %.2f s (%.1f Hz, %llu lost) in %s\n",
                 static_cast<unsigned long long>(st.samples), st.seconds, st.rate_hz,
                 static_cast<unsigned long long>(st.sequence_gaps), out.c_str());
  }
  return 0;
}

int cmd_track(const std::string& video, TagArgs& ta, const std::string& calib_path,
              const std::string& out, const std::string& annotate_out, int annotate_frame,
              double annotate_scale, bool as_json) {
  std::optional<h::PlaneCalibration> calib;
  if (!calib_path.empty()) calib = h::load_calibration(calib_path);
  const auto t = track_video(video, ta, calib ? &*calib : nullptr, as_json);
  if (!out.empty()) robocut::common::write_file_atomic(out, h::track_csv(t));
  if (!annotate_out.empty()) {
    auto src = h::open_frames(video, ta.fps);
    h::Frame f;
    const int want = annotate_frame >= 0 ? annotate_frame : static_cast<int>(t.points.size()) / 2;
    bool found = false;
    while (src->next(f)) {
      if (f.index != want) continue;
      found = true;
      if (!cv::imwrite(annotate_out, h::annotate(f.gray, t, want, annotate_scale)))
        throw robocut::IoError("cannot write the picture " + annotate_out);
      break;
    }
    if (!found)
      throw robocut::UsageError("--annotate-frame " + std::to_string(want) + ": no such frame");
  }
  const json j = {{"video", video},
                  {"frames", t.points.size()},
                  {"detected", t.detected()},
                  {"fps", t.fps},
                  {"missing", missing_json(t)},
                  {"calibrated", t.calibrated},
                  {"out", out.empty() ? json(nullptr) : json(out)}};
  if (as_json) {
    std::cout << j.dump() << "\n";
  } else {
    std::fprintf(stderr, "track: tag in %d of %zu frames", t.detected(), t.points.size());
    const auto runs = t.missing_runs();
    if (!runs.empty()) {
      std::fprintf(stderr, "; none in frames");
      int shown = 0;
      for (const auto& [a, b] : runs) {
        if (shown++ == 8) {
          std::fprintf(stderr, " ...");
          break;
        }
        if (a == b) {
          std::fprintf(stderr, " %d", a);
        } else {
          std::fprintf(stderr, " %d-%d", a, b);
        }
      }
    }
    std::fprintf(stderr, "\n");
  }
  if (t.detected() == 0)
    throw robocut::InsufficientDataError(
        "no tag detected in any of the " + std::to_string(t.points.size()) +
        " frames (wrong --family or --tag-id, or the tag is too small)");
  return 0;
}

int cmd_calibrate(const std::string& video, TagArgs& ta, const std::string& robot_log,
                  const std::vector<double>& intr, h::CalibrationOptions o, const std::string& out,
                  bool as_json) {
  if (intr.size() == 4) o.camera = h::Intrinsics{intr[0], intr[1], intr[2], intr[3]};
  const auto t = track_video(video, ta, nullptr, as_json);
  const auto c = h::calibrate(t, robot_log, o);
  h::save_calibration(out, c, &t);
  json j = {{"out", out},
            {"points", c.points},
            {"rms_mm", c.rms_mm},
            {"max_mm", c.max_mm},
            {"scale_model_rms_mm", c.scale_rms_mm},
            {"mm_per_px", {c.centre_mm_per_px_x, c.centre_mm_per_px_z}},
            {"scale_mm_per_px", {std::abs(c.sx_m_per_px) * 1e3, std::abs(c.sz_m_per_px) * 1e3}},
            {"tilt_deg", c.tilt_deg ? json(*c.tilt_deg) : json(nullptr)},
            {"distance_m", c.distance_m ? json(*c.distance_m) : json(nullptr)}};
  if (as_json) {
    std::cout << j.dump() << "\n";
  } else {
    std::fprintf(stderr,
                 "calibrate: %d still positions; homography residuals rms %.3f mm, max %.3f mm "
                 "(per-axis scale model: rms %.3f mm)\n  %.4f mm/px along x, %.4f mm/px along z "
                 "at the centre",
                 c.points, c.rms_mm, c.max_mm, c.scale_rms_mm, c.centre_mm_per_px_x,
                 c.centre_mm_per_px_z);
    if (c.tilt_deg)
      std::fprintf(stderr, "; camera tilt %.2f deg, %.3f m from the knife plane", *c.tilt_deg,
                   *c.distance_m);
    std::fprintf(stderr, "\n  written to %s\n", out.c_str());
  }
  return 0;
}

int cmd_sync(const std::string& video, TagArgs& ta, const std::string& calib_path,
             const std::string& ft_path, const h::TapOptions& tap, bool as_json) {
  const auto calib = h::load_calibration(calib_path);
  const auto t = track_video(video, ta, &calib, as_json);
  const auto ft = h::load_ft(ft_path);
  const double tf = h::find_tap_ft(ft, tap), tv = h::find_tap_track(t, tap);
  const json j = {{"tap_video_s", tv}, {"tap_ft_s", tf}, {"offset_s", tf - tv}, {"fps", t.fps}};
  if (as_json) {
    std::cout << j.dump() << "\n";
  } else {
    std::fprintf(stderr,
                 "sync: tap at %.4f s in the video, %.4f s in the F/T log: t_ft = t_video + "
                 "%.4f s\n",
                 tv, tf, tf - tv);
  }
  return 0;
}

int cmd_evaluate(const std::string& video, TagArgs& ta, const std::string& calib_path,
                 const std::string& ft_path, const std::string& food, double diameter_cm,
                 const std::string& config, h::EvalOptions o, const std::string& subject,
                 const std::string& out, bool append, const std::string& note, bool example,
                 bool as_json) {
  const auto cfg = robocut::common::load_config(config);
  o.reward = robocut::learn::RewardParams::from_config(cfg);
  o.rate_hz = 1000.0 / cfg.control.period_ms;
  if (diameter_cm > 0) {
    o.diameter_m = diameter_cm * 0.01;
  } else {
    const auto foods = robocut::sim::FoodLibrary::load(robocut::sim::firmware_path("foods.toml"));
    o.diameter_m = foods.get(food).cut_height_m();
  }
  const auto calib = h::load_calibration(calib_path);
  const auto t = track_video(video, ta, &calib, as_json);
  const auto ft = h::load_ft(ft_path);
  const auto s = h::evaluate(t, ft, o);
  json prev;
  if (append && std::filesystem::exists(out)) {
    try {
      prev = json::parse(robocut::common::read_file(out));
    } catch (const json::exception& e) {
      throw robocut::FormatError(out + ": cannot append to it: not JSON (" + e.what() + ")");
    }
    if (!prev.is_object() || prev.value("format", "") != "robocut-human-results/1")
      throw robocut::FormatError(out +
                                 ": cannot append: key 'format' is not robocut-human-results/1");
  }
  const json inputs = {{"video", video},
                       {"calib", calib_path},
                       {"ft", ft_path},
                       {"frames", t.points.size()},
                       {"detected", t.detected()},
                       {"missing_frames", missing_json(t)},
                       {"diameter_m", o.diameter_m}};
  const json r = h::results_json(prev, s, food, subject, inputs, note, example);
  robocut::common::write_file_atomic(out, r.dump(2) + "\n");
  if (as_json) {
    std::cout << json{{"out", out},
                      {"offset_s", s.offset_s},
                      {"offset_source", s.offset_source},
                      {"slices", r["sessions"].back()["slices"]},
                      {"food", r["foods"].value(food, json())}}
                     .dump()
              << "\n";
    return 0;
  }
  std::fprintf(stderr, "evaluate: offset %.4f s (%s); tag in %d of %zu frames\n", s.offset_s,
               s.offset_source.c_str(), t.detected(), t.points.size());
  for (const auto& sl : s.slices) {
    if (!sl.measured) {
      std::fprintf(stderr, "  slice %d  %.2f-%.2f s  not measured: %s\n", sl.index, sl.t0_s,
                   sl.t1_s, sl.excluded.c_str());
      continue;
    }
    std::fprintf(stderr,
                 "  slice %d  %.2f-%.2f s  depth %.1f mm  time %.2f s  energy %.3f J  R %.3f  "
                 "CE %.2f  CR %.2f cm/s\n",
                 sl.index, sl.t0_s, sl.t1_s, sl.m.depth_m * 1e3, sl.m.time_s, sl.m.energy_j,
                 sl.m.reward, sl.m.ce, sl.m.cr_cm_s);
  }
  if (r["foods"].contains(food)) {
    const auto& f = r["foods"][food];
    std::fprintf(stderr, "  %s over %d slice(s): R %.3f +- %.3f  CE %.2f  CR %.2f +- %.2f -> %s\n",
                 food.c_str(), f["slices"].get<int>(), f["r"].get<double>(),
                 f["r_std"].get<double>(), f["ce"].get<double>(), f["cr"].get<double>(),
                 f["cr_std"].get<double>(), out.c_str());
  } else {
    std::fprintf(stderr, "  no measured slice: %s written without figures for %s\n", out.c_str(),
                 food.c_str());
  }
  return 0;
}

// ------------------------------------------------------------------------------------------
// The rendered example (tests/data/human): a calibration and a cutting session of a simulated
// person, with the truth the tools must find.
struct Motion {
  std::vector<double> t, x, z;
  void hold(double dur, double dt) {
    const double x0 = x.back(), z0 = z.back(), t0 = t.back();
    for (double s = dt; s <= dur + 1e-9; s += dt) push(t0 + s, x0, z0);
  }
  void move(double x1, double z1, double dur, double dt) {  // cosine profile
    const double x0 = x.back(), z0 = z.back(), t0 = t.back();
    for (double s = dt; s <= dur + 1e-9; s += dt) {
      const double a = 0.5 - 0.5 * std::cos(M_PI * s / dur);
      push(t0 + s, x0 + a * (x1 - x0), z0 + a * (z1 - z0));
    }
  }
  void push(double tt, double xx, double zz) {
    t.push_back(tt);
    x.push_back(xx);
    z.push_back(zz);
  }
  // Position at time tt (linear between samples).
  void at(double tt, double& xx, double& zz) const {
    if (tt <= t.front()) {
      xx = x.front();
      zz = z.front();
      return;
    }
    const auto it = std::upper_bound(t.begin(), t.end(), tt);
    if (it == t.end()) {
      xx = x.back();
      zz = z.back();
      return;
    }
    const auto i = static_cast<std::size_t>(it - t.begin());
    const double a = (tt - t[i - 1]) / (t[i] - t[i - 1]);
    xx = x[i - 1] + a * (x[i] - x[i - 1]);
    zz = z[i - 1] + a * (z[i] - z[i - 1]);
  }
};

// Frames of `m` seen by `rr` at `fps`: frame i shows the motion at i / fps - lead.
void write_video(const std::string& path, const h::RigRenderer& rr, const h::RenderCamera& cam,
                 const Motion& m, double fps, double lead_s, double t_end, double noise,
                 std::mt19937& rng) {
  // H.264 through FFmpeg: a static scene compresses 20x better than MJPEG, and every
  // OpenCV videoio with FFmpeg decodes it.
  cv::VideoWriter w(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('a', 'v', 'c', '1'), fps,
                    cv::Size(cam.width, cam.height), false);
  if (!w.isOpened())
    throw robocut::IoError("cannot write the H.264 video " + path +
                           ": this OpenCV has no FFmpeg writer with libx264");
  for (int i = 0; i / fps <= t_end; ++i) {
    double x = 0, z = 0;
    m.at(i / fps - lead_s, x, z);
    w.write(rr.render(x, z, 0.7, noise, rng));
  }
  w.release();
}

int cmd_render_example(const std::string& dir, double noise, bool as_json) {
  std::filesystem::create_directories(dir);
  std::mt19937 rng(20261222);
  std::normal_distribution<double> n01(0.0, 1.0);
  h::RenderCamera cam;
  cam.width = 320;
  cam.height = 240;
  cam.fx = cam.fy = 450;
  cam.cx = 160;
  cam.cy = 120;
  cam.distance_m = 0.40;
  cam.tilt_deg = 8;
  cam.yaw_deg = 3;
  cam.z0_m = 0.075;
  h::RenderTag tag;
  const h::RigRenderer rr(cam, tag);

  // 1. Calibration: the robot holds the knife and visits a 3 x 3 grid, 40 mm apart.
  Motion cal;
  cal.push(0, -0.04, 0.0);
  cal.hold(1.0, 0.01);
  bool first = true;
  for (double z : {0.0, 0.03, 0.06}) {
    const std::vector<double> xs =
        (z == 0.03) ? std::vector<double>{0.04, 0.0, -0.04} : std::vector<double>{-0.04, 0.0, 0.04};
    for (double x : xs) {
      if (first) {
        first = false;
        continue;
      }
      cal.move(x, z, 0.5, 0.01);
      cal.hold(0.75, 0.01);
    }
  }
  robocut::log::Metadata meta;
  robocut::log::add_standard_metadata(meta);
  meta["source"] = "robocut-human render-example (simulated robot holding the tagged knife)";
  {
    robocut::log::SessionLogWriter w(dir + "/calib_robot.csv", meta);
    for (std::size_t i = 0; i < cal.t.size(); ++i) {
      robocut::log::LogRecord r;
      r.t_s = cal.t[i];
      r.tcp_pose[0] = cal.x[i] + 1e-5 * n01(rng);
      r.tcp_pose[1] = -0.35;
      r.tcp_pose[2] = cal.z[i] + 1e-5 * n01(rng);
      if (i > 0) {
        r.tcp_speed[0] = (cal.x[i] - cal.x[i - 1]) / 0.01;
        r.tcp_speed[2] = (cal.z[i] - cal.z[i - 1]) / 0.01;
      }
      r.slice = -1;
      w.write(r);
    }
  }
  const double cal_lead = 0.7;  // the camera started 0.7 s before the robot log
  write_video(dir + "/calib.mp4", rr, cam, cal, 15.0, cal_lead, cal.t.back() + cal_lead + 0.3,
              noise, rng);

  // 2. A person cuts a cucumber (3.5 cm): a tap on the board, then three slices.
  const double dt = 0.001, top = 0.035, tol = 0.001;
  Motion cut;
  cut.push(0, 0.03, 0.06);
  cut.hold(1.0, dt);
  cut.move(0.03, 0.06, 0.0, dt);
  // Tap: straight down at 0.25 m/s, abrupt stop on the board.
  {
    const double x0 = cut.x.back(), t0 = cut.t.back();
    const double v = 0.25, dur = 0.06 / v;
    for (double s = dt; s <= dur + 1e-9; s += dt) cut.push(t0 + s, x0, 0.06 - v * s);
    cut.push(cut.t.back() + dt, x0, 0.0);
  }
  const double tap_t = cut.t.back();
  cut.hold(0.5, dt);
  cut.move(0.0, 0.05, 0.7, dt);
  cut.hold(0.3, dt);
  struct SliceTruth {
    double c0, c1, press_end, v, f0, energy, depth;
  };
  std::vector<SliceTruth> truth;
  const double saw_a = 0.012, saw_f = 0.8, fx_saw = 2.5;
  const double speeds[3] = {0.016, 0.0195, 0.024};  // times clear of step boundaries
  for (int k = 0; k < 3; ++k) {
    const double xk = -0.008 * k, v = speeds[k];
    const double t0 = cut.t.back();
    const double dur = 0.05 / v;
    for (double s = dt; s <= dur + 1e-9; s += dt)
      cut.push(t0 + s, xk + saw_a * std::sin(2 * M_PI * saw_f * s), 0.05 - v * s);
    SliceTruth st{};
    st.v = v;
    st.f0 = 9.0 + 3.0 * k;
    st.c0 = t0 + (0.05 - top) / v;
    st.c1 = t0 + (0.05 - tol) / v;
    st.depth = top - tol;
    // Energy over [c0, c1]: |Fz| depth + |Fx| times the sawing path.
    double path = 0;
    for (double s = st.c0 - t0; s < st.c1 - t0; s += 1e-4)
      path += std::abs(saw_a * 2 * M_PI * saw_f * std::cos(2 * M_PI * saw_f * s)) * 1e-4;
    st.energy = st.f0 * st.depth + fx_saw * path;
    cut.hold(0.3, dt);
    st.press_end = cut.t.back();
    truth.push_back(st);
    cut.move(-0.008 * (k + 1), 0.05, 0.6, dt);
    cut.hold(0.4, dt);
  }
  cut.hold(0.5, dt);
  const double ft_lead = 2.345;  // the F/T log started 2.345 s before the video
  meta["source"] = "robocut-human render-example (simulated handle F/T, 100 Hz)";
  {
    robocut::log::SessionLogWriter w(dir + "/cut_ft.csv", meta);
    for (int i = 0; i * 0.01 <= cut.t.back() + ft_lead + 0.3; ++i) {
      const double tf = i * 0.01;
      const double tm = tf - ft_lead;
      double fz = -0.4, fx = 0;
      if (tm >= tap_t && tm < tap_t + 0.03) fz = -30.0 * (1.0 - (tm - tap_t) / 0.03) - 0.4;
      for (const auto& st : truth) {
        if (tm >= st.c0 && tm < st.press_end) {
          double x = 0, z = 0, x2 = 0, z2 = 0;
          cut.at(tm, x, z);
          cut.at(tm + 1e-3, x2, z2);
          fz = z > 1e-6 ? -st.f0 : -15.0;
          fx = z > 1e-6 ? (x2 > x ? -fx_saw : fx_saw) : 0.0;
        }
      }
      robocut::log::LogRecord r;
      r.t_s = tf;
      r.wrench[0] = fx + 0.15 * n01(rng);
      r.wrench[1] = 0.15 * n01(rng);
      r.wrench[2] = fz + 0.15 * n01(rng);
      r.slice = -1;
      w.write(r);
    }
  }
  write_video(dir + "/cut.mp4", rr, cam, cut, 25.0, 0.0, cut.t.back(), noise, rng);
  // A tracked frame for the docs is made by `track --annotate`; the truth for the checks:
  robocut::learn::RewardParams rp;  // the shipped [reward] (robocut.toml) keeps these
  json tj = {{"format", "robocut-human-example-truth/1"},
             {"camera",
              {{"fx", cam.fx},
               {"fy", cam.fy},
               {"cx", cam.cx},
               {"cy", cam.cy},
               {"tilt_deg", cam.tilt_deg},
               {"yaw_deg", cam.yaw_deg},
               {"distance_m", cam.distance_m}}},
             {"tag", {{"family", tag.family}, {"id", tag.id}, {"size_m", tag.size_m}}},
             {"calib_video_lead_s", cal_lead},
             {"offset_s", ft_lead},
             {"food", "cucumber"},
             {"slices", json::array()}};
  for (const auto& st : truth) {
    const double time = st.c1 - st.c0;
    // Policy steps of 10 rows at 100 Hz; the contact row is the slice's first.
    const double steps = std::floor(time / 0.1 + 1e-9) + 1;
    const double r = (-rp.k_energy_per_j * st.energy + rp.k_progress_per_m * st.depth) / steps;
    tj["slices"].push_back({{"time_s", time},
                            {"depth_mm", st.depth * 1e3},
                            {"energy_j", st.energy},
                            {"r", r},
                            {"ce", (st.depth * 100 / time) / st.energy},
                            {"cr", 3.5 / time}});
  }
  robocut::common::write_file_atomic(dir + "/truth.json", tj.dump(2) + "\n");
  if (as_json) {
    std::cout << tj.dump() << "\n";
  } else {
    std::fprintf(stderr,
                 "render-example: calib.mp4, calib_robot.csv, cut.mp4, cut_ft.csv, "
                 "truth.json in %s\n",
                 dir.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "robocut-human: the human evaluation rig (docs/human-evaluation.md): record the handle F/T, "
      "track the knife's AprilTag, calibrate the camera with the robot, synchronise, evaluate"};
  app.footer(robocut::apps::kExitCodesHelp);
  app.require_subcommand(1);
  app.fallthrough();  // --json before or after the subcommand
  bool as_json = false;
  app.add_flag("--json", as_json, "Machine-readable output on stdout (progress stays off)");
  std::string config = robocut::sim::firmware_path("robocut.toml");

  auto* rec = app.add_subcommand("record", "Record the handle F/T stream (no robot) until ^C");
  std::string rec_out;
  h::RecordOptions ro;
  rec->add_option("-c,--config", config, "Configuration whose [sensor] names the sensor")
      ->capture_default_str();
  rec->add_option("--out", rec_out, "Session log to write")->required();
  rec->add_option("--tare", ro.tare_samples, "Zero over this many samples first (0: no tare)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  rec->add_option("--seconds", ro.max_s, "Stop after this long (0: at ^C)")
      ->check(CLI::NonNegativeNumber);
  rec->add_option("--samples", ro.max_samples, "Stop after this many samples (0: at ^C)");

  auto* trk = app.add_subcommand("track", "Find the tag in every frame: the tip trajectory");
  std::string video, calib_path, out, annotate_out;
  int annotate_frame = -1;
  double annotate_scale = 1.0;
  TagArgs ta;
  trk->add_option("--video", video, "Video file or folder of frames")->required();
  ta.add(trk);
  trk->add_option("--calib", calib_path, "Calibration (robocut-human calibrate): adds x, z [m]")
      ->check(CLI::ExistingFile);
  trk->add_option("--out", out, "Trajectory CSV (frame,t_s,detected,u_px,v_px,margin,x_m,z_m)");
  trk->add_option("--annotate", annotate_out,
                  "Also write one frame with the detection drawn (PNG)");
  trk->add_option("--annotate-frame", annotate_frame, "Which frame (default: the middle one)");
  trk->add_option("--annotate-scale", annotate_scale, "Enlarge the picture this many times")
      ->check(CLI::Range(0.25, 8.0))
      ->capture_default_str();

  auto* cal = app.add_subcommand(
      "calibrate", "Fit image -> knife plane from a video of the robot moving the tagged knife");
  std::string robot_log;
  std::vector<double> intr;
  h::CalibrationOptions co;
  cal->add_option("--video", video, "Video of the calibration motion")->required();
  ta.add(cal);
  cal->add_option("--robot-log", robot_log, "The robot's session log of the same motion (TCP)")
      ->required()
      ->check(CLI::ExistingFile);
  cal->add_option("--intrinsics", intr, "Camera fx,fy,cx,cy [px]: adds the tilt and distance")
      ->delimiter(',')
      ->expected(4);
  cal->add_option("--model", co.model, "What the tools map with: homography or scale (the paper's)")
      ->check(CLI::IsMember({"homography", "scale"}))
      ->capture_default_str();
  cal->add_option("--huber-mm", co.huber_mm, "Robust loss scale [mm]")->capture_default_str();
  cal->add_option("--min-dwell", co.min_dwell_s, "Shortest still position [s]")
      ->capture_default_str();
  cal->add_option("--out", out, "Calibration file to write (robocut-human-calib/1)")->required();

  h::TapOptions tap;
  auto add_tap = [&](CLI::App* c) {
    c->add_option("--tap-force", tap.force_n, "|Fz| of the tap [N]")->capture_default_str();
    c->add_option("--tap-speed", tap.speed_m_s, "Knife speed before the tap [m/s]")
        ->capture_default_str();
  };
  auto* syn = app.add_subcommand("sync", "Find the video-to-F/T offset from the tap on the board");
  std::string ft_path;
  syn->add_option("--video", video, "Video of the session")->required();
  ta.add(syn);
  syn->add_option("--calib", calib_path, "Calibration file")->required()->check(CLI::ExistingFile);
  syn->add_option("--ft", ft_path, "F/T log of the session (robocut-human record)")
      ->required()
      ->check(CLI::ExistingFile);
  add_tap(syn);

  auto* ev = app.add_subcommand("evaluate", "Per-slice reward, R, CE, CR of a human session");
  std::string food, subject = "subject", note;
  double diameter_cm = 0;
  bool append = false, example = false;
  h::EvalOptions eo;
  ev->add_option("--video", video, "Video of the session")->required();
  ta.add(ev);
  ev->add_option("--calib", calib_path, "Calibration file")->required()->check(CLI::ExistingFile);
  ev->add_option("--ft", ft_path, "F/T log of the session")->required()->check(CLI::ExistingFile);
  ev->add_option("--food", food, "Food (firmware_cfg/foods.toml): its size for CR")->required();
  ev->add_option("--diameter-cm", diameter_cm, "Size across the cut instead of the food's")
      ->check(CLI::PositiveNumber);
  ev->add_option("-c,--config", config, "Configuration whose [reward] and control rate apply")
      ->capture_default_str();
  ev->add_option("--offset-s", eo.offset_s, "t_ft = t_video + offset, instead of the tap");
  ev->add_option("--contact-n", eo.contact_n, "Pressing force that starts a slice [N]")
      ->capture_default_str();
  ev->add_option("--max-gap", eo.max_gap_s, "Longest tag loss bridged inside a slice [s]")
      ->capture_default_str();
  ev->add_option("--subject", subject, "Who cut (kept per session)")->capture_default_str();
  ev->add_option("--note", note,
                 "What these results are (people, date, place), shown above the evaluation table");
  ev->add_option("--out", out, "Results file (robocut-human-results/1)")->required();
  ev->add_flag("--append", append, "Add this session to --out and pool every food again");
  ev->add_flag("--example", example,
               "The data are rendered or synthetic, not people: robocut-eval marks every cell");
  add_tap(ev);

  auto* rex = app.add_subcommand("render-example",
                                 "Write the rendered example of tests/data/human (deterministic)");
  double noise = 1.0;
  rex->add_option("--out", out, "Directory")->required();
  rex->add_option("--noise", noise, "Pixel noise sigma")->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return robocut::apps::parse_exit(app, e);
  }
  const char* name = app.get_subcommands().front()->get_name().c_str();
  try {
    if (rec->parsed()) return cmd_record(config, rec_out, ro, as_json);
    if (trk->parsed())
      return cmd_track(video, ta, calib_path, out, annotate_out, annotate_frame, annotate_scale,
                       as_json);
    if (cal->parsed()) return cmd_calibrate(video, ta, robot_log, intr, co, out, as_json);
    if (syn->parsed()) return cmd_sync(video, ta, calib_path, ft_path, tap, as_json);
    if (ev->parsed()) {
      eo.tap = tap;
      return cmd_evaluate(video, ta, calib_path, ft_path, food, diameter_cm, config, eo, subject,
                          out, append, note, example, as_json);
    }
    if (rex->parsed()) return cmd_render_example(out, noise, as_json);
  } catch (const std::exception& e) {
    return robocut::apps::report_error((std::string("robocut-human ") + name).c_str(), e);
  }
  return robocut::apps::kExitUsage;
}
