#include "robocut/sim/cutting_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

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
  s.redraw_field(field_seed(seed, 0));
  return s;
}

std::uint64_t FoodSample::field_seed(std::uint64_t sample_seed, int slice) {
  return sample_seed * 1315423911ULL + static_cast<std::uint64_t>(slice) + 1;
}

void FoodSample::redraw_field(std::uint64_t seed) {
  // AR(1) along depth: unit variance, correlation length p.variability.correlation_m.
  common::Rng rng(seed * 0x9E3779B97F4A7C15ULL + 17);
  const double a = std::exp(-kFieldStep / p.variability.correlation_m);
  const double b = std::sqrt(1.0 - a * a);
  std::array<double, kFieldN + 1> n;
  rng.table_normals(n.data(), kFieldN + 1);
  double x = n[kFieldN];
  for (int i = 0; i < kFieldN; ++i) {
    x = a * x + b * n[static_cast<std::size_t>(i)];
    const double hv = 1.0 + p.variability.heterogeneity * x;
    h[static_cast<std::size_t>(i)] = static_cast<float>(std::clamp(hv, 0.5, 1.6));
  }
}

double FoodSample::field(double c) const noexcept {
  int i = static_cast<int>(c * (1.0 / kFieldStep));
  i = std::clamp(i, 0, kFieldN - 1);
  return h[static_cast<std::size_t>(i)];
}

// ---------------------------------------------------------------------------------------------
// CuttingModel

CuttingModel::CuttingModel(const FoodSample& food, const KnifeParams& knife, double k_s)
    : food_(food), knife_(knife), k_s_(k_s), inv_k_s_(1.0 / k_s), height_(food.p.cut_height_m()) {
  table_scale_ = kTableN / height_;
  for (int i = 0; i <= kTableN; ++i) {
    area_[static_cast<std::size_t>(i)] = flank_area_exact(height_ * i / kTableN);
    chord_[static_cast<std::size_t>(i)] = chord_exact(height_ * i / kTableN);
  }
  const auto& p = food.p;
  const double pen = knife.push_penalty * (1.0 + p.extensibility * (1.0 - knife.trapping));
  auto make = [&](double e, double sy, double r) {
    Layer l;
    l.e = e;
    l.r_eff = r * pen;
    const double pw = std::min(e * knife.thickness_m / (2.0 * kWedgeLength), sy);
    l.wedge = pw * knife.thickness_m * 0.5;
    return l;
  };
  flesh_ = make(p.e_pa, p.sigma_y_pa, p.r_j_m2);
  skin_ = make(p.skin_e_pa > 0 ? p.skin_e_pa : p.e_pa,
               p.skin_sigma_y_pa > 0 ? p.skin_sigma_y_pa : p.sigma_y_pa, p.skin_r_j_m2);
  eta_ = knife.slicing_efficiency * p.chi;
  init_chord_ = p.shape == Shape::kBlock
                    ? p.width_m
                    : std::min(2.0 * std::sqrt(p.diameter_m * p.delta_i_m), p.diameter_m);
  friction_pw_ = std::min(p.e_pa * knife.thickness_m / (2.0 * kWedgeLength), p.sigma_y_pa);
  // Skin at the top, and on round foods at the bottom too (the far side of the peel).
  const double inf = std::numeric_limits<double>::infinity();
  const bool skin = p.skin_r_j_m2 > 0 && p.skin_t_m > 0;
  skin_top_ = skin ? p.skin_t_m : -inf;
  skin_bottom_ = skin && p.shape == Shape::kCylinder ? height_ - p.skin_t_m : inf;
}

void CuttingModel::reset_cut() noexcept {
  c_ = 0;
  d_e_ = -1;
  slip_ = 0;
  initiated_ = false;
}

double CuttingModel::chord(double s) const noexcept {
  if (s <= 0) return chord_[0];
  if (s >= height_) return chord_[kTableN];
  const double u = s * table_scale_;
  const int i = static_cast<int>(u);
  const double w = u - i;
  return chord_[static_cast<std::size_t>(i)] * (1 - w) +
         chord_[static_cast<std::size_t>(i) + 1] * w;
}

double CuttingModel::chord_exact(double s) const noexcept {
  const auto& p = food_.p;
  if (p.shape == Shape::kBlock) return p.width_m;
  const double D = p.diameter_m;
  s = std::clamp(s, 0.0, D);
  return std::max(2.0 * std::sqrt(s * (D - s)), 1e-3);
}

double CuttingModel::flank_area(double d) const noexcept {
  if (d <= 0) return 0;
  if (d >= height_) return area_[kTableN];
  const double u = d * table_scale_;
  const int i = static_cast<int>(u);
  const double w = u - i;
  return area_[static_cast<std::size_t>(i)] * (1 - w) + area_[static_cast<std::size_t>(i) + 1] * w;
}

double CuttingModel::flank_area_exact(double d) const noexcept {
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

bool CuttingModel::in_skin(double c) const noexcept { return c < skin_top_ || c > skin_bottom_; }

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
      const double e = layer(c_).e;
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
  const Layer& l = layer(c_);
  // xi = |vx| / vz_eff;  xi^2 / (1 + xi^2) = vx^2 / (vx^2 + vz_eff^2): one division.
  const double vze = std::max(vz, kMinPushSpeed);
  const double vx2 = vx * vx;
  const double phi = 1.0 - eta_ * vx2 / (vx2 + vze * vze);
  const double psi = knife_.kerf_removal ? phi : 1.0;
  const double alpha = initiated_ ? 1.0 : knife_.alpha_init;
  const double L = initiated_ ? chord(c_) : init_chord_;
  return L * (l.r_eff * food_.field(c_) * alpha * phi + l.wedge * psi) +
         food_.p.c_v * L * std::max(vz, 0.0);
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
  const double speed2 = vx * vx + vz * vz;

  // Dahl pre-sliding state of the horizontal drag: ds/dx = (1 - s sgn(dx)) / x_pre, integrated
  // exactly over the step's travel. It replaces sgn(v_x) in every horizontal friction term. It
  // is the deflection of tissue stuck to the blade, so only travel in contact loads it: out of
  // contact at the previous step (the edge above the food's top) the state is zero, whatever the
  // blade does in the air (a move to the next slice's x left it saturated until 2026-12-25).
  const bool touching = d_e_ > 0.0;
  const double dx = touching ? vx * in.dt_s : 0.0;
  if (!touching) slip_ = 0.0;
  // Once saturated (slip_ exactly +-1 after about 37 x_pre of travel) the update is the identity:
  // the exponential is skipped. At a constant stroke speed its argument repeats: kept.
  const auto decay = [this](double arg) noexcept {
    if (arg != decay_arg_) {
      decay_arg_ = arg;
      decay_ = std::exp(arg);
    }
    return decay_;
  };
  if (dx > 0) {
    if (slip_ != 1.0) slip_ = 1.0 - (1.0 - slip_) * decay(-dx * (1.0 / kPreSlide));
  } else if (dx < 0) {
    if (slip_ != -1.0) slip_ = -1.0 + (1.0 + slip_) * decay(dx * (1.0 / kPreSlide));
  }
  const double sx = slip_;

  // Flank friction from the contact of the previous step (explicit).
  double ffz = 0, ffx = 0;
  const double area = flank_area(std::min(d_e_, height_));
  if (area > 0 && speed2 > 0) {
    // Coulomb friction against the relative velocity, regularised as v / sqrt(v0^2 + |v|^2)
    // (the smooth sign of |v| / v0 times the unit vector v / |v|, folded into one root).
    const double n = kFrictionScale * friction_pw_ * area;
    const double ff = p.mu * n + p.tau_a_pa * area;
    const double inv = ff / std::sqrt(kFrictionVel * kFrictionVel + speed2);
    ffz = inv * vz;
    ffx = inv * std::abs(vx) * sx;
  }

  // Quasi-static balance through the structure: k_s (depth - d) - ffz = G(d), with G the edge
  // force (crack at c_, no advance) plus the board.
  const double target = in.depth_m;
  double d, g;
  if (!p.foam) {
    // G is piecewise linear once the contact stiffness E L uses the chord at the last edge
    // depth (it moves by micrometres per step): solve it in closed form, segment by segment.
    const double K = layer(c_).e * chord(std::clamp(d_e_, 0.0, height_));
    const double rhs = k_s_ * target - ffz;
    d = rhs * inv_k_s_;  // edge not touching (d <= c)
    if (d > c_ && d > 0.0) {
      const double c0 = std::max(c_, 0.0);
      d = (rhs + K * c0) / (k_s_ + K);  // indenting
      if (d > height_)
        d = (rhs + K * c0 + kBoardStiffness * height_) / (k_s_ + K + kBoardStiffness);
    }
    g = k_s_ * (target - d) - ffz;
  } else {
    // Foam: convex G, bracketed Newton from the last solution.
    double lo = std::min(target, 0.0) - 1.0;
    double hi = target + std::abs(ffz) / k_s_ + 1e-9;
    d = std::clamp(d_e_, lo, hi);
    double dg = 0;
    g = 0;
    for (int it = 0; it < 12; ++it) {
      edge_force(d, g, dg);
      const double h = k_s_ * (target - d) - ffz - g;
      if (std::abs(h) < 1e-5) break;  // 10 uN: far below sensor resolution
      if (h > 0) {
        lo = d;
      } else {
        hi = d;
      }
      double nd = d + h / (k_s_ + dg);
      if (!(nd > lo && nd < hi)) nd = 0.5 * (lo + hi);
      d = nd;
      if (it == 11) edge_force(d, g, dg);
    }
  }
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
      cn = dn - fc / (layer(c_).e * L);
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
  double fx = knife_.edge_friction * f_edge * sx;
  if (out.advancing) {
    // xi / (1 + xi^2) = |vx| vz_eff / (vx^2 + vz_eff^2)
    const double vze = std::max(vz, kMinPushSpeed);
    const double share = std::abs(vx) * vze / (vx * vx + vze * vze);
    fx += sx * layer(c_).r_eff * chord(c_) * eta_ * share;
  }
  fx += ffx + kBoardFriction * board * sx;
  out.push_x_n = fx;
  return out;
}

}  // namespace robocut::sim
