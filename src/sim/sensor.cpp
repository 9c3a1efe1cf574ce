#include "robocut/sim/sensor.hpp"

#include <Eigen/Geometry>
#include <cmath>

#include "robocut/sim/rounding.hpp"

namespace robocut::sim {

using common::Vec3;

namespace {
constexpr double kG = 9.80665;
}  // namespace

Eigen::Matrix3d tool_rotation(double q6) {
  Eigen::Matrix3d r0;
  r0 << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return r0 * Eigen::AngleAxisd(q6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

SimSensor::SimSensor(const KnifeLibrary& knives, SensorParams p, std::uint64_t seed)
    : knives_(knives),
      p_(p),
      inv_res_n_(1.0 / p.resolution_n),
      inv_res_nm_(1.0 / p.resolution_nm),
      rng_(seed ^ 0xF75E5A11ULL) {
  (void)common::NormalTable::get();  // build the table here, not on the first RT sample
  const double k = M_PI / 180.0;
  mount_ = (Eigen::AngleAxisd(p_.mount_rpy_deg[2] * k, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(p_.mount_rpy_deg[1] * k, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(p_.mount_rpy_deg[0] * k, Eigen::Vector3d::UnitX()))
               .toRotationMatrix();
  mounted_ = !mount_.isIdentity(1e-12);
  for (int i = 0; i < 3; ++i) bias_[i] = rng_.uniform(-p_.bias_force_n, p_.bias_force_n);
  for (int i = 3; i < 6; ++i) bias_[i] = rng_.uniform(-p_.bias_torque_nm, p_.bias_torque_nm);
}

common::Wrench SimSensor::gravity_wrench(double q6) const noexcept {
  return gravity_wrench_at(tool_rotation(q6));
}

common::Wrench SimSensor::to_sensor_axes(const common::Wrench& w) const noexcept {
  if (!mounted_) return w;
  return {mount_.transpose() * w.force_n, mount_.transpose() * w.torque_nm};
}

common::Wrench SimSensor::gravity_wrench_at(const Eigen::Matrix3d& r) const noexcept {
  // Everything hanging on the sensor, in the tool frame: the mount on the axis, the fruit knife
  // along +y_t, the serrated knife along -y_t, both in a plane lateral_offset along z_t.
  const Vec3 g_tool = r.transpose() * Vec3(0, 0, -kG);
  const auto& fk = knives_.get(KnifeId::kFruit);
  const auto& sk = knives_.get(KnifeId::kSerrated);
  struct Mass {
    double m;
    Vec3 com;
  };
  const Mass masses[3] = {
      {knives_.mount_mass_kg, Vec3(0, 0, knives_.mount_com_m)},
      {fk.mass_kg, Vec3(0, fk.com_offset_m, fk.lateral_offset_m)},
      {sk.mass_kg, Vec3(0, -sk.com_offset_m, sk.lateral_offset_m)},
  };
  common::Wrench w;
  for (const auto& m : masses) {
    const Vec3 f = m.m * g_tool;
    w.force_n += f;
    w.torque_nm += m.com.cross(f);
  }
  return w;
}

void SimSensor::update_pose_cache(double q6) noexcept {
  if (q6 == cached_q6_) return;
  cached_q6_ = q6;
  r_ = tool_rotation(q6);
  gravity_ = gravity_wrench(q6);
  // The edge of the knife that points down: fruit along +y_t near q6 = 0, serrated along -y_t.
  const bool fruit_down = std::cos(q6) > 0;
  const auto& k = knives_.get(fruit_down ? KnifeId::kFruit : KnifeId::kSerrated);
  edge_ = Vec3(0, fruit_down ? k.edge_offset_m : -k.edge_offset_m, k.lateral_offset_m);
}

common::Wrench SimSensor::rt_sample(double contact_x_n, double contact_z_n, double q6,
                                    double dt) noexcept {
  update_pose_cache(q6);
  // In scalars, the same operations in the same order as the vector forms in the comments:
  // Vec3s built element by element and then read as pairs stalled store forwarding twice per
  // sample (perf: 14 % of the physics step).
  // f_tool = r^T (x, 0, z): the rotation's first and third rows, the term of the zero y left out.
  const double f0 = r_(0, 0) * contact_x_n + r_(2, 0) * contact_z_n;
  const double f1 = r_(0, 1) * contact_x_n + r_(2, 1) * contact_z_n;
  const double f2 = r_(0, 2) * contact_x_n + r_(2, 2) * contact_z_n;
  // w = gravity + (f_tool, edge x f_tool)
  double w0 = gravity_.force_n[0] + f0, w1 = gravity_.force_n[1] + f1,
         w2 = gravity_.force_n[2] + f2;
  double w3 = gravity_.torque_nm[0] + (edge_[1] * f2 - edge_[2] * f1);
  double w4 = gravity_.torque_nm[1] + (edge_[2] * f0 - edge_[0] * f2);
  double w5 = gravity_.torque_nm[2] + (edge_[0] * f1 - edge_[1] * f0);
  if (mounted_) {  // the sensor's own axes (same origin)
    const Vec3 f = mount_.transpose() * Vec3(w0, w1, w2);
    const Vec3 t = mount_.transpose() * Vec3(w3, w4, w5);
    w0 = f[0], w1 = f[1], w2 = f[2], w3 = t[0], w4 = t[1], w5 = t[2];
  }
  const double wv[6] = {w0, w1, w2, w3, w4, w5};

  // Bias random walk, updated every 10th sample (same statistics, a tenth of the draws).
  double n[6];
  if (++drift_count_ >= 10) {
    drift_count_ = 0;
    const double sq = std::sqrt(10.0 * dt);
    rng_.table_normals(n, 6);
    for (int i = 0; i < 3; ++i) {
      bias_[i] += p_.drift_force_n_sqrt_s * sq * n[i];
      bias_[i + 3] += p_.drift_torque_nm_sqrt_s * sq * n[i + 3];
    }
  }
  rng_.table_normals(n, 6);
  const auto counts = [&](int i) {
    return i < 3 ? (wv[i] + bias_[i] + p_.noise_force_n * n[i]) * inv_res_n_
                 : (wv[i] + bias_[i] + p_.noise_torque_nm * n[i]) * inv_res_nm_;
  };
  double q0, q1, q2, q3, q4, q5;
  round_fast2(counts(0), counts(1), q0, q1);
  round_fast2(counts(2), counts(3), q2, q3);
  round_fast2(counts(4), counts(5), q4, q5);
  const double rn = p_.resolution_n, rm = p_.resolution_nm;
  return {common::Vec3(q0 * rn, q1 * rn, q2 * rn), common::Vec3(q3 * rm, q4 * rm, q5 * rm)};
}

ft::GravityModel SimSensor::true_gravity_model() const {
  const auto& fk = knives_.get(KnifeId::kFruit);
  const auto& sk = knives_.get(KnifeId::kSerrated);
  const double m[3] = {knives_.mount_mass_kg, fk.mass_kg, sk.mass_kg};
  const Vec3 c[3] = {Vec3(0, 0, knives_.mount_com_m), Vec3(0, fk.com_offset_m, fk.lateral_offset_m),
                     Vec3(0, -sk.com_offset_m, sk.lateral_offset_m)};
  ft::GravityModel g;
  Vec3 mc = Vec3::Zero();
  for (int i = 0; i < 3; ++i) {
    g.mass_kg += m[i];
    mc += m[i] * c[i];
  }
  g.com_m = mount_.transpose() * (mc / g.mass_kg);
  g.force_bias_n = bias_.head<3>();
  g.torque_bias_nm = bias_.tail<3>();
  return g;
}

void SimSensor::to_counts(const common::Wrench& w, std::int32_t counts[6],
                          bool& saturated) const noexcept {
  saturated = false;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(w.force_n[i]) > p_.saturation_n) saturated = true;
    counts[i] = static_cast<std::int32_t>(std::lround(w.force_n[i] * p_.counts_per_force));
    counts[i + 3] = static_cast<std::int32_t>(std::lround(w.torque_nm[i] * p_.counts_per_torque));
  }
}

}  // namespace robocut::sim
