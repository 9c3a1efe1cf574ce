#include "robocut/ft/gravity.hpp"

#include <ceres/ceres.h>
#include <toml++/toml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/toml_reader.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"

namespace robocut::ft {

namespace {
constexpr double kG = 9.80665;

Eigen::Vector3d gravity_in_sensor(const Eigen::Matrix3d& r_bs) {
  return r_bs.transpose() * Eigen::Vector3d(0, 0, -kG);
}

/// Residual of one pose: 6 values, parameters x = [m, cx, cy, cz, Fb(3), Tb(3)].
struct PoseResidual {
  Eigen::Vector3d g;
  Eigen::Vector3d f, t;
  template <typename T>
  bool operator()(const T* const x, T* r) const {
    const T m = x[0];
    const T cx = x[1], cy = x[2], cz = x[3];
    const T fg[3] = {m * T(g.x()), m * T(g.y()), m * T(g.z())};
    r[0] = T(f.x()) - (fg[0] + x[4]);
    r[1] = T(f.y()) - (fg[1] + x[5]);
    r[2] = T(f.z()) - (fg[2] + x[6]);
    // c x fg
    const T tc[3] = {cy * fg[2] - cz * fg[1], cz * fg[0] - cx * fg[2], cx * fg[1] - cy * fg[0]};
    // Torque residuals weighted x10 so N m and N weigh alike (10 cm lever).
    r[3] = T(10.0) * (T(t.x()) - (tc[0] + x[7]));
    r[4] = T(10.0) * (T(t.y()) - (tc[1] + x[8]));
    r[5] = T(10.0) * (T(t.z()) - (tc[2] + x[9]));
    return true;
  }
};

}  // namespace

Eigen::Matrix3d rotvec_to_matrix(const common::Vec3& rv) {
  const double a = rv.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, rv / a).toRotationMatrix();
}

common::Wrench GravityModel::load(const Eigen::Matrix3d& r_bs) const noexcept {
  const Eigen::Vector3d fg = mass_kg * gravity_in_sensor(r_bs);
  return {fg + force_bias_n, com_m.cross(fg) + torque_bias_nm};
}

common::Wrench GravityModel::rt_compensate(const common::Wrench& w,
                                           const Eigen::Matrix3d& r_bs) const noexcept {
  const common::Wrench l = load(r_bs);
  return {w.force_n - l.force_n, w.torque_nm - l.torque_nm};
}

std::string GravityModel::to_toml(double frms, double trms, int poses) const {
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "# Gravity compensation of the knife mount, written by robocut-ft-calib.\n"
                "# %d poses; residual RMS %.4f N, %.5f N m. Include it with\n"
                "# [sensor] gravity_file = \"<this file>\" in robocut.toml.\n"
                "[gravity]\nmass_kg = %.6f\ncom_m = [%.6f, %.6f, %.6f]\n"
                "force_bias_n = [%.5f, %.5f, %.5f]\ntorque_bias_nm = [%.6f, %.6f, %.6f]\n",
                poses, frms, trms, mass_kg, com_m.x(), com_m.y(), com_m.z(), force_bias_n.x(),
                force_bias_n.y(), force_bias_n.z(), torque_bias_nm.x(), torque_bias_nm.y(),
                torque_bias_nm.z());
  return buf;
}

GravityModel GravityModel::load(const std::string& path) {
  const std::string text = common::read_file(path);
  toml::table root;
  try {
    root = toml::parse(text, std::string_view(path));
  } catch (const toml::parse_error& e) {
    throw ConfigError(path + ":" + std::to_string(e.source().begin.line) +
                      ": TOML syntax error: " + std::string(e.description()));
  }
  std::vector<std::string> errs;
  common::detail::Section top(&root, "", path, errs);
  common::detail::Section g = top.sub("gravity");
  if (g.table() == nullptr) errs.push_back(path + ": no [gravity] table");
  GravityModel m;
  std::array<double, 3> c{}, fb{}, tb{};
  g.number("mass_kg", m.mass_kg, 0.0, 50.0);
  g.vec3("com_m", c, -2.0, 2.0);
  g.vec3("force_bias_n", fb, -1e4, 1e4);
  g.vec3("torque_bias_nm", tb, -1e3, 1e3);
  for (const char* k : {"mass_kg", "com_m", "force_bias_n", "torque_bias_nm"}) {
    if (!g.has(k)) errs.push_back(path + ": gravity." + k + " is required");
  }
  g.finish();
  top.finish();
  common::detail::throw_if_errors(errs);
  m.com_m = {c[0], c[1], c[2]};
  m.force_bias_n = {fb[0], fb[1], fb[2]};
  m.torque_bias_nm = {tb[0], tb[1], tb[2]};
  return m;
}

CalibrationResult calibrate_gravity(const std::vector<CalibrationPose>& poses) {
  if (poses.size() < 3) {
    throw UsageError(
        "gravity calibration needs at least 3 static poses (10 or more spread over "
        "the workspace are better), got " +
        std::to_string(poses.size()));
  }
  // Observability: the gravity directions must span 3-D.
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : poses) mean += gravity_in_sensor(p.r_bs);
  mean /= static_cast<double>(poses.size());
  for (const auto& p : poses) {
    const Eigen::Vector3d d = gravity_in_sensor(p.r_bs) - mean;
    scatter += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter / static_cast<double>(poses.size()));
  if (es.eigenvalues().minCoeff() < 0.05) {
    throw UsageError(
        "the calibration poses do not turn the sensor enough (gravity directions "
        "span less than 3 dimensions): tilt the tool about two different axes");
  }
  double x[10] = {0};
  // Start from the mean force magnitude (mass) to help the robust loss.
  double fmean = 0;
  for (const auto& p : poses) fmean += p.reading.force_n.norm();
  x[0] = fmean / static_cast<double>(poses.size()) / kG;
  ceres::Problem problem;
  for (const auto& p : poses) {
    auto* cost = new ceres::AutoDiffCostFunction<PoseResidual, 6, 10>(
        new PoseResidual{gravity_in_sensor(p.r_bs), p.reading.force_n, p.reading.torque_nm});
    problem.AddResidualBlock(cost, new ceres::CauchyLoss(0.5), x);
  }
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_QR;
  opt.max_num_iterations = 200;
  opt.logging_type = ceres::SILENT;
  ceres::Solver::Summary sum;
  ceres::Solve(opt, &problem, &sum);

  CalibrationResult r;
  r.model.mass_kg = x[0];
  r.model.com_m = {x[1], x[2], x[3]};
  r.model.force_bias_n = {x[4], x[5], x[6]};
  r.model.torque_bias_nm = {x[7], x[8], x[9]};
  r.iterations = static_cast<int>(sum.iterations.size());
  r.converged = sum.termination_type == ceres::CONVERGENCE;
  double f2 = 0, t2 = 0;
  for (const auto& p : poses) {
    const auto l = r.model.load(p.r_bs);
    const Eigen::Vector3d df = p.reading.force_n - l.force_n;
    const Eigen::Vector3d dt = p.reading.torque_nm - l.torque_nm;
    f2 += df.squaredNorm();
    t2 += dt.squaredNorm();
    r.pose_residual.push_back(df.norm());
  }
  r.force_rms_n = std::sqrt(f2 / (3.0 * static_cast<double>(poses.size())));
  r.torque_rms_nm = std::sqrt(t2 / (3.0 * static_cast<double>(poses.size())));
  return r;
}

}  // namespace robocut::ft
