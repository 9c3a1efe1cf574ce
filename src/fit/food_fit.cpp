#include "robocut/fit/food_fit.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <sstream>

#include "robocut/common/error.hpp"
#include "robocut/common/knife.hpp"
#include "robocut/control/butterworth.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/sim/cutting_model.hpp"

namespace robocut::fit {
namespace {

struct Param {
  const char* name;
  double sim::FoodParams::*member;
  double lo, hi;  // absolute bounds (0: from the bound factor)
};

const Param kParams[] = {
    {"r_j_m2", &sim::FoodParams::r_j_m2, 0, 0},
    {"e_pa", &sim::FoodParams::e_pa, 0, 0},
    {"sigma_y_pa", &sim::FoodParams::sigma_y_pa, 0, 0},
    {"skin_r_j_m2", &sim::FoodParams::skin_r_j_m2, 0, 0},
    {"skin_e_pa", &sim::FoodParams::skin_e_pa, 0, 0},
    {"mu", &sim::FoodParams::mu, 0.01, 2.0},
    {"chi", &sim::FoodParams::chi, 0.01, 1.0},
    {"c_v", &sim::FoodParams::c_v, 0, 0},
    {"tau_a_pa", &sim::FoodParams::tau_a_pa, 0, 0},
    {"extensibility", &sim::FoodParams::extensibility, 0, 0},
};

const Param& param(const std::string& name) {
  for (const auto& p : kParams)
    if (name == p.name) return p;
  std::string known;
  for (const auto& p : kParams) known += (known.empty() ? "" : ", ") + std::string(p.name);
  throw UsageError("cannot fit '" + name + "': the fittable parameters are " + known);
}

double median_dt(const std::vector<double>& t) {
  std::vector<double> d;
  for (std::size_t i = 1; i < t.size(); ++i) d.push_back(t[i] - t[i - 1]);
  if (d.empty()) return 0.01;
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// The recorded motion through the contact law and the measurement filter: the force the
// sensor chain would have reported at each row (task frame: pressing down negative).
void simulate(const sim::FoodParams& food, const sim::KnifeParams& knife, const CutTrace& tr,
              const FitSpec& spec, std::vector<double>& fz, std::vector<double>& fx) {
  const std::size_t n = tr.t_s.size();
  fz.assign(n, 0.0);
  fx.assign(n, 0.0);
  // The nominal food with the mean toughness field (h = 1): a recorded slice's own field is
  // unknown, its variation is part of the residual.
  sim::FoodParams nominal = food;
  nominal.variability.heterogeneity = 0;
  const sim::FoodSample s = sim::FoodSample::draw(nominal, 1, false);
  sim::CuttingModel m(s, knife, spec.structure_stiffness_n_m);
  constexpr double kSubHz = 1000;  // the plant's physics step and the sensor's rate
  control::Butterworth2 bz(spec.filter_cutoff_hz, kSubHz), bx(spec.filter_cutoff_hz, kSubHz);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double dt = tr.t_s[i + 1] - tr.t_s[i];
    if (dt <= 0) {
      fz[i + 1] = fz[i];
      fx[i + 1] = fx[i];
      continue;
    }
    const int sub = std::max(1, static_cast<int>(std::lround(dt * kSubHz)));
    const double h = dt / sub;
    sim::ContactInput in;
    in.vz_down_mps = (tr.depth_m[i + 1] - tr.depth_m[i]) / dt;
    in.vx_mps = (tr.x_m[i + 1] - tr.x_m[i]) / dt;
    in.dt_s = h;
    double z = 0, x = 0;
    for (int k = 1; k <= sub; ++k) {
      in.depth_m = tr.depth_m[i] + (tr.depth_m[i + 1] - tr.depth_m[i]) * k / sub;
      sim::ContactForces f{};
      if (in.depth_m > -0.05) f = m.step(in);
      z = bz.rt_step(-f.push_z_n);
      x = bx.rt_step(f.push_x_n);
    }
    fz[i + 1] = z;
    fx[i + 1] = x;
  }
}

// One trace's predictions at a parameter vector, and their finite-difference derivatives,
// computed once per distinct vector and shared by the trace's per-row residual blocks.
class TraceModel {
 public:
  TraceModel(const sim::FoodParams& prior, const sim::KnifeParams& knife, const CutTrace& tr,
             const FitSpec& spec, std::vector<const Param*> free)
      : prior_(prior), knife_(knife), tr_(tr), spec_(spec), free_(std::move(free)) {}

  sim::FoodParams at(const double* theta) const {
    sim::FoodParams f = prior_;
    for (std::size_t j = 0; j < free_.size(); ++j)
      f.*(free_[j]->member) = prior_.*(free_[j]->member) * std::exp(theta[j]);
    return f;
  }

  void ensure(const double* theta, bool jac) {
    const std::size_t k = free_.size();
    const bool same = key_.size() == k && std::equal(key_.begin(), key_.end(), theta);
    if (!same) {
      key_.assign(theta, theta + k);
      simulate(at(theta), knife_, tr_, spec_, pz_, px_);
      have_jac_ = false;
    }
    if (jac && !have_jac_) {
      dz_.assign(k, {});
      dx_.assign(k, {});
      std::vector<double> th(theta, theta + k), zp, xp, zm, xm;
      constexpr double kH = 1e-3;
      for (std::size_t j = 0; j < k; ++j) {
        th[j] = theta[j] + kH;
        simulate(at(th.data()), knife_, tr_, spec_, zp, xp);
        th[j] = theta[j] - kH;
        simulate(at(th.data()), knife_, tr_, spec_, zm, xm);
        th[j] = theta[j];
        dz_[j].resize(zp.size());
        dx_[j].resize(zp.size());
        for (std::size_t i = 0; i < zp.size(); ++i) {
          dz_[j][i] = (zp[i] - zm[i]) / (2 * kH);
          dx_[j][i] = (xp[i] - xm[i]) / (2 * kH);
        }
      }
      have_jac_ = true;
    }
  }
  const std::vector<double>& pz() const { return pz_; }
  const std::vector<double>& px() const { return px_; }
  double dz(std::size_t j, std::size_t i) const { return dz_[j][i]; }
  double dx(std::size_t j, std::size_t i) const { return dx_[j][i]; }
  std::size_t k() const { return free_.size(); }
  const CutTrace& trace() const { return tr_; }

 private:
  const sim::FoodParams& prior_;
  const sim::KnifeParams& knife_;
  const CutTrace& tr_;
  const FitSpec& spec_;
  std::vector<const Param*> free_;
  std::vector<double> key_, pz_, px_;
  std::vector<std::vector<double>> dz_, dx_;
  bool have_jac_ = false;
};

// Row i of a trace: (Fz, Fx) residuals; parameter blocks: the food (k), the trace's nuisance
// (Fz offset, Fz drift per second about the trace's middle, Fx offset).
class RowCost final : public ceres::CostFunction {
 public:
  RowCost(TraceModel& m, std::size_t row, double t_mid)
      : m_(m), i_(row), tc_(m.trace().t_s[row] - t_mid) {
    set_num_residuals(2);
    mutable_parameter_block_sizes()->push_back(static_cast<int>(m.k()));
    mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    m_.ensure(p[0], J != nullptr && J[0] != nullptr);
    const auto& tr = m_.trace();
    const double* b = p[1];
    r[0] = m_.pz()[i_] + b[0] + b[1] * tc_ - tr.fz_n[i_];
    r[1] = m_.px()[i_] + b[2] - tr.fx_n[i_];
    if (J != nullptr) {
      const std::size_t k = m_.k();
      if (J[0] != nullptr) {
        for (std::size_t j = 0; j < k; ++j) {
          J[0][j] = m_.dz(j, i_);
          J[0][k + j] = m_.dx(j, i_);
        }
      }
      if (J[1] != nullptr) {
        J[1][0] = 1;
        J[1][1] = tc_;
        J[1][2] = 0;
        J[1][3] = 0;
        J[1][4] = 0;
        J[1][5] = 1;
      }
    }
    return true;
  }

 private:
  TraceModel& m_;
  std::size_t i_;
  double tc_;
};

// Least-squares offset and drift of Fz (and offset of Fx) for fixed predictions.
double rms_with_best_nuisance(const CutTrace& tr, const std::vector<double>& pz,
                              const std::vector<double>& px, std::vector<double>* fz_out,
                              std::vector<double>* fx_out) {
  const std::size_t n = tr.t_s.size();
  const double tm = 0.5 * (tr.t_s.front() + tr.t_s.back());
  double s1 = 0, st = 0, stt = 0, sr = 0, str = 0, sx = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = tr.t_s[i] - tm, rz = tr.fz_n[i] - pz[i];
    s1 += 1;
    st += t;
    stt += t * t;
    sr += rz;
    str += t * rz;
    sx += tr.fx_n[i] - px[i];
  }
  const double det = s1 * stt - st * st;
  const double b1 = det > 1e-12 ? (s1 * str - st * sr) / det : 0;
  const double b0 = (sr - b1 * st) / s1, bx = sx / s1;
  double ss = 0;
  if (fz_out) fz_out->resize(n);
  if (fx_out) fx_out->resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = tr.t_s[i] - tm;
    const double ez = pz[i] + b0 + b1 * t - tr.fz_n[i], ex = px[i] + bx - tr.fx_n[i];
    ss += ez * ez + ex * ex;
    if (fz_out) (*fz_out)[i] = pz[i] + b0 + b1 * t;
    if (fx_out) (*fx_out)[i] = px[i] + bx;
  }
  return std::sqrt(ss / (2.0 * static_cast<double>(n)));
}

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.6g", v);
  std::string s = b;
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

}  // namespace

const std::vector<std::string>& fittable_parameters() {
  static const std::vector<std::string> v = [] {
    std::vector<std::string> r;
    for (const auto& p : kParams) r.emplace_back(p.name);
    return r;
  }();
  return v;
}

void FitSpec::validate(const sim::FoodParams& prior) const {
  if (free.empty()) throw UsageError("no parameter is free: --free needs at least one");
  for (std::size_t i = 0; i < free.size(); ++i) {
    const Param& p = param(free[i]);
    for (std::size_t j = 0; j < i; ++j)
      if (free[j] == free[i]) throw UsageError("'" + free[i] + "' is listed twice in --free");
    if (!(prior.*(p.member) > 0)) {
      throw UsageError("cannot fit '" + free[i] + "': the template's value is " +
                       num(prior.*(p.member)) +
                       " (the fit scales the template's value; give the template a positive one)");
    }
  }
  if (!(huber_n > 0) || !(bound_factor > 1) || max_iterations < 1 || !(filter_cutoff_hz > 0) ||
      !(structure_stiffness_n_m > 0))
    throw UsageError("fit options out of range");
}

std::vector<CutTrace> load_traces(const std::string& log_path, const sim::FoodParams& tmpl,
                                  const sim::KnifeLibrary& knives) {
  log::SessionLogReader rd(log_path);
  const auto& meta = rd.metadata();
  double board_z = 0;
  if (auto it = meta.find("board_z_m"); it != meta.end()) board_z = std::stod(it->second);
  const auto edge_z = [&](sim::KnifeId k) {
    const std::string key = std::string("edge_offset_") + sim::knife_name(k) + "_m";
    if (auto it = meta.find(key); it != meta.end()) {
      double v[3] = {0, 0, 0};
      if (std::sscanf(it->second.c_str(), "%lf,%lf,%lf", &v[0], &v[1], &v[2]) == 3) return v[2];
    }
    return -knives.get(k).edge_offset_m;
  };
  const double top = board_z + tmpl.cut_height_m();
  std::vector<CutTrace> out;
  CutTrace cur;
  bool in_window = false;
  int slice = -1;
  log::LogRecord r;
  const auto knife_of = [&](const log::LogRecord& rec) {
    if (auto it = meta.find("knife");
        it != meta.end() && (it->second == "fruit" || it->second == "serrated"))
      return sim::parse_knife(it->second);
    const auto d = common::knife_down(rec.q6_rad);
    return d && *d == common::Knife::kSerrated ? sim::KnifeId::kSerrated : sim::KnifeId::kFruit;
  };
  const auto emit = [&] {
    if (cur.t_s.size() >= 20) {
      cur.dt_s = median_dt(cur.t_s);
      cur.source = log_path + " (slice " + std::to_string(slice + 1) + ")";
      out.push_back(cur);
    }
    cur = CutTrace{};
    in_window = false;
  };
  while (rd.next(r)) {
    const bool cutting = r.phase == common::Phase::kCutting;
    const bool approach = r.phase == common::Phase::kApproach;
    const sim::KnifeId k = knife_of(r);
    const double depth = top - (r.tcp_pose[2] + edge_z(k));
    if (!in_window && (approach || cutting) && depth > -0.002) {
      in_window = true;
      cur.knife = k;
    }
    if (in_window) {
      if (!(approach || cutting)) {
        emit();
        continue;
      }
      if (cutting) slice = r.slice;
      cur.t_s.push_back(r.t_s);
      cur.depth_m.push_back(depth);
      cur.fz_n.push_back(r.wrench[2]);
      cur.fx_n.push_back(r.wrench[0]);
      cur.x_m.push_back(r.tcp_pose[0]);
    }
  }
  if (in_window) emit();
  if (out.empty()) {
    throw InsufficientDataError(
        log_path + ": no slice to fit (no approach and cutting phase reaching the food's top at " +
        num(top) + " m; is the template's height right?)");
  }
  return out;
}

double rms_residual(const sim::FoodParams& food, const sim::KnifeLibrary& knives,
                    const CutTrace& trace, const FitSpec& spec, std::vector<double>* fz_pred,
                    std::vector<double>* fx_pred) {
  std::vector<double> pz, px;
  simulate(food, knives.get(trace.knife), trace, spec, pz, px);
  return rms_with_best_nuisance(trace, pz, px, fz_pred, fx_pred);
}

namespace {

struct Solved {
  std::vector<double> theta;
  double cost = 0;
  ceres::Solver::Summary summary;
  std::vector<double> cov;  // k x k, log space, scaled; -1 where unavailable
  std::vector<double> lo, hi;
};

Solved solve_from(const sim::FoodParams& prior, const sim::KnifeLibrary& knives,
                  const std::vector<CutTrace>& traces, const FitSpec& spec,
                  const std::vector<const Param*>& free, std::vector<double> theta0,
                  bool covariance) {
  const std::size_t k = free.size();
  Solved out;
  out.theta = std::move(theta0);
  std::vector<std::array<double, 3>> nuisance(traces.size(), {0, 0, 0});
  std::vector<std::unique_ptr<TraceModel>> models;
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  for (std::size_t t = 0; t < traces.size(); ++t) {
    models.push_back(
        std::make_unique<TraceModel>(prior, knives.get(traces[t].knife), traces[t], spec, free));
    const double tm = 0.5 * (traces[t].t_s.front() + traces[t].t_s.back());
    for (std::size_t i = 0; i < traces[t].t_s.size(); ++i) {
      problem.AddResidualBlock(new RowCost(*models.back(), i, tm),
                               new ceres::HuberLoss(spec.huber_n), out.theta.data(),
                               nuisance[t].data());
    }
  }
  out.lo.resize(k);
  out.hi.resize(k);
  for (std::size_t j = 0; j < k; ++j) {
    const double p0 = prior.*(free[j]->member);
    double lo = -std::log(spec.bound_factor), hi = std::log(spec.bound_factor);
    if (free[j]->hi > 0) {
      lo = std::log(free[j]->lo / p0);
      hi = std::log(free[j]->hi / p0);
    }
    out.lo[j] = lo;
    out.hi[j] = hi;
    out.theta[j] = std::clamp(out.theta[j], lo, hi);
    problem.SetParameterLowerBound(out.theta.data(), static_cast<int>(j), lo);
    problem.SetParameterUpperBound(out.theta.data(), static_cast<int>(j), hi);
  }
  ceres::Solver::Options so;
  so.max_num_iterations = spec.max_iterations;
  so.linear_solver_type = ceres::DENSE_QR;
  so.num_threads = 1;  // the residual blocks share each trace's simulation cache
  so.function_tolerance = 1e-7;
  so.parameter_tolerance = 1e-6;
  ceres::Solve(so, &problem, &out.summary);
  out.cost = out.summary.final_cost;
  out.cov.assign(k * k, -1.0);
  if (covariance) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;  // report, do not fail, on a rank-deficient Jacobian
    ceres::Covariance c(co);
    std::vector<std::pair<const double*, const double*>> blocks{
        {out.theta.data(), out.theta.data()}};
    if (c.Compute(blocks, &problem) &&
        c.GetCovarianceBlock(out.theta.data(), out.theta.data(), out.cov.data())) {
      std::size_t m = 0;
      for (const auto& tr : traces) m += 2 * tr.t_s.size();
      const double dof = static_cast<double>(m) - static_cast<double>(k + 3 * traces.size());
      const double s2 = dof > 0 ? 2 * out.cost / dof : 1;
      for (double& v : out.cov) v *= s2;
    } else {
      std::fill(out.cov.begin(), out.cov.end(), -1.0);
    }
  }
  return out;
}

}  // namespace

FitResult fit_food(const sim::FoodParams& prior, const sim::KnifeLibrary& knives,
                   const std::vector<CutTrace>& traces, const FitSpec& spec) {
  spec.validate(prior);
  if (traces.empty())
    throw InsufficientDataError(
        "no recorded slice to fit: the logs hold no cutting phase (record a session with cuts)");
  std::vector<const Param*> free;
  for (const auto& n : spec.free) free.push_back(&param(n));
  const std::size_t k = free.size();
  const auto at = [&](const std::vector<double>& th) {
    sim::FoodParams f = prior;
    for (std::size_t j = 0; j < k; ++j)
      f.*(free[j]->member) = prior.*(free[j]->member) * std::exp(th[j]);
    return f;
  };
  // The force residual is not convex in the parameters (crack initiation, friction regimes):
  // rank a coarse grid of starts (x 1/3 .. 3 of the prior in log steps) by their residual with
  // the best offsets, then refine the best few with Ceres and keep the lowest cost.
  std::vector<std::vector<double>> starts;
  {
    const int per = k <= 2 ? 7 : (k <= 3 ? 5 : 3);
    const double span = std::log(3.0);
    std::vector<int> idx(k, 0);
    for (;;) {
      std::vector<double> th(k);
      for (std::size_t j = 0; j < k; ++j) th[j] = -span + 2 * span * idx[j] / (per - 1);
      starts.push_back(th);
      std::size_t j = 0;
      while (j < k && ++idx[j] == per) idx[j++] = 0;
      if (j == k || starts.size() >= 800) break;
    }
  }
  std::vector<std::pair<double, std::size_t>> ranked;
  for (std::size_t s = 0; s < starts.size(); ++s) {
    const sim::FoodParams f = at(starts[s]);
    double ss = 0;
    for (const auto& tr : traces) {
      const double r = rms_residual(f, knives, tr, spec);
      ss += r * r * static_cast<double>(tr.t_s.size());
    }
    ranked.emplace_back(ss, s);
  }
  ranked.emplace_back(-1, starts.size());  // the prior itself always
  starts.emplace_back(k, 0.0);
  std::sort(ranked.begin(), ranked.end());
  Solved best;
  bool have = false;
  for (std::size_t r = 0; r < ranked.size() && r < 4; ++r) {
    Solved s = solve_from(prior, knives, traces, spec, free, starts[ranked[r].second], false);
    if (!have || s.cost < best.cost) {
      best = std::move(s);
      have = true;
    }
  }
  best = solve_from(prior, knives, traces, spec, free, best.theta, true);  // + covariance

  FitResult res;
  res.iterations = static_cast<int>(best.summary.iterations.size());
  res.converged = best.summary.termination_type == ceres::CONVERGENCE;
  res.report = best.summary.BriefReport();
  res.fitted = at(best.theta);
  for (std::size_t j = 0; j < k; ++j) {
    ParamEstimate e;
    e.name = free[j]->name;
    e.prior = prior.*(free[j]->member);
    e.value = res.fitted.*(free[j]->member);
    const double v = best.cov[j * k + j];
    e.rel_sd = v > 0 && std::isfinite(v) ? std::sqrt(v) : -1;
    e.at_bound = best.theta[j] <= best.lo[j] + 1e-6 || best.theta[j] >= best.hi[j] - 1e-6;
    res.params.push_back(e);
  }
  for (const auto& tr : traces) {
    res.rms_prior_n.push_back(rms_residual(prior, knives, tr, spec));
    res.rms_fit_n.push_back(rms_residual(res.fitted, knives, tr, spec));
  }
  return res;
}

std::string food_toml(const sim::FoodParams& f, const std::string& id,
                      const std::vector<std::pair<std::string, std::string>>& extra_sources) {
  std::ostringstream o;
  o << "[food." << id << "]\n";
  o << "label = \"" << f.label << "\"\n";
  o << "shape = \"" << (f.shape == sim::Shape::kBlock ? "block" : "cylinder") << "\"\n";
  if (f.shape == sim::Shape::kBlock) {
    o << "height_m = " << num(f.height_m) << "\nwidth_m = " << num(f.width_m) << "\n";
  } else {
    o << "diameter_m = " << num(f.diameter_m) << "\n";
  }
  o << "e_pa = " << num(f.e_pa) << "\nsigma_y_pa = " << num(f.sigma_y_pa)
    << "\nr_j_m2 = " << num(f.r_j_m2) << "\n";
  if (f.skin_r_j_m2 > 0) o << "skin_r_j_m2 = " << num(f.skin_r_j_m2) << "\n";
  if (f.skin_t_m > 0) o << "skin_t_m = " << num(f.skin_t_m) << "\n";
  if (f.skin_e_pa > 0) o << "skin_e_pa = " << num(f.skin_e_pa) << "\n";
  if (f.skin_sigma_y_pa > 0) o << "skin_sigma_y_pa = " << num(f.skin_sigma_y_pa) << "\n";
  o << "delta_i_m = " << num(f.delta_i_m) << "\nmu = " << num(f.mu) << "\nchi = " << num(f.chi)
    << "\n";
  if (f.extensibility > 0) o << "extensibility = " << num(f.extensibility) << "\n";
  if (f.c_v > 0) o << "c_v = " << num(f.c_v) << "\n";
  if (f.tau_a_pa > 0) o << "tau_a_pa = " << num(f.tau_a_pa) << "\n";
  if (f.foam) {
    o << "[food." << id << ".foam]\neps_y = " << num(f.foam->eps_y)
      << "\nsigma_p_pa = " << num(f.foam->sigma_p_pa) << "\neps_d = " << num(f.foam->eps_d)
      << "\nwidth_m = " << num(f.foam->width_m) << "\n";
  }
  const auto& v = f.variability;
  o << "[food." << id << ".variability]\ne = " << num(v.e) << "\nr = " << num(v.r)
    << "\nskin_r = " << num(v.skin_r) << "\nmu = " << num(v.mu) << "\nsize = " << num(v.size)
    << "\nheterogeneity = " << num(v.heterogeneity) << "\ncorrelation_m = " << num(v.correlation_m)
    << "\n";
  std::map<std::string, std::string> src = f.sources;
  for (const auto& [key, text] : extra_sources) src[key] = text;
  if (!src.empty()) {
    o << "[food." << id << ".sources]\n";
    for (const auto& [key, text] : src) {
      std::string t;
      for (char c : text) {
        if (c == '"' || c == '\\') t += '\\';
        t += c;
      }
      o << key << " = \"" << t << "\"\n";
    }
  }
  return o.str();
}

}  // namespace robocut::fit
