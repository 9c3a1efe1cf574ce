#include "robocut/learn/tuner.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "robocut/common/error.hpp"
#include "robocut/common/random.hpp"

namespace robocut::learn {

namespace {

void need(bool ok, const std::string& what) {
  if (!ok) throw UsageError("tuner: " + what);
}

double halton(int i, int base) {
  double f = 1, r = 0;
  while (i > 0) {
    f /= base;
    r += f * (i % base);
    i /= base;
  }
  return r;
}

double norm_pdf(double z) { return std::exp(-0.5 * z * z) / std::sqrt(2 * M_PI); }
double norm_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

}  // namespace

void TunerOptions::validate() const {
  const auto finite = [](double v) { return std::isfinite(v); };
  need(finite(fz_min_n) && finite(fz_max_n) && fz_min_n < fz_max_n && fz_max_n <= 0,
       "fz range must be finite with fz_min < fz_max <= 0 (got " + std::to_string(fz_min_n) + ", " +
           std::to_string(fz_max_n) + ")");
  need(finite(vs_min_cm_s) && finite(vs_max_cm_s) && vs_min_cm_s >= 0 && vs_min_cm_s < vs_max_cm_s,
       "vs range must be finite with 0 <= vs_min < vs_max (got " + std::to_string(vs_min_cm_s) +
           ", " + std::to_string(vs_max_cm_s) + ")");
  need(finite(start_fz_n) && start_fz_n >= fz_min_n && start_fz_n <= fz_max_n,
       "start fz " + std::to_string(start_fz_n) + " N is outside the range");
  need(finite(start_vs_cm_s) && start_vs_cm_s >= vs_min_cm_s && start_vs_cm_s <= vs_max_cm_s,
       "start vs " + std::to_string(start_vs_cm_s) + " cm/s is outside the range");
  need(initial >= 1 && initial <= 20,
       "initial must be in 1..20 (got " + std::to_string(initial) + ")");
  need(finite(peak_bound_n) && peak_bound_n >= 0, "peak_bound must be >= 0 (0: off)");
  need(peak_bound_n == 0 || peak_bound_n >= -fz_max_n,
       "peak_bound " + std::to_string(peak_bound_n) + " N is below every force in the range");
  need(finite(beta) && beta >= 0 && beta <= 10, "beta must be in 0..10");
  need(finite(xi) && xi >= 0 && xi <= 1, "xi must be in 0..1");
  need(grid >= 5 && grid <= 201, "grid must be in 5..201 (got " + std::to_string(grid) + ")");
}

SetPointTuner::SetPointTuner(const TunerOptions& opt) : opt_(opt) {
  opt_.validate();
  common::Rng rng(opt_.seed * 0x9E3779B97F4A7C15ULL + 17);
  const double ru = rng.uniform(), rv = rng.uniform();
  const double fz_span = opt_.fz_max_n - opt_.fz_min_n;
  design_.push_back((opt_.start_fz_n - opt_.fz_min_n) / fz_span);
  design_.push_back((opt_.start_vs_cm_s - opt_.vs_min_cm_s) /
                    (opt_.vs_max_cm_s - opt_.vs_min_cm_s));
  // Safe mode keeps the design's forces under the bound (a force loop's peak is near its target).
  const double u_lo = opt_.peak_bound_n > 0
                          ? std::clamp((-opt_.peak_bound_n - opt_.fz_min_n) / fz_span, 0.0, 1.0)
                          : 0.0;
  for (int i = 1; i < opt_.initial; ++i) {
    const double u = std::fmod(halton(i, 2) + ru, 1.0), v = std::fmod(halton(i, 3) + rv, 1.0);
    design_.push_back(u_lo + (1 - u_lo) * u);
    design_.push_back(v);
  }
}

SetPointTuner::Fit SetPointTuner::fit(const std::vector<double>& x, const std::vector<double>& y) {
  Fit f;
  f.n = static_cast<int>(y.size());
  f.x = x;
  if (f.n == 0) return f;
  double m = 0;
  for (const double v : y) m += v;
  m /= f.n;
  double var = 0;
  for (const double v : y) var += (v - m) * (v - m);
  var = f.n > 1 ? var / (f.n - 1) : 0;
  f.mean = m;
  f.scale = var > 1e-12 ? std::sqrt(var) : (std::abs(m) > 1e-6 ? 0.5 * std::abs(m) : 1.0);
  const int n = f.n;
  Eigen::VectorXd ys(n);
  for (int i = 0; i < n; ++i) ys(i) = (y[static_cast<std::size_t>(i)] - m) / f.scale;
  const double lengths[] = {0.08, 0.12, 0.18, 0.27, 0.4, 0.6, 0.9};
  const double noises[] = {1e-4, 1e-2, 0.05, 0.2};
  double best_lml = -std::numeric_limits<double>::infinity();
  for (const double l : lengths) {
    for (const double s2 : noises) {
      Eigen::MatrixXd k(n, n);
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const double du = x[2 * i] - x[2 * j], dv = x[2 * i + 1] - x[2 * j + 1];
          k(i, j) = std::exp(-(du * du + dv * dv) / (2 * l * l)) + (i == j ? s2 : 0.0);
        }
      }
      Eigen::LLT<Eigen::MatrixXd> llt(k);
      if (llt.info() != Eigen::Success) continue;
      const Eigen::VectorXd alpha = llt.solve(ys);
      const Eigen::MatrixXd lo = llt.matrixL();
      const double lml = -0.5 * ys.dot(alpha) - lo.diagonal().array().log().sum();
      if (lml > best_lml + 1e-12) {
        best_lml = lml;
        f.length = l;
        f.noise = s2;
        f.alpha.assign(alpha.data(), alpha.data() + n);
        f.chol.assign(static_cast<std::size_t>(n) * n, 0.0);
        for (int i = 0; i < n; ++i)
          for (int j = 0; j <= i; ++j) f.chol[static_cast<std::size_t>(i) * n + j] = lo(i, j);
      }
    }
  }
  return f;
}

void SetPointTuner::predict(const Fit& f, double u, double v, double& mean, double& sd) {
  if (f.n == 0 || f.alpha.empty()) {
    mean = f.mean;
    sd = f.scale;
    return;
  }
  const int n = f.n;
  Eigen::VectorXd ks(n);
  for (int i = 0; i < n; ++i) {
    const double du = u - f.x[2 * i], dv = v - f.x[2 * i + 1];
    ks(i) = std::exp(-(du * du + dv * dv) / (2 * f.length * f.length));
  }
  double mu = 0;
  for (int i = 0; i < n; ++i) mu += ks(i) * f.alpha[static_cast<std::size_t>(i)];
  // v = L^-1 k*: forward substitution.
  Eigen::VectorXd w(n);
  for (int i = 0; i < n; ++i) {
    double s = ks(i);
    for (int j = 0; j < i; ++j) s -= f.chol[static_cast<std::size_t>(i) * n + j] * w(j);
    w(i) = s / f.chol[static_cast<std::size_t>(i) * n + i];
  }
  const double var = std::max(1.0 - w.squaredNorm(), 1e-12);
  mean = f.mean + f.scale * mu;
  sd = f.scale * std::sqrt(var);
}

void SetPointTuner::refit() {
  std::vector<double> x, r, pk;
  const double fz_span = opt_.fz_max_n - opt_.fz_min_n;
  const double vs_span = opt_.vs_max_cm_s - opt_.vs_min_cm_s;
  for (const auto& t : trials_) {
    x.push_back((t.fz_n - opt_.fz_min_n) / fz_span);
    x.push_back((t.vs_cm_s - opt_.vs_min_cm_s) / vs_span);
    r.push_back(t.reward);
    pk.push_back(t.peak_fz_n - std::abs(t.fz_n));
  }
  r_fit_ = fit(x, r);
  if (opt_.peak_bound_n > 0) {
    peak_fit_ = fit(x, pk);
  }
}

void SetPointTuner::tell(const TunerTrial& t) {
  need(std::isfinite(t.fz_n) && std::isfinite(t.vs_cm_s) && std::isfinite(t.reward) &&
           std::isfinite(t.peak_fz_n),
       "a trial with a non-finite value");
  TunerTrial c = t;
  c.fz_n = std::clamp(c.fz_n, opt_.fz_min_n, opt_.fz_max_n);
  c.vs_cm_s = std::clamp(c.vs_cm_s, opt_.vs_min_cm_s, opt_.vs_max_cm_s);
  c.peak_fz_n = std::abs(c.peak_fz_n);
  trials_.push_back(c);
  refit();
}

TunerPoint SetPointTuner::predict(double fz_n, double vs_cm_s) const {
  TunerPoint p;
  p.fz_n = fz_n;
  p.vs_cm_s = vs_cm_s;
  predict(r_fit_, (fz_n - opt_.fz_min_n) / (opt_.fz_max_n - opt_.fz_min_n),
          (vs_cm_s - opt_.vs_min_cm_s) / (opt_.vs_max_cm_s - opt_.vs_min_cm_s), p.mean, p.sd);
  return p;
}

TunerPoint SetPointTuner::next() const {
  const double fz_span = opt_.fz_max_n - opt_.fz_min_n;
  const double vs_span = opt_.vs_max_cm_s - opt_.vs_min_cm_s;
  const std::size_t k = trials_.size();
  if (k < design_.size() / 2) {
    TunerPoint p;
    p.fz_n = opt_.fz_min_n + design_[2 * k] * fz_span;
    p.vs_cm_s = opt_.vs_min_cm_s + design_[2 * k + 1] * vs_span;
    p.design = true;
    return p;
  }
  // The incumbent: the highest posterior mean among the tried points (robust to noisy R).
  double incumbent = -std::numeric_limits<double>::infinity();
  for (const auto& t : trials_) {
    double m = 0, s = 0;
    predict(r_fit_, (t.fz_n - opt_.fz_min_n) / fz_span, (t.vs_cm_s - opt_.vs_min_cm_s) / vs_span, m,
            s);
    incumbent = std::max(incumbent, m);
  }
  const bool safe = opt_.peak_bound_n > 0;
  TunerPoint best, safest;
  best.ei = -1;
  double safest_ucb = std::numeric_limits<double>::infinity();
  for (int i = 0; i < opt_.grid; ++i) {
    for (int j = 0; j < opt_.grid; ++j) {
      const double u = static_cast<double>(i) / (opt_.grid - 1);
      const double v = static_cast<double>(j) / (opt_.grid - 1);
      const double fz = opt_.fz_min_n + u * fz_span, vs = opt_.vs_min_cm_s + v * vs_span;
      double m = 0, s = 0;
      predict(r_fit_, u, v, m, s);
      if (safe) {
        double pm = 0, ps = 0;
        predict(peak_fit_, u, v, pm, ps);
        const double ucb = std::abs(fz) + pm + opt_.beta * ps;
        if (ucb < safest_ucb) {
          safest_ucb = ucb;
          safest = {fz, vs, m, s, 0, false, true};
        }
        if (ucb > opt_.peak_bound_n) continue;
      }
      const double imp = m - incumbent - opt_.xi * r_fit_.scale;
      const double z = s > 0 ? imp / s : 0;
      const double ei = s > 0 ? imp * norm_cdf(z) + s * norm_pdf(z) : std::max(imp, 0.0);
      if (ei > best.ei) best = {fz, vs, m, s, ei, false, false};
    }
  }
  if (best.ei < 0) return safest;  // nothing predicted safe
  return best;
}

TunerPoint SetPointTuner::best() const {
  TunerPoint b;
  b.fz_n = opt_.start_fz_n;
  b.vs_cm_s = opt_.start_vs_cm_s;
  b.mean = -std::numeric_limits<double>::infinity();
  bool any = false;
  for (const auto& t : trials_) {
    if (!t.cut) continue;
    if (opt_.peak_bound_n > 0 && t.peak_fz_n > opt_.peak_bound_n) continue;
    const TunerPoint p = predict(t.fz_n, t.vs_cm_s);
    if (p.mean > b.mean) {
      b = p;
      any = true;
    }
  }
  if (!any) {
    b = predict(opt_.start_fz_n, opt_.start_vs_cm_s);
  }
  return b;
}

}  // namespace robocut::learn
