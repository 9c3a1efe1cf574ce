#include "robocut/learn/ppo.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "robocut/common/error.hpp"

namespace robocut::learn {

// ---------------------------------------------------------------------------------------------
// Set-points and observations

SetPointBox SetPointBox::from_config(const common::Config& cfg) {
  SetPointBox b;
  b.fz_min_n = cfg.control.target_force_min_n;
  b.fz_max_n = cfg.control.target_force_max_n;
  b.vs_max_cm_s = cfg.control.saw_speed_max_cm_s;
  b.fz_unit_n = cfg.learn.fz_unit_n;
  b.vs_unit_cm_s = cfg.learn.vs_unit_cm_s;
  return b;
}

ActionResult apply_action(const SetPointBox& box, double fz_n, double vs_cm_s,
                          int action) noexcept {
  ActionResult r{fz_n, vs_cm_s, false};
  switch (static_cast<Action>(action)) {
    case Action::kFzDown:
      r.fz_n -= box.fz_unit_n;
      break;
    case Action::kFzUp:
      r.fz_n += box.fz_unit_n;
      break;
    case Action::kVsDown:
      r.vs_cm_s -= box.vs_unit_cm_s;
      break;
    case Action::kVsUp:
      r.vs_cm_s += box.vs_unit_cm_s;
      break;
  }
  if (r.fz_n < box.fz_min_n) {
    r.fz_n = box.fz_min_n;
    r.limited = true;
  } else if (r.fz_n > box.fz_max_n) {
    r.fz_n = box.fz_max_n;
    r.limited = true;
  }
  if (r.vs_cm_s < 0) {
    r.vs_cm_s = 0;
    r.limited = true;
  } else if (r.vs_cm_s > box.vs_max_cm_s) {
    r.vs_cm_s = box.vs_max_cm_s;
    r.limited = true;
  }
  return r;
}

Obs make_observation(double vx_mps, double vz_mps, double fx_n, double fz_n, double fz_target_n,
                     double vs_mps) noexcept {
  return {vx_mps * 100.0, vz_mps * 100.0, fx_n, fz_n, fz_target_n, vs_mps * 100.0};
}

// ---------------------------------------------------------------------------------------------
// Observation normalisation

namespace {
// The prior: where the quantities sit on the robot before any data (cm/s, N), weighted as
// kPriorCount observations so the first episode neither divides by zero nor by its own noise.
constexpr Obs kPriorMean{0.0, -0.8, 0.0, -8.0, -15.0, 1.0};
constexpr Obs kPriorStd{1.5, 0.8, 3.0, 8.0, 9.0, 0.6};
constexpr double kPriorCount = 20;
}  // namespace

ObsNorm::ObsNorm() : count(kPriorCount) {
  for (int i = 0; i < kObsDim; ++i) {
    mean[static_cast<std::size_t>(i)] = kPriorMean[static_cast<std::size_t>(i)];
    m2[static_cast<std::size_t>(i)] =
        kPriorStd[static_cast<std::size_t>(i)] * kPriorStd[static_cast<std::size_t>(i)] * count;
  }
}

void ObsNorm::update(const Obs& x) noexcept {
  count += 1;
  for (std::size_t i = 0; i < kObsDim; ++i) {
    const double d = x[i] - mean[i];
    mean[i] += d / count;
    m2[i] += d * (x[i] - mean[i]);
  }
}

double ObsNorm::std_of(int i) const noexcept {
  return std::sqrt(m2[static_cast<std::size_t>(i)] / count + 1e-8);
}

// ---------------------------------------------------------------------------------------------
// Actor

std::vector<int> network_sizes(const common::LearnConfig& cfg, int outputs) {
  std::vector<int> s{kObsDim};
  for (int i = 0; i < cfg.hidden_layers; ++i) s.push_back(cfg.hidden_units);
  s.push_back(outputs);
  return s;
}

ActorPolicy::ActorPolicy(const common::LearnConfig& cfg)
    : net_(network_sizes(cfg, kNumActions)), clip_(cfg.obs_clip) {}

namespace {
/// Softmax of `n` logits into `p`, in double; returns log-sum-exp. RT-safe.
template <class T>
double softmax(const T* logits, int n, double* p) noexcept {
  double mx = logits[0];
  for (int i = 1; i < n; ++i) mx = std::max(mx, static_cast<double>(logits[i]));
  double s = 0;
  for (int i = 0; i < n; ++i) {
    p[i] = std::exp(static_cast<double>(logits[i]) - mx);
    s += p[i];
  }
  for (int i = 0; i < n; ++i) p[i] /= s;
  return mx + std::log(s);
}
}  // namespace

int ActorPolicy::rt_act(const Obs& obs, common::Rng& rng, bool greedy, double& logp) noexcept {
  norm_.rt_apply(obs, clip_, x_.data());
  const VecR& logits = net_.rt_forward(x_.data());
  const double lse = softmax(logits.data(), kNumActions, probs_.data());
  int a = 0;
  if (greedy) {
    for (int i = 1; i < kNumActions; ++i)
      if (probs_[static_cast<std::size_t>(i)] > probs_[static_cast<std::size_t>(a)]) a = i;
  } else {
    const double u = rng.uniform();
    double c = 0;
    a = kNumActions - 1;
    for (int i = 0; i < kNumActions; ++i) {
      c += probs_[static_cast<std::size_t>(i)];
      if (u < c) {
        a = i;
        break;
      }
    }
  }
  logp = static_cast<double>(logits[a]) - lse;
  return a;
}

double ActorPolicy::entropy() const noexcept {
  double h = 0;
  for (double p : probs_)
    if (p > 0) h -= p * std::log(p);
  return h;
}

void ActorPolicy::copy_from(const ActorPolicy& o) noexcept {
  net_.copy_params_from(o.net_.params());
  norm_ = o.norm_;
}

// ---------------------------------------------------------------------------------------------
// GAE

void gae(const std::vector<double>& rewards, const std::vector<double>& values, double bootstrap,
         double gamma, double lambda, std::vector<double>& adv, std::vector<double>& ret) {
  const std::size_t n = rewards.size();
  if (values.size() != n) throw UsageError("gae: one value per reward");
  adv.assign(n, 0.0);
  ret.assign(n, 0.0);
  double next_v = bootstrap, next_adv = 0;
  for (std::size_t k = n; k-- > 0;) {
    const double delta = rewards[k] + gamma * next_v - values[k];
    next_adv = delta + gamma * lambda * next_adv;
    adv[k] = next_adv;
    ret[k] = adv[k] + values[k];
    next_v = values[k];
  }
}

// ---------------------------------------------------------------------------------------------
// The policy objective

PolicyLoss policy_loss(const Eigen::MatrixXd& logits, const std::vector<int>& actions,
                       const std::vector<double>& logp_prox, const std::vector<double>& adv,
                       double clip, double entropy_coef, Eigen::MatrixXd& dlogits,
                       const std::vector<double>& weight) {
  const Eigen::Index b = logits.cols();
  if (logits.rows() != kNumActions || static_cast<Eigen::Index>(actions.size()) != b ||
      static_cast<Eigen::Index>(logp_prox.size()) != b ||
      static_cast<Eigen::Index>(adv.size()) != b)
    throw UsageError("policy_loss: one action, proximal log-probability and advantage per column");
  if (!weight.empty() && static_cast<Eigen::Index>(weight.size()) != b)
    throw UsageError("policy_loss: one importance weight per column, or none");
  dlogits.resize(kNumActions, b);
  PolicyLoss out;
  const double inv_b = 1.0 / static_cast<double>(b);
  for (Eigen::Index j = 0; j < b; ++j) {
    const auto k = static_cast<std::size_t>(j);
    double p[kNumActions];
    const double lse = softmax(logits.col(j).data(), kNumActions, p);
    const double logp = logits(actions[k], j) - lse;
    const double r = std::exp(logp - logp_prox[k]);
    const double a = adv[k];
    const double w = weight.empty() ? 1.0 : weight[k];
    const double clipped = std::clamp(r, 1.0 - clip, 1.0 + clip);
    const double surr = w * std::min(r * a, clipped * a);
    // The unclipped term is the active one unless the ratio left the trust region in the
    // direction the advantage rewards (then the objective is flat in the logits).
    const bool active = !((a > 0 && r > 1.0 + clip) || (a < 0 && r < 1.0 - clip));
    const double g = active ? w * r * a : 0.0;
    double h = 0;
    for (double pi : p)
      if (pi > 0) h -= pi * std::log(pi);
    for (int i = 0; i < kNumActions; ++i) {
      const double onehot = i == actions[k] ? 1.0 : 0.0;
      const double lp = p[i] > 0 ? std::log(p[i]) : -745.0;
      // d(-surr)/dlogit_i = -g (onehot - p_i);  d(-c H)/dlogit_i = c p_i (log p_i + H)
      dlogits(i, j) = inv_b * (-g * (onehot - p[i]) + entropy_coef * p[i] * (lp + h));
    }
    out.loss += inv_b * (-surr - entropy_coef * h);
    out.approx_kl += inv_b * ((r - 1.0) - (logp - logp_prox[k]));
    out.entropy += inv_b * h;
    out.clip_fraction += active ? 0.0 : inv_b;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// PPO

Ppo::Ppo(const common::LearnConfig& cfg, double gamma)
    : cfg_(cfg),
      gamma_(gamma),
      actor_(cfg),
      critic_(network_sizes(cfg, 1)),
      actor_adam_(actor_.net().num_params()),
      critic_adam_(critic_.num_params()),
      rng_(static_cast<std::uint64_t>(cfg.seed) * 0x9E3779B97F4A7C15ULL + 7) {
  actor_.net().init_orthogonal(rng_, 0.01);
  critic_.init_orthogonal(rng_, 1.0);
}

double Ppo::learning_rate() const noexcept {
  const auto k = epochs_total / std::max(cfg_.lr_decay_every_epochs, 1);
  const double base = fine_tuning_ ? cfg_.fine_tune_learning_rate : cfg_.learning_rate;
  return base * std::pow(cfg_.lr_decay, static_cast<double>(k));
}

void Ppo::restart_schedule() {
  fine_tuning_ = true;
  epochs_total = 0;
  actor_adam_ = Adam(actor_.net().num_params());
  critic_adam_ = Adam(critic_.num_params());
}

double Ppo::value(const Obs& raw) {
  Real x[kObsDim];
  actor_.norm().rt_apply(raw, cfg_.obs_clip, x);
  return static_cast<double>(critic_.rt_forward(x)[0]);
}

UpdateStats Ppo::update(const Episode& ep) {
  const auto t0 = std::chrono::steady_clock::now();
  UpdateStats st;
  const auto n = static_cast<Eigen::Index>(ep.steps.size());
  st.steps = static_cast<int>(n);
  for (const auto& s : ep.steps) st.episode_return += s.reward;
  if (n == 0) return st;
  // A pre-trained policy has done its exploring: a smaller bonus keeps it from spreading back
  // out while R is flat (docs/learning.md, "An entropy bonus of its own for fine-tuning").
  const double entropy_coef = fine_tuning_ ? cfg_.fine_tune_entropy_coef : cfg_.entropy_coef;

  // Observations under the normalisation the actor has now: the one the episode ran with
  // (frozen until its end), or, for an episode that ran on the policy before the last update,
  // the one after it (the proximal log-probabilities below are taken under it as well).
  MatR x(kObsDim, n + 1);
  const ObsNorm& nm = actor_.norm();
  for (Eigen::Index k = 0; k < n; ++k)
    nm.rt_apply(ep.steps[static_cast<std::size_t>(k)].obs, cfg_.obs_clip, x.col(k).data());
  nm.rt_apply(ep.next_obs, cfg_.obs_clip, x.col(n).data());

  const MatR v_all = critic_.forward_batch(x);
  std::vector<double> values(static_cast<std::size_t>(n)), rewards(static_cast<std::size_t>(n));
  for (Eigen::Index k = 0; k < n; ++k) {
    values[static_cast<std::size_t>(k)] = static_cast<double>(v_all(0, k));
    rewards[static_cast<std::size_t>(k)] = ep.steps[static_cast<std::size_t>(k)].reward;
  }
  const double bootstrap = ep.terminal ? 0.0 : static_cast<double>(v_all(0, n));
  std::vector<double> adv, ret;
  gae(rewards, values, bootstrap, gamma_, cfg_.gae_lambda, adv, ret);
  {
    // Explained variance of the critic before the update.
    double mr = 0, mres = 0;
    for (Eigen::Index k = 0; k < n; ++k) {
      mr += ret[static_cast<std::size_t>(k)];
      mres += ret[static_cast<std::size_t>(k)] - values[static_cast<std::size_t>(k)];
    }
    mr /= static_cast<double>(n);
    mres /= static_cast<double>(n);
    double vr = 0, vres = 0;
    for (Eigen::Index k = 0; k < n; ++k) {
      const double r = ret[static_cast<std::size_t>(k)];
      const double e = r - values[static_cast<std::size_t>(k)];
      vr += (r - mr) * (r - mr);
      vres += (e - mres) * (e - mres);
    }
    st.explained_variance = vr > 0 ? 1.0 - vres / vr : 0.0;
  }
  if (n > 1) {
    const double m = std::accumulate(adv.begin(), adv.end(), 0.0) / static_cast<double>(n);
    double v = 0;
    for (double a : adv) v += (a - m) * (a - m);
    const double sd = std::sqrt(v / static_cast<double>(n));
    for (double& a : adv) a = (a - m) / (sd + 1e-8);
  }

  Mlp& an = actor_.net();
  // The proximal policy: the actor as this update starts. An episode that started at a stroke
  // reversal ran on the policy published before the previous update (the control thread never
  // waits for an update), so its stored log-probabilities are those of an older policy. The
  // trust region (clip, KL stop) is centred on the proximal policy, and the importance weight
  // pi_prox / pi_behaviour corrects for the older one; it is truncated at
  // learn.max_importance_weight to bound the variance a very stale sample could add.
  std::vector<double> logp_prox(static_cast<std::size_t>(n)), weight(static_cast<std::size_t>(n));
  {
    const Eigen::MatrixXd lg = an.forward_batch(x.leftCols(n)).cast<double>();
    double kl = 0, max_w = 0;
    for (Eigen::Index k = 0; k < n; ++k) {
      const auto i = static_cast<std::size_t>(k);
      double p[kNumActions];
      const double lse = softmax(lg.col(k).data(), kNumActions, p);
      logp_prox[i] = lg(ep.steps[i].action, k) - lse;
      // Bounded so that exp() stays finite; a log-probability that is not a number (a
      // transition no finite policy could have produced) gets weight 0: no policy gradient.
      const double lw = std::clamp(logp_prox[i] - ep.steps[i].logp, -50.0, 50.0);
      if (!std::isfinite(lw)) {
        weight[i] = 0.0;
        continue;
      }
      const double w = std::exp(lw);
      kl += (w - 1.0) - lw;
      max_w = std::max(max_w, w);
      weight[i] = std::min(w, cfg_.max_importance_weight);
    }
    st.stale_kl = kl / static_cast<double>(n);
    st.max_weight = max_w;
  }

  std::vector<Eigen::Index> idx(static_cast<std::size_t>(n));
  std::iota(idx.begin(), idx.end(), 0);
  const Eigen::Index mb = std::max(1, cfg_.minibatch);
  VecR ga(actor_.net().num_params()), gc(critic_.num_params());
  MatR xb, dlog_r;
  Eigen::MatrixXd logits, dlog;
  for (int epoch = 0; epoch < cfg_.epochs && !st.kl_stop; ++epoch) {
    // Fisher-Yates with the learner's seeded generator: the same seed gives the same model.
    for (std::size_t i = idx.size(); i > 1; --i)
      std::swap(idx[i - 1], idx[static_cast<std::size_t>(rng_.below(i))]);
    double kl_sum = 0, pl_sum = 0, vl_sum = 0, h_sum = 0, cf_sum = 0;
    int batches = 0;
    for (Eigen::Index start = 0; start < n; start += mb) {
      const Eigen::Index b = std::min(mb, n - start);
      xb.resize(kObsDim, b);
      for (Eigen::Index j = 0; j < b; ++j)
        xb.col(j) = x.col(idx[static_cast<std::size_t>(start + j)]);
      // The objective's per-sample arithmetic (softmax, ratios, logs) in double.
      logits = an.forward_batch(xb).cast<double>();
      const MatR& vb = critic_.forward_batch(xb);
      std::vector<int> acts(static_cast<std::size_t>(b));
      std::vector<double> lpo(static_cast<std::size_t>(b)), advb(static_cast<std::size_t>(b)),
          wb(static_cast<std::size_t>(b));
      MatR dv(1, b);
      double vl = 0;
      const double inv_b = 1.0 / static_cast<double>(b);
      for (Eigen::Index j = 0; j < b; ++j) {
        const auto k = static_cast<std::size_t>(idx[static_cast<std::size_t>(start + j)]);
        acts[static_cast<std::size_t>(j)] = ep.steps[k].action;
        lpo[static_cast<std::size_t>(j)] = logp_prox[k];
        wb[static_cast<std::size_t>(j)] = weight[k];
        advb[static_cast<std::size_t>(j)] = adv[k];
        const double e = static_cast<double>(vb(0, j)) - ret[k];
        dv(0, j) = static_cast<Real>(cfg_.value_coef * e * inv_b);
        vl += 0.5 * e * e;
      }
      const PolicyLoss pl_out =
          policy_loss(logits, acts, lpo, advb, cfg_.clip, entropy_coef, dlog, wb);
      const double kl = pl_out.approx_kl;
      if (kl > 1.5 * cfg_.target_kl) {
        // The policy moved too far from the one this update started from: stop here, before
        // applying this minibatch.
        st.kl_stop = true;
        kl_sum += kl;
        ++batches;
        break;
      }
      ga.setZero();
      gc.setZero();
      dlog_r = dlog.cast<Real>();
      an.backward_batch(dlog_r, ga, false);
      critic_.backward_batch(dv, gc, false);
      // Clipped per network: the trunks are separate, and a large value error early on must
      // not scale the policy's step down to nothing.
      const auto gna = static_cast<double>(ga.norm()), gnc = static_cast<double>(gc.norm());
      st.grad_norm = gna;
      if (gna > cfg_.max_grad_norm) ga *= static_cast<Real>(cfg_.max_grad_norm / gna);
      if (gnc > cfg_.max_grad_norm) gc *= static_cast<Real>(cfg_.max_grad_norm / gnc);
      const double lr = learning_rate();
      st.lr = lr;
      actor_adam_.step(an.params(), ga, lr);
      critic_adam_.step(critic_.params(), gc, lr);
      kl_sum += kl;
      pl_sum += pl_out.loss;  // minibatch means
      vl_sum += vl * inv_b;
      h_sum += pl_out.entropy;
      cf_sum += pl_out.clip_fraction;
      ++batches;
      ++st.gradient_steps;
    }
    ++epochs_total;
    ++st.epochs;
    if (batches > 0) {
      st.approx_kl = kl_sum / batches;
      const int applied = st.kl_stop ? batches - 1 : batches;
      if (applied > 0) {
        st.policy_loss = pl_sum / applied;
        st.value_loss = vl_sum / applied;
        st.entropy = h_sum / applied;
        st.clip_fraction = cf_sum / applied;
      }
    }
  }
  for (const auto& s : ep.steps) actor_.norm().update(s.obs);
  ++episodes;
  st.update_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

std::pair<double, double> Ppo::best_initial(const Obs& at, const SetPointBox& box) {
  Obs o = at;
  auto val = [&](double fz, double vs) {
    o[4] = fz;
    o[5] = vs;
    return value(o);
  };
  // Coarse grid first (the value surface may have several hills), then a bounded local search.
  double best_fz = box.fz_min_n, best_vs = 0, best = -1e300;
  for (int i = 0; i <= 6; ++i) {
    for (int j = 0; j <= 4; ++j) {
      const double fz = box.fz_min_n + (box.fz_max_n - box.fz_min_n) * i / 6.0;
      const double vs = box.vs_max_cm_s * j / 4.0;
      const double v = val(fz, vs);
      if (v > best) {
        best = v;
        best_fz = fz;
        best_vs = vs;
      }
    }
  }
  nlopt::opt opt(nlopt::LN_BOBYQA, 2);
  opt.set_lower_bounds({box.fz_min_n, 0.0});
  opt.set_upper_bounds({box.fz_max_n, box.vs_max_cm_s});
  opt.set_max_objective(
      [](const std::vector<double>& x, std::vector<double>&, void* self) -> double {
        auto* f = static_cast<decltype(val)*>(self);
        return (*f)(x[0], x[1]);
      },
      &val);
  opt.set_xtol_abs({0.05, 0.005});
  opt.set_maxeval(200);
  std::vector<double> x{best_fz, best_vs};
  double fx = best;
  try {
    opt.optimize(x, fx);
  } catch (const std::exception&) {
    // NLopt gives up (round-off, a flat surface): the grid's best point stands.
    x = {best_fz, best_vs};
    fx = best;
  }
  if (!(fx >= best)) x = {best_fz, best_vs};
  return {std::clamp(x[0], box.fz_min_n, box.fz_max_n), std::clamp(x[1], 0.0, box.vs_max_cm_s)};
}

}  // namespace robocut::learn
