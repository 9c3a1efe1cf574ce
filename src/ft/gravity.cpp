#include "robocut/ft/gravity.hpp"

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
}  // namespace

Eigen::Vector3d gravity_in_sensor(const Eigen::Matrix3d& r_bs) {
  return r_bs.transpose() * Eigen::Vector3d(0, 0, -kG);
}

namespace {}  // namespace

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

}  // namespace robocut::ft
