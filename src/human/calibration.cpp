#include "robocut/human/calibration.hpp"

#include <algorithm>
#include <cmath>

#include <ceres/ceres.h>
#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "human/fixed.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/common/version.hpp"
#include "robocut/log/session_log.hpp"

namespace robocut::human {
namespace {

using json = nlohmann::json;

std::string fmt(double v, int decimals = 1) { return detail::fixed(v, decimals); }

// Residual of one pair under the homography in normalised image coordinates [mm].
struct PairResidual {
  double u, v, x, z;
  template <typename T>
  bool operator()(const T* h, T* r) const {
    const T w = h[6] * u + h[7] * v + T(1.0);
    r[0] = ((h[0] * u + h[1] * v + h[2]) / w - x) * 1e3;
    r[1] = ((h[3] * u + h[4] * v + h[5]) / w - z) * 1e3;
    return true;
  }
};

// Similarity that centres points and scales their mean distance to sqrt(2) (Hartley).
Eigen::Matrix3d normaliser(const std::vector<Eigen::Vector2d>& p) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const auto& q : p) c += q;
  c /= static_cast<double>(p.size());
  double d = 0;
  for (const auto& q : p) d += (q - c).norm();
  d /= static_cast<double>(p.size());
  const double s = d > 0 ? std::sqrt(2.0) / d : 1.0;
  Eigen::Matrix3d t;
  t << s, 0, -s * c.x(), 0, s, -s * c.y(), 0, 0, 1;
  return t;
}

Eigen::Vector2d apply(const Eigen::Matrix3d& h, double u, double v) {
  const Eigen::Vector3d p = h * Eigen::Vector3d(u, v, 1.0);
  return p.head<2>() / p.z();
}

}  // namespace

std::vector<Dwell> find_dwells(const std::vector<double>& t, const std::vector<double>& a,
                               const std::vector<double>& b, double max_speed, double min_s,
                               const std::vector<bool>& valid, double window_s) {
  std::vector<Dwell> out;
  const std::size_t n = t.size();
  std::size_t start = 0;
  bool in = false;
  auto close = [&](std::size_t end) {  // [start, end)
    if (!in) return;
    in = false;
    if (end == 0 || t[end - 1] - t[start] < min_s) return;
    // The middle 60 %: settling at the ends would bias the mean.
    const std::size_t len = end - start;
    const std::size_t lo = start + len / 5, hi = std::max(lo + 1, end - len / 5);
    Dwell d;
    d.t0_s = t[start];
    d.t1_s = t[end - 1];
    for (std::size_t i = lo; i < hi; ++i) {
      d.a += a[i];
      d.b += b[i];
    }
    d.samples = static_cast<int>(hi - lo);
    d.a /= d.samples;
    d.b /= d.samples;
    out.push_back(d);
  };
  for (std::size_t i = 0; i < n; ++i) {
    const bool ok = valid.empty() || valid[i];
    if (!ok) {
      close(i);
      continue;
    }
    // Speed over the last `window_s` (at least one sample back): sensor noise over one short
    // sample interval would look like motion.
    bool still = false;
    std::size_t j = i;
    while (j > 0 && (valid.empty() || valid[j - 1]) && t[i] - t[j] < window_s) --j;
    if (j < i && t[i] > t[j]) {
      const double sp = std::hypot(a[i] - a[j], b[i] - b[j]) / (t[i] - t[j]);
      still = sp < max_speed;
    }
    if (still) {
      if (!in) {
        in = true;
        start = i - 1;
      }
    } else {
      close(i);
    }
  }
  close(n);
  return out;
}

Eigen::Vector2d PlaneCalibration::to_plane(double u, double v) const {
  if (model == "scale") return {x0_m + sx_m_per_px * u, z0_m + sz_m_per_px * v};
  return apply(h, u, v);
}

PlaneCalibration fit_calibration(const std::vector<PlanePoint>& pts, const CalibrationOptions& o) {
  if (o.model != "homography" && o.model != "scale")
    throw UsageError("calibration model must be \"homography\" or \"scale\", not \"" + o.model +
                     "\"");
  if (pts.size() < 4)
    throw InsufficientDataError("calibration needs at least 4 still positions, got " +
                                std::to_string(pts.size()) +
                                ": move the knife to 4 or more places along x and z and hold each");
  double xmin = 1e9, xmax = -1e9, zmin = 1e9, zmax = -1e9;
  for (const auto& p : pts) {
    xmin = std::min(xmin, p.x);
    xmax = std::max(xmax, p.x);
    zmin = std::min(zmin, p.z);
    zmax = std::max(zmax, p.z);
  }
  const double span_x = (xmax - xmin) * 1e3, span_z = (zmax - zmin) * 1e3;
  if (span_x < o.min_span_mm || span_z < o.min_span_mm)
    throw InsufficientDataError("calibration recording without motion: the knife moved " +
                                fmt(span_x) + " mm along x and " + fmt(span_z) +
                                " mm along z, needs " + fmt(o.min_span_mm) +
                                " mm along both (move known distances along x and z)");

  std::vector<Eigen::Vector2d> img, world;
  for (const auto& p : pts) {
    img.emplace_back(p.u, p.v);
    world.emplace_back(p.x, p.z);
  }
  const Eigen::Matrix3d ti = normaliser(img), tw = normaliser(world);
  // Direct linear transform on normalised points for the start.
  Eigen::MatrixXd a(2 * pts.size(), 9);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d p = ti * Eigen::Vector3d(img[i].x(), img[i].y(), 1);
    const Eigen::Vector3d q = tw * Eigen::Vector3d(world[i].x(), world[i].y(), 1);
    const auto r = static_cast<Eigen::Index>(2 * i);
    a.row(r) << -p.x(), -p.y(), -1, 0, 0, 0, q.x() * p.x(), q.x() * p.y(), q.x();
    a.row(r + 1) << 0, 0, 0, -p.x(), -p.y(), -1, q.y() * p.x(), q.y() * p.y(), q.y();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd hv = svd.matrixV().col(8);
  Eigen::Matrix3d hn;
  hn << hv(0), hv(1), hv(2), hv(3), hv(4), hv(5), hv(6), hv(7), hv(8);
  // Image (normalised) -> world [m]: undo the world normalisation; fit that with Ceres.
  Eigen::Matrix3d h0 = tw.inverse() * hn;
  if (std::abs(h0(2, 2)) < 1e-12)
    throw InsufficientDataError("calibration positions are degenerate (collinear in the image?)");
  h0 /= h0(2, 2);
  double h[8] = {h0(0, 0), h0(0, 1), h0(0, 2), h0(1, 0), h0(1, 1), h0(1, 2), h0(2, 0), h0(2, 1)};
  ceres::Problem problem;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d p = ti * Eigen::Vector3d(img[i].x(), img[i].y(), 1);
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PairResidual, 2, 8>(
                                 new PairResidual{p.x(), p.y(), world[i].x(), world[i].y()}),
                             new ceres::HuberLoss(o.huber_mm), h);
  }
  ceres::Solver::Options so;
  so.max_num_iterations = 200;
  so.function_tolerance = 1e-14;
  so.parameter_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary sum;
  ceres::Solve(so, &problem, &sum);
  Eigen::Matrix3d hf;
  hf << h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0;

  PlaneCalibration c;
  c.h = hf * ti;
  c.h /= c.h(2, 2);
  c.model = o.model;
  c.points = static_cast<int>(pts.size());
  c.pairs = pts;
  c.camera = o.camera;
  // The paper's model: a straight line per axis.
  auto line_fit = [](const std::vector<double>& s, const std::vector<double>& y, double& off,
                     double& k) {
    Eigen::MatrixXd m(s.size(), 2);
    Eigen::VectorXd r(s.size());
    for (std::size_t i = 0; i < s.size(); ++i) {
      m(static_cast<Eigen::Index>(i), 0) = 1;
      m(static_cast<Eigen::Index>(i), 1) = s[i];
      r(static_cast<Eigen::Index>(i)) = y[i];
    }
    const Eigen::Vector2d sol = m.colPivHouseholderQr().solve(r);
    off = sol(0);
    k = sol(1);
  };
  std::vector<double> us, vs, xs, zs;
  for (const auto& p : pts) {
    us.push_back(p.u);
    vs.push_back(p.v);
    xs.push_back(p.x);
    zs.push_back(p.z);
  }
  line_fit(us, xs, c.x0_m, c.sx_m_per_px);
  line_fit(vs, zs, c.z0_m, c.sz_m_per_px);
  double ss = 0, ss_scale = 0;
  for (const auto& p : pts) {
    const Eigen::Vector2d e = (apply(c.h, p.u, p.v) - Eigen::Vector2d(p.x, p.z)) * 1e3;
    c.residual_mm.push_back(e.norm());
    ss += e.squaredNorm();
    c.max_mm = std::max(c.max_mm, e.norm());
    const Eigen::Vector2d es(c.x0_m + c.sx_m_per_px * p.u - p.x,
                             c.z0_m + c.sz_m_per_px * p.v - p.z);
    ss_scale += es.squaredNorm() * 1e6;
  }
  c.rms_mm = std::sqrt(ss / static_cast<double>(pts.size()));
  c.scale_rms_mm = std::sqrt(ss_scale / static_cast<double>(pts.size()));
  // Local scale at the centre of the points, from the homography's Jacobian.
  Eigen::Vector2d mc = Eigen::Vector2d::Zero();
  for (const auto& q : img) mc += q;
  mc /= static_cast<double>(img.size());
  const Eigen::Vector2d p0 = apply(c.h, mc.x(), mc.y());
  c.centre_mm_per_px_x = (apply(c.h, mc.x() + 1, mc.y()) - p0).norm() * 1e3;
  c.centre_mm_per_px_z = (apply(c.h, mc.x(), mc.y() + 1) - p0).norm() * 1e3;
  if (c.camera) {
    // plane -> image = K [r1 r2 t] up to scale: the plane's normal in the camera frame.
    Eigen::Matrix3d k;
    k << c.camera->fx, 0, c.camera->cx, 0, c.camera->fy, c.camera->cy, 0, 0, 1;
    const Eigen::Matrix3d m = k.inverse() * c.h.inverse();
    const double lambda = 2.0 / (m.col(0).norm() + m.col(1).norm());
    const Eigen::Vector3d r1 = lambda * m.col(0), r2 = lambda * m.col(1), t = lambda * m.col(2);
    const Eigen::Vector3d n = r1.cross(r2).normalized();
    c.tilt_deg = std::acos(std::min(1.0, std::abs(n.z()))) * 180.0 / M_PI;
    c.distance_m = std::abs(n.dot(t));
  }
  return c;
}

PlaneCalibration calibrate(const Track& video, const std::string& robot_log,
                           const CalibrationOptions& o) {
  if (video.detected() == 0)
    throw InsufficientDataError("no tag detected in any of the " +
                                std::to_string(video.points.size()) + " frames of " + video.source +
                                " (wrong --family or --tag-id, tag out of view, or too small)");
  std::vector<double> vt, vu, vv;
  std::vector<bool> ok;
  for (const auto& p : video.points) {
    vt.push_back(p.t_s);
    vu.push_back(p.det.u);
    vv.push_back(p.det.v);
    ok.push_back(p.detected);
  }
  const auto vd = find_dwells(vt, vu, vv, o.video_still_px_s, o.min_dwell_s, ok);

  log::SessionLogReader reader(robot_log);
  std::vector<double> rt, rx, rz;
  log::LogRecord r;
  while (reader.next(r)) {
    rt.push_back(r.t_s);
    rx.push_back(r.tcp_pose[0]);
    rz.push_back(r.tcp_pose[2]);
  }
  if (rt.size() < 2) throw InsufficientDataError(robot_log + ": the robot log has no rows");
  const auto xm = std::minmax_element(rx.begin(), rx.end());
  const auto zm = std::minmax_element(rz.begin(), rz.end());
  const double span_x = (*xm.second - *xm.first) * 1e3, span_z = (*zm.second - *zm.first) * 1e3;
  if (span_x < o.min_span_mm || span_z < o.min_span_mm)
    throw InsufficientDataError(
        "calibration recording without motion: in " + robot_log + " the TCP moved " + fmt(span_x) +
        " mm along x and " + fmt(span_z) + " mm along z, needs " + fmt(o.min_span_mm) +
        " mm along both (move the held knife known distances along x and z, "
        "holding each position for " +
        fmt(o.min_dwell_s + 0.2) + " s or more)");
  const auto rd = find_dwells(rt, rx, rz, o.robot_still_mm_s * 1e-3, o.min_dwell_s);
  auto times = [](const std::vector<Dwell>& d) {
    std::string s;
    for (std::size_t i = 0; i < d.size() && i < 12; ++i) s += (i ? ", " : "") + fmt(d[i].t0_s, 2);
    return s + (d.size() > 12 ? ", ..." : "");
  };
  if (vd.size() != rd.size())
    throw InsufficientDataError(
        "the video shows " + std::to_string(vd.size()) + " still positions (at " + times(vd) +
        " s) but the robot log " + std::to_string(rd.size()) + " (at " + times(rd) +
        " s): record the whole motion on both, with the tag in view at every stop");
  // The two clocks differ by a constant: every pair must agree on it. A dwell's end is a start
  // of motion both see, except the last one's (the recordings stop at different times); the
  // first dwell's start is where a recording began.
  std::vector<double> off;
  for (std::size_t i = 0; i < vd.size(); ++i) {
    off.push_back(i + 1 < vd.size() || vd.size() == 1 ? vd[i].t1_s - rd[i].t1_s
                                                      : vd[i].t0_s - rd[i].t0_s);
  }
  std::vector<double> sorted = off;
  std::sort(sorted.begin(), sorted.end());
  const double med = sorted[sorted.size() / 2];
  for (std::size_t i = 0; i < off.size(); ++i) {
    if (std::abs(off[i] - med) > 0.5)
      throw InsufficientDataError(
          "still position " + std::to_string(i + 1) + " moves on " + fmt(off[i] - med, 2) +
          " s away from the others in the video vs the robot log: the two do not "
          "show the same motion");
  }
  std::vector<PlanePoint> pts;
  for (std::size_t i = 0; i < vd.size(); ++i) pts.push_back({vd[i].a, vd[i].b, rd[i].a, rd[i].b});
  return fit_calibration(pts, o);
}

void save_calibration(const std::string& path, const PlaneCalibration& c, const Track* video) {
  json j;
  j["format"] = "robocut-human-calib/1";
  j["robocut_version"] = robocut::version_string();
  j["model"] = c.model;
  j["homography_image_to_plane"] = json::array();
  for (int r = 0; r < 3; ++r)
    j["homography_image_to_plane"].push_back({c.h(r, 0), c.h(r, 1), c.h(r, 2)});
  j["scale"] = {{"x0_m", c.x0_m},
                {"x_m_per_px", c.sx_m_per_px},
                {"z0_m", c.z0_m},
                {"z_m_per_px", c.sz_m_per_px}};
  j["residual_mm"] = {{"rms", c.rms_mm}, {"max", c.max_mm}, {"scale_model_rms", c.scale_rms_mm}};
  j["mm_per_px_at_centre"] = {{"x", c.centre_mm_per_px_x}, {"z", c.centre_mm_per_px_z}};
  j["points"] = c.points;
  j["pairs"] = json::array();
  for (std::size_t i = 0; i < c.pairs.size(); ++i) {
    const auto& p = c.pairs[i];
    j["pairs"].push_back({{"u_px", p.u},
                          {"v_px", p.v},
                          {"x_m", p.x},
                          {"z_m", p.z},
                          {"residual_mm", i < c.residual_mm.size() ? c.residual_mm[i] : 0.0}});
  }
  if (c.camera) {
    j["camera"] = {
        {"fx", c.camera->fx}, {"fy", c.camera->fy}, {"cx", c.camera->cx}, {"cy", c.camera->cy}};
    j["tilt_deg"] = *c.tilt_deg;
    j["distance_m"] = *c.distance_m;
  } else {
    j["camera"] = nullptr;
    j["tilt_deg"] = nullptr;
    j["distance_m"] = nullptr;
  }
  if (video) {
    j["video"] = {{"source", video->source},        {"fps", video->fps},
                  {"width", video->width},          {"height", video->height},
                  {"frames", video->points.size()}, {"detected", video->detected()}};
  }
  common::write_file_atomic(path, j.dump(2) + "\n");
}

PlaneCalibration load_calibration(const std::string& path) {
  const std::string text = common::read_file(path);
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw FormatError(path + ": not a calibration file (not JSON: " + e.what() + ")");
  }
  auto bad = [&](const std::string& key, const std::string& why) {
    return FormatError(path + ": key '" + key + "' " + why);
  };
  if (!j.is_object() || !j.contains("format") || j["format"] != "robocut-human-calib/1")
    throw bad("format",
              "must be \"robocut-human-calib/1\" (write it with robocut-human calibrate)");
  auto num = [&](const json& o, const std::string& key, const std::string& name) {
    if (!o.is_object() || !o.contains(key) || !o[key].is_number() ||
        !std::isfinite(o[key].get<double>()))
      throw bad(name, "must be a finite number");
    return o[key].get<double>();
  };
  PlaneCalibration c;
  if (!j.contains("model") || !j["model"].is_string() ||
      (j["model"] != "homography" && j["model"] != "scale"))
    throw bad("model", "must be \"homography\" or \"scale\"");
  c.model = j["model"];
  const auto& h = j["homography_image_to_plane"];
  if (!h.is_array() || h.size() != 3) throw bad("homography_image_to_plane", "must be 3 rows of 3");
  for (int r = 0; r < 3; ++r) {
    if (!h[r].is_array() || h[r].size() != 3)
      throw bad("homography_image_to_plane", "must be 3 rows of 3");
    for (int k = 0; k < 3; ++k) {
      if (!h[r][k].is_number() || !std::isfinite(h[r][k].get<double>()))
        throw bad("homography_image_to_plane", "must hold finite numbers");
      c.h(r, k) = h[r][k].get<double>();
    }
  }
  if (!(std::abs(c.h.determinant()) > 0)) throw bad("homography_image_to_plane", "is singular");
  c.x0_m = num(j["scale"], "x0_m", "scale.x0_m");
  c.sx_m_per_px = num(j["scale"], "x_m_per_px", "scale.x_m_per_px");
  c.z0_m = num(j["scale"], "z0_m", "scale.z0_m");
  c.sz_m_per_px = num(j["scale"], "z_m_per_px", "scale.z_m_per_px");
  if (c.sx_m_per_px == 0 || c.sz_m_per_px == 0) throw bad("scale", "has a zero scale");
  c.rms_mm = num(j["residual_mm"], "rms", "residual_mm.rms");
  c.max_mm = num(j["residual_mm"], "max", "residual_mm.max");
  c.scale_rms_mm = num(j["residual_mm"], "scale_model_rms", "residual_mm.scale_model_rms");
  if (!j.contains("points") || !j["points"].is_number_integer())
    throw bad("points", "must be an integer");
  c.points = j["points"];
  if (j.contains("camera") && j["camera"].is_object()) {
    c.camera = Intrinsics{num(j["camera"], "fx", "camera.fx"), num(j["camera"], "fy", "camera.fy"),
                          num(j["camera"], "cx", "camera.cx"), num(j["camera"], "cy", "camera.cy")};
    c.tilt_deg = num(j, "tilt_deg", "tilt_deg");
    c.distance_m = num(j, "distance_m", "distance_m");
  }
  return c;
}

}  // namespace robocut::human
