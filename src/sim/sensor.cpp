#include "robocut/sim/sensor.hpp"

#include <Eigen/Geometry>
#include <cmath>

namespace robocut::sim {

using common::Vec3;

namespace {
constexpr double kG = 9.80665;
}

Eigen::Matrix3d tool_rotation(double q6) {
  Eigen::Matrix3d r0;
  r0 << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return r0 * Eigen::AngleAxisd(q6, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

SimSensor::SimSensor(const KnifeLibrary& knives, SensorParams p, std::uint64_t seed)
    : knives_(knives), p_(p), rng_(seed ^ 0xF75E5A11ULL) {
  for (int i = 0; i < 3; ++i) bias_[i] = rng_.uniform(-p_.bias_force_n, p_.bias_force_n);
  for (int i = 3; i < 6; ++i) bias_[i] = rng_.uniform(-p_.bias_torque_nm, p_.bias_torque_nm);
}

common::Wrench SimSensor::gravity_wrench(double q6) const noexcept {
  // Everything hanging on the sensor, in the tool frame: the mount on the axis, the fruit knife
  // along +y_t, the serrated knife along -y_t, both in a plane lateral_offset along z_t.
  const Eigen::Matrix3d r = tool_rotation(q6);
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

common::Wrench SimSensor::rt_sample(const Vec3& contact_base, double q6, double dt) noexcept {
  const Eigen::Matrix3d r = tool_rotation(q6);
  const Vec3 f_tool = r.transpose() * contact_base;
  // The edge of the knife that points down: fruit along +y_t near q6 = 0, serrated along -y_t.
  const bool fruit_down = std::cos(q6) > 0;
  const auto& k = knives_.get(fruit_down ? KnifeId::kFruit : KnifeId::kSerrated);
  const Vec3 edge(0, fruit_down ? k.edge_offset_m : -k.edge_offset_m, k.lateral_offset_m);
  common::Wrench w = gravity_wrench(q6);
  w.force_n += f_tool;
  w.torque_nm += edge.cross(f_tool);

  const double sq = std::sqrt(dt);
  for (int i = 0; i < 3; ++i) {
    bias_[i] += p_.drift_force_n_sqrt_s * sq * rng_.fast_normal();
    bias_[i + 3] += p_.drift_torque_nm_sqrt_s * sq * rng_.fast_normal();
  }
  for (int i = 0; i < 3; ++i) {
    double f = w.force_n[i] + bias_[i] + p_.noise_force_n * rng_.fast_normal();
    w.force_n[i] = std::round(f / p_.resolution_n) * p_.resolution_n;
    double t = w.torque_nm[i] + bias_[i + 3] + p_.noise_torque_nm * rng_.fast_normal();
    w.torque_nm[i] = std::round(t / p_.resolution_nm) * p_.resolution_nm;
  }
  return w;
}

void SimSensor::to_counts(const common::Wrench& w, std::int32_t counts[6], bool& saturated) const noexcept {
  saturated = false;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(w.force_n[i]) > p_.saturation_n) saturated = true;
    counts[i] = static_cast<std::int32_t>(std::lround(w.force_n[i] * p_.counts_per_force));
    counts[i + 3] = static_cast<std::int32_t>(std::lround(w.torque_nm[i] * p_.counts_per_torque));
  }
}

}  // namespace robocut::sim
