#include "robocut/sim/cutting_model.hpp"

#include <algorithm>
#include <cmath>

#include "robocut/common/random.hpp"

namespace robocut::sim {

// ---------------------------------------------------------------------------------------------
// FoodSample

FoodSample FoodSample::draw(const FoodParams& base, std::uint64_t seed, bool randomise) {
  FoodSample s;
  s.p = base;
  common::Rng rng(seed ^ 0x5EEDF00DULL);
  if (randomise) {
    const auto& v = base.variability;
    const double fe = rng.lognormal_factor(v.e);
    s.p.e_pa *= fe;
    s.p.sigma_y_pa *= fe;  // stiffer tissue is also stronger
    if (s.p.skin_e_pa > 0) s.p.skin_e_pa *= fe;
    if (s.p.skin_sigma_y_pa > 0) s.p.skin_sigma_y_pa *= fe;
    s.p.r_j_m2 *= rng.lognormal_factor(v.r);
    s.p.skin_r_j_m2 *= rng.lognormal_factor(v.skin_r);
    s.p.mu *= rng.lognormal_factor(v.mu);
    const double fs = 1.0 + rng.uniform(-v.size, v.size);
    s.p.diameter_m *= fs;
    s.p.height_m *= fs;
    s.p.width_m *= 1.0 + rng.uniform(-v.size, v.size);
    if (s.p.foam) s.p.foam->sigma_p_pa *= fe;
  }
  s.redraw_field(seed);
  return s;
}

void FoodSample::redraw_field(std::uint64_t seed) {
  // AR(1) along depth: unit variance, correlation length p.variability.correlation_m.
  common::Rng rng(seed * 0x9E3779B97F4A7C15ULL + 17);
  const double a = std::exp(-kFieldStep / p.variability.correlation_m);
  const double b = std::sqrt(1.0 - a * a);
  double x = rng.normal();
  for (int i = 0; i < kFieldN; ++i) {
    x = a * x + b * rng.normal();
    const double hv = 1.0 + p.variability.heterogeneity * x;
    h[static_cast<std::size_t>(i)] = static_cast<float>(std::clamp(hv, 0.5, 1.6));
  }
}

double FoodSample::field(double c) const noexcept {
  int i = static_cast<int>(c / kFieldStep);
  i = std::clamp(i, 0, kFieldN - 1);
  return h[static_cast<std::size_t>(i)];
}

// ---------------------------------------------------------------------------------------------
// CuttingModel

CuttingModel::CuttingModel(const FoodSample& food, const KnifeParams& knife, double k_s)
    : food_(food), knife_(knife), k_s_(k_s), height_(food.p.cut_height_m()) {}

void CuttingModel::reset_cut() noexcept {
  c_ = 0;
  d_e_ = -1;
  initiated_ = false;
}

double CuttingModel::chord(double s) const noexcept {
  const auto& p = food_.p;
  if (p.shape == Shape::kBlock) return p.width_m;
  const double D = p.diameter_m;
  s = std::clamp(s, 0.0, D);
  return std::max(2.0 * std::sqrt(s * (D - s)), 1e-3);
}

double CuttingModel::flank_area(double d) const noexcept {
  if (d <= 0) return 0;
  const auto& p = food_.p;
  if (p.shape == Shape::kBlock) return 2.0 * p.width_m * std::min(d, p.height_m);
  // Two circular segments of height min(d, D).
  const double r = 0.5 * p.diameter_m;
  const double h = std::min(d, p.diameter_m);
  const double seg = r * r * std::acos(std::clamp((r - h) / r, -1.0, 1.0)) -
                     (r - h) * std::sqrt(std::max(2.0 * r * h - h * h, 0.0));
  return 2.0 * seg;
}

bool CuttingModel::in_skin(double c) const noexcept {
  const auto& p = food_.p;
  if (p.skin_r_j_m2 <= 0 || p.skin_t_m <= 0) return false;
  // Skin at the top, and on round foods at the bottom too (the far side of the peel).
  return c < p.skin_t_m || (p.shape == Shape::kCylinder && c > height_ - p.skin_t_m);
}

double CuttingModel::foam_strain_for(double f_edge, double L) const noexcept {
  const FoamParams& fo = *food_.p.foam;
  const double s = f_edge / (L * fo.width_m);
  if (s <= fo.sigma_p_pa) return fo.eps_y * s / fo.sigma_p_pa;
  const double a = s / fo.sigma_p_pa - 1.0;  // sigma = sp [1 + 0.5 (e - ey) / (ed - e)]
  return (a * fo.eps_d + 0.5 * fo.eps_y) / (a + 0.5);
}

void CuttingModel::edge_force(double d, double& f, double& df) const noexcept {
  f = 0;
  df = 0;
  const auto& p = food_.p;
  const double delta = d - c_;
  if (delta > 0 && d > 0) {
    const double L = chord(std::min(d, height_));
    if (p.foam) {
      const FoamParams& fo = *p.foam;
      const double room = std::max(height_ - c_, 1e-4);
      double eps = delta / room;
      const double eps_max = fo.eps_d - 1e-4;
      if (eps > eps_max) eps = eps_max;
      double sig, dsig;
      if (eps <= fo.eps_y) {
        sig = fo.sigma_p_pa * eps / fo.eps_y;
        dsig = fo.sigma_p_pa / fo.eps_y;
      } else {
        const double g = fo.eps_d - eps;
        sig = fo.sigma_p_pa * (1.0 + 0.5 * (eps - fo.eps_y) / g);
        dsig = fo.sigma_p_pa * 0.5 * (fo.eps_d - fo.eps_y) / (g * g);
      }
      f = sig * L * fo.width_m;
      df = dsig * L * fo.width_m / room;
    } else {
      const double e = (in_skin(c_) && p.skin_e_pa > 0) ? p.skin_e_pa : p.e_pa;
      f = e * L * delta;  // beta = 1, line contact
      df = e * L;
    }
  }
  if (d > height_) {
    f += kBoardStiffness * (d - height_);
    df += kBoardStiffness;
  }
}

double CuttingModel::threshold_n(double vz, double vx) const noexcept {
  const auto& p = food_.p;
  const bool skin = in_skin(c_);
  const double r_layer = skin ? p.skin_r_j_m2 : p.r_j_m2;
  const double e_loc = (skin && p.skin_e_pa > 0) ? p.skin_e_pa : p.e_pa;
  const double sy_loc = (skin && p.skin_sigma_y_pa > 0) ? p.skin_sigma_y_pa : p.sigma_y_pa;
  const double r_eff = r_layer * knife_.push_penalty * (1.0 + p.extensibility * (1.0 - knife_.trapping));
  const double xi = std::abs(vx) / std::max(vz, kMinPushSpeed);
  const double xi2 = xi * xi;
  const double eta = knife_.slicing_efficiency * p.chi;
  const double phi = 1.0 - eta * xi2 / (1.0 + xi2);
  const double psi = knife_.kerf_removal ? phi : 1.0;
  const double pw = std::min(e_loc * knife_.thickness_m / (2.0 * kWedgeLength), sy_loc);
  const double wedge = pw * knife_.thickness_m * 0.5;
  const double alpha = initiated_ ? 1.0 : knife_.alpha_init;
  double L;
  if (initiated_) {
    L = chord(c_);
  } else {
    L = p.shape == Shape::kBlock ? p.width_m
                                 : std::min(2.0 * std::sqrt(p.diameter_m * p.delta_i_m), p.diameter_m);
  }
  return L * (r_eff * food_.field(c_) * alpha * phi + wedge * psi) + p.c_v * L * std::max(vz, 0.0);
}

bool CuttingModel::complete() const noexcept {
  if (c_ >= height_ - 1e-4) return true;
  const bool at_board = d_e_ >= height_ - 3e-4;
  if (food_.p.foam) return at_board && c_ >= height_ - 0.01;
  return at_board;
}

ContactForces CuttingModel::step(const ContactInput& in) noexcept {
  ContactForces out;
  const auto& p = food_.p;
  const double vz = in.vz_down_mps;
  const double vx = in.vx_mps;
  const double speed = std::sqrt(vx * vx + vz * vz);

  // Flank friction from the contact of the previous step (explicit).
  double ffz = 0, ffx = 0;
  const double area = flank_area(std::min(d_e_, height_));
  if (area > 0 && speed > 0) {
    const double pw = std::min(p.e_pa * knife_.thickness_m / (2.0 * kWedgeLength), p.sigma_y_pa);
    const double n = kFrictionScale * pw * area;
    const double ff = (p.mu * n + p.tau_a_pa * area) * std::tanh(speed / kFrictionVel);
    ffz = ff * vz / speed;
    ffx = ff * vx / speed;
  }

  // Quasi-static balance through the structure: k_s (depth - d) - ffz = G(d), G convex and
  // increasing, so a bracketed Newton iteration from the last solution converges in a few steps.
  const double target = in.depth_m;
  double lo = std::min(target, 0.0) - 1.0;
  double hi = target + std::abs(ffz) / k_s_ + 1e-9;
  double d = std::clamp(d_e_, lo, hi);
  double g = 0, dg = 0;
  for (int it = 0; it < 12; ++it) {
    edge_force(d, g, dg);
    const double h = k_s_ * (target - d) - ffz - g;
    if (std::abs(h) < 1e-7) break;
    if (h > 0) {
      lo = d;
    } else {
      hi = d;
    }
    double nd = d + h / (k_s_ + dg);
    if (!(nd > lo && nd < hi)) nd = 0.5 * (lo + hi);
    d = nd;
  }
  edge_force(d, g, dg);
  double board = d > height_ ? kBoardStiffness * (d - height_) : 0.0;
  double f_edge = g - board;

  // Crack advance (return mapping): the edge force cannot exceed the propagation threshold.
  const double fc = threshold_n(vz, vx);
  if (f_edge > fc && c_ < height_) {
    // Edge force pinned at fc; board still piecewise linear in d.
    double dn = target - (fc + ffz) / k_s_;
    if (dn > height_) {
      dn = (k_s_ * target - ffz - fc + kBoardStiffness * height_) / (k_s_ + kBoardStiffness);
    }
    const double L = chord(std::min(std::max(dn, 0.0), height_));
    double cn;
    if (p.foam) {
      const double eps = std::min(foam_strain_for(fc, L), p.foam->eps_d - 1e-4);
      cn = (dn - eps * height_) / (1.0 - eps);
    } else {
      const double e = (in_skin(c_) && p.skin_e_pa > 0) ? p.skin_e_pa : p.e_pa;
      cn = dn - fc / (e * L);
    }
    cn = std::min(cn, height_);
    if (cn > c_) {
      c_ = cn;
      initiated_ = true;
      out.advancing = true;
    }
    d = dn;
    board = d > height_ ? kBoardStiffness * (d - height_) : 0.0;
    f_edge = fc;
  }
  d_e_ = d;

  out.edge_n = f_edge;
  out.board_n = board;
  out.friction_z_n = ffz;
  out.push_z_n = f_edge + board + ffz;

  // Horizontal: edge drag, the slicing share of fracture work, flank and board friction.
  const double sx = std::tanh(vx / kEdgeVel);
  double fx = knife_.edge_friction * f_edge * sx;
  if (out.advancing) {
    const double xi = std::abs(vx) / std::max(vz, kMinPushSpeed);
    const double eta = knife_.slicing_efficiency * p.chi;
    const double r_layer = in_skin(c_) ? p.skin_r_j_m2 : p.r_j_m2;
    const double r_eff =
        r_layer * knife_.push_penalty * (1.0 + p.extensibility * (1.0 - knife_.trapping));
    fx += sx * r_eff * chord(c_) * eta * xi / (1.0 + xi * xi);
  }
  fx += ffx + kBoardFriction * board * sx;
  out.push_x_n = fx;
  return out;
}

}  // namespace robocut::sim
