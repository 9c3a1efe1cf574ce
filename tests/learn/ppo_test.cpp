// The learner's parts: the MLP's gradients, the PPO objective's gradient, GAE with terminal and
// truncated episodes, PPO on a problem with a known optimum, the model file, the weight hand-off.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <thread>

#include "robocut/common/config.hpp"
#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"
#include "robocut/learn/agent.hpp"
#include "robocut/learn/model_file.hpp"
#include "robocut/learn/ppo.hpp"
#include "robocut/learn/trainer.hpp"

using namespace robocut;
using learn::Mlp;

namespace {

common::LearnConfig small_cfg() {
  common::LearnConfig c;
  c.hidden_layers = 2;
  c.hidden_units = 16;
  return c;
}

std::string tmp(const std::string& n) { return ::testing::TempDir() + "/" + n; }

/// An episode of `steps` steps sampled from `p`'s actor (observations from a generator seeded
/// with `seed`, rewards rising by 0.1 per step), for the model-file tests.
learn::Episode sampled_episode(learn::Ppo& p, std::uint64_t seed, int steps) {
  common::Rng rng(seed);
  learn::Episode ep;
  for (int k = 0; k < steps; ++k) {
    learn::Transition t;
    t.obs = {rng.normal(), -1, rng.normal(), -5, -20, 1};
    t.action = p.actor().rt_act(t.obs, rng, false, t.logp);
    t.reward = 0.1 * k;
    ep.steps.push_back(t);
  }
  ep.next_obs = ep.steps.back().obs;
  return ep;
}

}  // namespace

// The gradient check runs the network's code in double, where central differences resolve
// 1e-6; the next test checks that the float network the learner uses computes the same gradient.
TEST(Mlp, BackpropMatchesFiniteDifferences) {
  learn::BasicMlp<double> net({6, 8, 8, 3});
  common::Rng rng(4);
  net.init_orthogonal(rng, 1.0);
  net.params() += 0.05 * Eigen::VectorXd::Random(net.num_params());  // biases off zero
  Eigen::MatrixXd x = Eigen::MatrixXd::Random(6, 5);
  const Eigen::MatrixXd w = Eigen::MatrixXd::Random(3, 5);  // loss = sum(w .* out)
  auto loss = [&]() { return (net.forward_batch(x).array() * w.array()).sum(); };
  net.forward_batch(x);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(net.num_params());
  const Eigen::MatrixXd dx = net.backward_batch(w, g);
  const double h = 1e-6;
  double worst = 0;
  for (Eigen::Index i = 0; i < net.num_params(); ++i) {
    const double p0 = net.params()[i];
    net.params()[i] = p0 + h;
    const double lp = loss();
    net.params()[i] = p0 - h;
    const double lm = loss();
    net.params()[i] = p0;
    const double fd = (lp - lm) / (2 * h);
    worst = std::max(worst, std::abs(fd - g[i]) / std::max(1.0, std::abs(fd)));
  }
  EXPECT_LT(worst, 1e-6);
  // And the input gradient.
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double x0 = x.data()[i];
    x.data()[i] = x0 + h;
    const double lp = loss();
    x.data()[i] = x0 - h;
    const double lm = loss();
    x.data()[i] = x0;
    EXPECT_NEAR((lp - lm) / (2 * h), dx.data()[i], 1e-6);
  }
  // Without the input gradient, the parameter gradient is the same and nothing else returns.
  Eigen::VectorXd g2 = Eigen::VectorXd::Zero(net.num_params());
  net.forward_batch(x);
  EXPECT_EQ(net.backward_batch(w, g2, false).size(), 0);
  EXPECT_EQ(g2, g);
}

TEST(Mlp, TheFloatNetworkComputesTheDoubleNetworksOutputsAndGradientsToFloatPrecision) {
  learn::BasicMlp<double> d({6, 128, 128, 128, 4});
  Mlp f({6, 128, 128, 128, 4});
  common::Rng rng(12);
  d.init_orthogonal(rng, 1.0);
  d.params() += 0.05 * Eigen::VectorXd::Random(d.num_params());
  f.params() = d.params().cast<float>();
  const Eigen::MatrixXd x = Eigen::MatrixXd::Random(6, 64) * 2.0;
  const Eigen::MatrixXd w = Eigen::MatrixXd::Random(4, 64);
  const Eigen::MatrixXd yd = d.forward_batch(x);
  const Eigen::MatrixXd yf = f.forward_batch(x.cast<float>()).cast<double>();
  EXPECT_LT((yf - yd).cwiseAbs().maxCoeff(), 1e-5 * std::max(1.0, yd.cwiseAbs().maxCoeff()));
  Eigen::VectorXd gd = Eigen::VectorXd::Zero(d.num_params());
  learn::VecR gf = learn::VecR::Zero(f.num_params());
  d.backward_batch(w, gd, false);
  f.backward_batch(w.cast<float>(), gf, false);
  // Relative to the gradient's size: float's rounding over a 64-sample, 4-layer chain.
  const double rel = (gf.cast<double>() - gd).norm() / gd.norm();
  EXPECT_LT(rel, 1e-5);
  EXPECT_GT(gd.norm(), 1.0);  // a gradient worth comparing
}

TEST(Mlp, SingleForwardEqualsTheBatchPass) {
  Mlp net({6, 16, 16, 4});
  common::Rng rng(9);
  net.init_orthogonal(rng, 0.01);
  const learn::MatR x = learn::MatR::Random(6, 3);
  const learn::MatR y = net.forward_batch(x);
  for (int j = 0; j < 3; ++j) {
    const learn::VecR col = x.col(j);
    const learn::VecR o = net.rt_forward(col.data());
    // The two paths may sum in different orders: equal to float precision.
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(o[i], y(i, j), 1e-6f * (1.0f + std::abs(y(i, j))));
  }
}

TEST(Mlp, OrthogonalInitialisationHasOrthonormalRowsAndASmallPolicyHead) {
  Mlp net({6, 128, 128, 4});
  common::Rng rng(1);
  net.init_orthogonal(rng, 0.01);
  // First layer: 128 x 6, orthonormal columns scaled by sqrt(2) (to float precision).
  Eigen::Map<learn::MatR> w0(net.params().data(), 128, 6);
  const Eigen::MatrixXd g = (w0.transpose() * w0).cast<double>();
  EXPECT_NEAR((g - 2.0 * Eigen::MatrixXd::Identity(6, 6)).norm(), 0.0, 1e-5);
  // The policy head's logits start near zero: the initial policy is near uniform.
  const float x[6] = {1, -1, 0.5, 2, -0.3f, 0.1f};
  const auto& out = net.rt_forward(x);
  EXPECT_LT(out.cwiseAbs().maxCoeff(), 0.2f);
}

namespace {
// The objective's gradient against central differences on `b` random samples whose old
// log-probabilities sit near the current ones (ratios inside the clip region); with `weighted`
// each sample also carries an importance weight in [0.5, 2].
void expect_policy_loss_gradient_matches_finite_differences(std::uint64_t seed, int b,
                                                            bool weighted) {
  common::Rng rng(seed);
  Eigen::MatrixXd logits(learn::kNumActions, b);
  for (Eigen::Index i = 0; i < logits.size(); ++i) logits.data()[i] = rng.normal();
  std::vector<int> acts(b);
  std::vector<double> lpo(b), adv(b), w;
  for (int j = 0; j < b; ++j) {
    const auto k = static_cast<std::size_t>(j);
    acts[k] = static_cast<int>(rng.below(4));
    double mx = logits.col(j).maxCoeff(), s = 0;
    for (int i = 0; i < 4; ++i) s += std::exp(logits(i, j) - mx);
    lpo[k] = logits(acts[k], j) - mx - std::log(s) + 0.05 * rng.normal();
    adv[k] = rng.normal();
    if (weighted) w.push_back(0.5 + rng.uniform(0.0, 1.5));
  }
  Eigen::MatrixXd d;
  const auto base = learn::policy_loss(logits, acts, lpo, adv, 0.2, 0.01, d, w);
  EXPECT_EQ(base.clip_fraction, 0.0);
  const double h = 1e-6;
  for (Eigen::Index i = 0; i < logits.size(); ++i) {
    Eigen::MatrixXd lp = logits, lm = logits, dd;
    lp.data()[i] += h;
    lm.data()[i] -= h;
    const double fd = (learn::policy_loss(lp, acts, lpo, adv, 0.2, 0.01, dd, w).loss -
                       learn::policy_loss(lm, acts, lpo, adv, 0.2, 0.01, dd, w).loss) /
                      (2 * h);
    EXPECT_NEAR(fd, d.data()[i], 1e-7);
  }
}
}  // namespace

TEST(PolicyLoss, GradientMatchesFiniteDifferencesAwayFromTheClip) {
  expect_policy_loss_gradient_matches_finite_differences(5, 7, false);
}

TEST(PolicyLoss, WeightedGradientMatchesFiniteDifferences) {
  expect_policy_loss_gradient_matches_finite_differences(6, 5, true);
}

TEST(PolicyLoss, OnTheCollectingPolicyRatioIsOneKlZeroAndNothingIsClipped) {
  Eigen::MatrixXd logits = Eigen::MatrixXd::Zero(4, 3);  // uniform
  const std::vector<int> acts{0, 1, 3};
  const std::vector<double> lpo(3, std::log(0.25)), adv{1.0, -1.0, 0.5};
  Eigen::MatrixXd d;
  const auto r = learn::policy_loss(logits, acts, lpo, adv, 0.2, 0.0, d);
  EXPECT_NEAR(r.approx_kl, 0.0, 1e-15);
  EXPECT_EQ(r.clip_fraction, 0.0);
  EXPECT_NEAR(r.entropy, std::log(4.0), 1e-12);
  EXPECT_NEAR(r.loss, -(1.0 - 1.0 + 0.5) / 3, 1e-12);
}

TEST(PolicyLoss, AStaleBehaviourPolicyIsAWeightNotAStepOutOfTheTrustRegion) {
  // The current policy is the proximal one (ratio 1); the episode ran on an older policy, whose
  // probabilities differed by the weights pi_prox / pi_behaviour.
  Eigen::MatrixXd logits = Eigen::MatrixXd::Zero(4, 3);  // uniform
  const std::vector<int> acts{0, 1, 3};
  const std::vector<double> lprox(3, std::log(0.25)), adv{1.0, -1.0, 0.5}, w{1.5, 0.5, 1.0};
  Eigen::MatrixXd d, d1;
  const auto r = learn::policy_loss(logits, acts, lprox, adv, 0.2, 0.0, d, w);
  EXPECT_NEAR(r.approx_kl, 0.0, 1e-15);
  EXPECT_EQ(r.clip_fraction, 0.0);
  EXPECT_NEAR(r.loss, -(1.5 * 1.0 + 0.5 * -1.0 + 1.0 * 0.5) / 3, 1e-12);
  // Each sample's gradient is its unweighted gradient times its weight.
  learn::policy_loss(logits, acts, lprox, adv, 0.2, 0.0, d1);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(d(i, j), w[static_cast<std::size_t>(j)] * d1(i, j), 1e-15);
  EXPECT_THROW(learn::policy_loss(logits, acts, lprox, adv, 0.2, 0.0, d, {1.0, 1.0}), UsageError);
}

TEST(PolicyLoss, ARatioBeyondTheClipInTheAdvantagesDirectionHasNoGradient) {
  Eigen::MatrixXd logits = Eigen::MatrixXd::Zero(4, 1);
  logits(2, 0) = 3.0;  // action 2 now far more likely than when it was taken
  Eigen::MatrixXd d;
  const auto r = learn::policy_loss(logits, {2}, {std::log(0.25)}, {1.0}, 0.2, 0.0, d);
  EXPECT_EQ(r.clip_fraction, 1.0);
  EXPECT_EQ(d.cwiseAbs().maxCoeff(), 0.0);
}

TEST(Gae, TerminalEpisodeDoesNotBootstrapATruncatedOneDoes) {
  const std::vector<double> r{1, 1, 1}, v{0.5, 0.5, 0.5};
  std::vector<double> adv, ret;
  const double g = 0.9, l = 0.95;
  learn::gae(r, v, 0.0, g, l, adv, ret);
  // By hand: deltas 1 + 0.9*0.5 - 0.5 = 0.95, 0.95, and 1 - 0.5 = 0.5 at the end.
  const double a2 = 0.5, a1 = 0.95 + g * l * a2, a0 = 0.95 + g * l * a1;
  EXPECT_NEAR(adv[2], a2, 1e-12);
  EXPECT_NEAR(adv[1], a1, 1e-12);
  EXPECT_NEAR(adv[0], a0, 1e-12);
  EXPECT_NEAR(ret[0], a0 + 0.5, 1e-12);
  // Truncated: the last step bootstraps from V(s_T) = 2.
  learn::gae(r, v, 2.0, g, l, adv, ret);
  EXPECT_NEAR(adv[2], 1 + g * 2.0 - 0.5, 1e-12);
  // With lambda = 1 the returns are the discounted sums plus the discounted bootstrap.
  learn::gae(r, v, 2.0, g, 1.0, adv, ret);
  EXPECT_NEAR(ret[0], 1 + g + g * g + g * g * g * 2.0, 1e-12);
}

TEST(Actions, SetPointsAreClampedToTheBoxWithALimitFlag) {
  learn::SetPointBox b;
  auto r = learn::apply_action(b, -29.0, 1.0, static_cast<int>(learn::Action::kFzDown));
  EXPECT_DOUBLE_EQ(r.fz_n, -30.0);
  EXPECT_TRUE(r.limited);
  r = learn::apply_action(b, -10.0, 1.0, static_cast<int>(learn::Action::kFzDown));
  EXPECT_DOUBLE_EQ(r.fz_n, -12.0);
  EXPECT_FALSE(r.limited);
  r = learn::apply_action(b, -10.0, 1.9, static_cast<int>(learn::Action::kVsUp));
  EXPECT_DOUBLE_EQ(r.vs_cm_s, 2.0);
  EXPECT_TRUE(r.limited);
  r = learn::apply_action(b, -10.0, 0.1, static_cast<int>(learn::Action::kVsDown));
  EXPECT_DOUBLE_EQ(r.vs_cm_s, 0.0);
  EXPECT_TRUE(r.limited);
  r = learn::apply_action(b, -1.0, 0.0, static_cast<int>(learn::Action::kFzUp));
  EXPECT_DOUBLE_EQ(r.fz_n, 0.0);
  EXPECT_TRUE(r.limited);
}

namespace {
// One bandit episode on `ppo`'s current actor: action 2 pays 1.
learn::Episode bandit_episode(learn::Ppo& ppo, common::Rng& rng, const learn::Obs& o) {
  learn::Episode ep;
  for (int k = 0; k < 20; ++k) {
    learn::Transition t;
    t.obs = o;
    t.action = ppo.actor().rt_act(o, rng, false, t.logp);
    t.reward = t.action == 2 ? 1.0 : 0.0;
    ep.steps.push_back(t);
  }
  ep.next_obs = o;
  ep.terminal = true;
  return ep;
}
}  // namespace

// A problem with a known optimum: the reward is +1 for action 2 and 0 otherwise, whatever the
// observation; episodes of 20 steps end (terminally) after the last. PPO must put most of the
// probability on action 2 within 30 updates, and the critic must learn the value of a state
// (about sum_k 0.9^k over the remaining steps).
TEST(Ppo, LearnsTheBestActionOfABanditAndItsValue) {
  auto cfg = small_cfg();
  cfg.lr_decay_every_epochs = 100000;
  learn::Ppo ppo(cfg, 0.9);
  common::Rng rng(11);
  // Away from the normaliser's prior mean (a zero input would leave only the output biases to
  // learn).
  const learn::Obs o{1.0, -0.3, 2.0, -4.0, -22.0, 1.5};
  double p2 = 0;
  for (int u = 0; u < 30; ++u) {
    const auto st = ppo.update(bandit_episode(ppo, rng, o));
    EXPECT_GE(st.epochs, 1);
    EXPECT_TRUE(std::isfinite(st.policy_loss));
    double lp = 0;
    ppo.actor().rt_act(o, rng, true, lp);
    p2 = ppo.actor().probs()[2];
  }
  EXPECT_GT(p2, 0.9);
  EXPECT_EQ(ppo.episodes, 30);
  // The critic sees every step of an episode with the same observation, so it learns the mean
  // return over steps: with p(2) near 1 that is the mean over k of sum_{i<20-k} 0.9^i, about 6.
  const double v = ppo.value(o);
  EXPECT_GT(v, 3.0);
  EXPECT_LT(v, 9.0);
}

TEST(Ppo, AnEpisodeThatRanOnThePolicyBeforeTheLastUpdateIsStillLearnedFrom) {
  // In the daemon an episode that starts at a stroke reversal runs on the policy published
  // before the update of the episode that just ended. The update's trust region is centred on
  // the policy it starts from, so that lag is not mistaken for this update's own step: with a
  // KL target far below one update's movement, every update still applies its first step.
  auto cfg = small_cfg();
  cfg.lr_decay_every_epochs = 100000;
  cfg.target_kl = 1e-5;
  learn::Ppo ppo(cfg, 0.9);
  common::Rng rng(12);
  const learn::Obs o{1.0, -0.3, 2.0, -4.0, -22.0, 1.5};
  double lp = 0;
  ppo.actor().rt_act(o, rng, true, lp);
  const double p2_before = ppo.actor().probs()[2];
  learn::Episode next = bandit_episode(ppo, rng, o);
  double stale_kl_sum = 0;
  for (int u = 0; u < 40; ++u) {
    const learn::Episode ep = next;
    next = bandit_episode(ppo, rng, o);  // collected before ep's update, as on the robot
    const auto st = ppo.update(ep);
    EXPECT_GE(st.gradient_steps, 1) << "update " << u;
    if (u == 0) {
      EXPECT_LT(st.stale_kl, 1e-9);  // it ran on the policy it is updated from
    } else {
      stale_kl_sum += st.stale_kl;
    }
    EXPECT_GE(st.max_weight, 0.0);
  }
  EXPECT_GT(stale_kl_sum, 0.0);
  ppo.actor().rt_act(o, rng, true, lp);
  EXPECT_GT(ppo.actor().probs()[2], p2_before + 0.05);
}

TEST(Ppo, AStepWhoseLogProbabilityIsNotANumberMovesNoWeightToNaN) {
  auto cfg = small_cfg();
  learn::Ppo ppo(cfg, 0.9);
  common::Rng rng(13);
  const learn::Obs o{1.0, -0.3, 2.0, -4.0, -22.0, 1.5};
  learn::Episode ep = bandit_episode(ppo, rng, o);
  ep.steps[3].logp = std::numeric_limits<double>::quiet_NaN();
  ep.steps[7].logp = -1e300;  // a weight beyond any double
  const auto st = ppo.update(ep);
  EXPECT_GE(st.gradient_steps, 1);
  EXPECT_TRUE(std::isfinite(st.stale_kl));
  EXPECT_TRUE(std::isfinite(st.policy_loss));
  EXPECT_TRUE(ppo.actor().net().params().allFinite());
  double lp = 0;
  ppo.actor().rt_act(o, rng, false, lp);
  EXPECT_TRUE(std::isfinite(lp));
}

TEST(Ppo, SameSeedSameInputsGiveTheSameModelBytes) {
  auto run = [](int seed) {
    auto cfg = small_cfg();
    cfg.seed = seed;
    learn::Ppo ppo(cfg, 0.9);
    common::Rng rng(3);
    for (int u = 0; u < 3; ++u) {
      learn::Episode ep;
      for (int k = 0; k < 10; ++k) {
        learn::Transition t;
        t.obs = {rng.normal(), rng.normal(), rng.normal(), rng.normal(), -10, 1};
        t.action = ppo.actor().rt_act(t.obs, rng, false, t.logp);
        t.reward = rng.normal();
        ep.steps.push_back(t);
      }
      ep.next_obs = ep.steps.back().obs;
      ppo.update(ep);
    }
    return learn::serialize_model(ppo, {"fruit", "test", 1});
  };
  EXPECT_EQ(run(1), run(1));
  EXPECT_NE(run(1), run(2));
}

TEST(ModelFile, RoundTripRestoresWeightsNormalisationAndOptimiser) {
  auto cfg = small_cfg();
  learn::Ppo a(cfg, 0.9);
  const learn::Episode ep = sampled_episode(a, 2, 12);
  a.update(ep);
  const std::string path = tmp("round.model");
  learn::save_model(path, a, {"serrated", "baguette", 4});
  learn::Ppo b(cfg, 0.9);
  const auto info = learn::load_model(path, b);
  EXPECT_EQ(info.knife, "serrated");
  EXPECT_EQ(info.trained_on, "baguette");
  EXPECT_EQ(info.slices, 4);
  EXPECT_EQ(b.episodes, 1);
  EXPECT_EQ(b.actor().net().params(), a.actor().net().params());
  EXPECT_EQ(b.critic().params(), a.critic().params());
  EXPECT_EQ(b.actor_adam().m(), a.actor_adam().m());
  EXPECT_EQ(b.actor_adam().steps(), a.actor_adam().steps());
  EXPECT_EQ(b.actor().norm().mean, a.actor().norm().mean);
  EXPECT_EQ(learn::serialize_model(b, info), learn::serialize_model(a, info));
  // Same actions for the same observation and generator.
  common::Rng r1(8), r2(8);
  double l1 = 0, l2 = 0;
  for (int i = 0; i < 20; ++i)
    EXPECT_EQ(a.actor().rt_act(ep.steps[0].obs, r1, false, l1),
              b.actor().rt_act(ep.steps[0].obs, r2, false, l2));
}

TEST(ModelFile, ASlimModelStartsFineTuningAtItsOwnRateAndAFullOneResumesWhereItStopped) {
  auto cfg = small_cfg();
  cfg.learning_rate = 1e-3;
  cfg.lr_decay = 0.3;
  cfg.lr_decay_every_epochs = 50;
  learn::Ppo a(cfg, 0.9);
  const learn::Episode ep = sampled_episode(a, 3, 8);
  a.update(ep);
  a.epochs_total = 120;  // two decays into the schedule
  ASSERT_NEAR(a.learning_rate(), 1e-3 * 0.3 * 0.3, 1e-15);
  const std::string slim = tmp("slim.model"), full = tmp("full.model");
  learn::save_model(slim, a, {"fruit", "cucumber", 20}, false);
  learn::save_model(full, a, {"fruit", "cucumber", 20}, true);

  EXPECT_FALSE(a.fine_tuning());
  cfg.fine_tune_learning_rate = 2e-4;
  learn::Ppo b(cfg, 0.9);
  (void)learn::load_model_to_train(slim, b);
  EXPECT_EQ(b.epochs_total, 0);
  EXPECT_TRUE(b.fine_tuning());
  EXPECT_DOUBLE_EQ(b.learning_rate(), 2e-4) << "fine-tuning starts at its own configured rate";
  EXPECT_EQ(b.episodes, a.episodes) << "the training history is kept";
  EXPECT_EQ(b.actor().net().params(), a.actor().net().params());
  learn::Ppo as_stored(cfg, 0.9);
  (void)learn::load_model(slim, as_stored);
  EXPECT_EQ(as_stored.epochs_total, 120) << "load_model keeps the file's counters";

  learn::Ppo c(cfg, 0.9);
  (void)learn::load_model_to_train(full, c);
  EXPECT_EQ(c.epochs_total, 120);
  EXPECT_NEAR(c.learning_rate(), 1e-3 * 0.3 * 0.3, 1e-15) << "a full model resumes its schedule";
  EXPECT_EQ(c.actor_adam().steps(), a.actor_adam().steps());
  EXPECT_EQ(c.actor_adam().m(), a.actor_adam().m());
  EXPECT_FALSE(c.fine_tuning());

  // A fine-tuning saved with its optimiser (the daemon, after a slice) resumes as fine-tuning.
  b.update(ep);  // a fine-tuning update: the optimiser has steps now
  b.epochs_total = 60;
  const std::string tuned = tmp("tuned.model");
  learn::save_model(tuned, b, {"fruit", "cucumber,tofu", 21}, true);
  learn::Ppo d(cfg, 0.9);
  (void)learn::load_model_to_train(tuned, d);
  EXPECT_TRUE(d.fine_tuning());
  EXPECT_EQ(d.epochs_total, 60);
  EXPECT_NEAR(d.learning_rate(), 2e-4 * 0.3, 1e-15);
  EXPECT_TRUE(learn::serialize_model(d, {"fruit", "cucumber,tofu", 21}) ==
              learn::serialize_model(b, {"fruit", "cucumber,tofu", 21}))
      << "the round trip keeps every byte, the fine_tuning line included";
}

// Fine-tuning weighs the entropy bonus with fine_tune_entropy_coef, training from scratch with
// entropy_coef: each update depends on its own coefficient and not on the other.
TEST(Ppo, AFineTuningUpdateUsesTheFineTuningEntropyBonusAndNotTheOther) {
  auto updated = [](double entropy_coef, double fine_tune_entropy_coef, bool fine_tuning) {
    common::LearnConfig cfg;
    cfg.hidden_layers = 1;
    cfg.hidden_units = 16;
    cfg.entropy_coef = entropy_coef;
    cfg.fine_tune_entropy_coef = fine_tune_entropy_coef;
    learn::Ppo p(cfg, 0.9);
    if (fine_tuning) p.restart_schedule();
    const learn::Episode ep = sampled_episode(p, 4, 10);
    (void)p.update(ep);
    return p.actor().net().params();
  };
  const auto tuned = updated(0.01, 0.003, true);
  EXPECT_EQ(updated(0.5, 0.003, true), tuned) << "entropy_coef does not reach a fine-tuning";
  EXPECT_NE(updated(0.01, 0.5, true), tuned) << "fine_tune_entropy_coef does";
  const auto scratch = updated(0.01, 0.003, false);
  EXPECT_EQ(updated(0.01, 0.5, false), scratch)
      << "fine_tune_entropy_coef does not reach training from scratch";
  EXPECT_NE(updated(0.5, 0.003, false), scratch) << "entropy_coef does";
}

TEST(ModelFile, CorruptTruncatedWrongVersionAndWrongShapeAreRefusedAndLeaveThePolicyAlone) {
  auto cfg = small_cfg();
  learn::Ppo a(cfg, 0.9);
  const std::string good = learn::serialize_model(a, {"fruit", "cucumber", 1});
  learn::Ppo b(cfg, 0.9);
  b.actor().net().params().setConstant(0.125);
  const learn::VecR before = b.actor().net().params();
  auto refused = [&](const std::string& bytes, const std::string& what) {
    try {
      learn::deserialize_model(bytes, "m.model", b);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find("m.model"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
    EXPECT_EQ(b.actor().net().params(), before);
  };
  std::string flip = good;
  flip[flip.size() - 9] ^= 0x40;
  refused(flip, "checksum mismatch");
  refused(good.substr(0, good.size() / 2), "checksum mismatch");
  refused(good.substr(0, 20), "truncated");
  std::string v2 = good;
  v2.replace(v2.find(" v2"), 3, " v9");
  refused(v2, "version '9' is not supported");
  refused("hello\n", "not a robocut PPO model");
  auto big = small_cfg();
  big.hidden_units = 32;
  learn::Ppo other(big, 0.9);
  refused(learn::serialize_model(other, {}), "does not match");
  // A file on disk: a failed load leaves the policy alone too, and names the path.
  const std::string path = tmp("corrupt.model");
  std::ofstream(path, std::ios::binary) << flip;
  EXPECT_THROW(learn::load_model(path, b), FormatError);
  EXPECT_THROW(learn::load_model(tmp("missing.model"), b), IoError);
}

namespace {
// A v1 file (everything in doubles, what the double-precision learner wrote) with the same
// content as a v2 file; `poke` changes one network value of the v1 data before the checksum.
std::string as_v1(const std::string& v2, std::size_t na, std::size_t nc, double poke_value = 0,
                  bool poke = false) {
  const std::size_t ck_end = v2.find('\n', v2.find('\n') + 1) + 1;
  const std::size_t data_line = v2.find("\ndata ") + 1;
  const std::size_t data_start = v2.find('\n', data_line) + 1;
  const std::string header = v2.substr(ck_end, data_line - ck_end);
  std::size_t at = data_start;
  std::string data;
  auto floats = [&](std::size_t n) {
    for (std::size_t i = 0; i < n; ++i, at += 4) {
      float f = 0;
      std::memcpy(&f, v2.data() + at, 4);
      double d = f;
      if (poke && data.empty()) d = poke_value;
      data.append(reinterpret_cast<const char*>(&d), 8);
    }
  };
  floats(na + nc);
  data.append(v2, at, (2 * learn::kObsDim + 1) * 8);
  at += (2 * learn::kObsDim + 1) * 8;
  floats((v2.size() - at) / 4);
  const std::string body = header + "data " + std::to_string(data.size()) + "\n" + data;
  return "robocut-ppo v1\nchecksum fnv1a64 " + common::fnv1a64_hex(body) + "\n" + body;
}
}  // namespace

TEST(ModelFile, AVersion1FileOfDoublesStillLoadsAndAValueBeyondFloatsRangeIsRefused) {
  auto cfg = small_cfg();
  learn::Ppo a(cfg, 0.9);
  const std::string v2 = learn::serialize_model(a, {"fruit", "cucumber", 3});
  const auto na = static_cast<std::size_t>(a.actor().net().num_params());
  const auto nc = static_cast<std::size_t>(a.critic().num_params());
  const std::string v1 = as_v1(v2, na, nc);
  ASSERT_GT(v1.size(), v2.size());  // doubles take more room
  learn::Ppo b(cfg, 0.9);
  b.actor().net().params().setConstant(0.5f);
  const auto info = learn::deserialize_model(v1, "old.model", b);
  EXPECT_EQ(info.trained_on, "cucumber");
  EXPECT_EQ(b.actor().net().params(), a.actor().net().params());
  EXPECT_EQ(learn::serialize_model(b, info), v2);  // re-saved as v2, the same bytes
  learn::Ppo c(cfg, 0.9);
  const learn::VecR before = c.actor().net().params();
  try {
    learn::deserialize_model(as_v1(v2, na, nc, 1e300, true), "old.model", c);
    ADD_FAILURE() << "a value of 1e300 was accepted into a float";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("beyond a float's range"), std::string::npos) << e.what();
  }
  EXPECT_EQ(c.actor().net().params(), before);
}

// The triple buffer: the reader always sees one whole published policy (every weight from the
// same publication), never a mix, and never waits. Run under TSan in CI.
TEST(PolicyMailbox, AReaderNeverSeesATornPolicy) {
  auto cfg = small_cfg();
  learn::PolicyMailbox box(cfg);
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    for (int k = 1; k <= 2000; ++k) {
      auto& s = box.write_slot();
      s.actor.net().params().setConstant(static_cast<float>(k));
      s.trained_episodes = k;
      box.publish();
    }
    stop = true;
  });
  std::int64_t last = 0, seen = 0;
  for (;;) {
    const bool done = stop.load();
    if (box.rt_acquire()) {
      const auto& p = box.rt_current();
      const float v = p.actor.net().params()[0];
      ASSERT_EQ(p.actor.net().params().minCoeff(), v);
      ASSERT_EQ(p.actor.net().params().maxCoeff(), v);
      ASSERT_EQ(static_cast<std::int64_t>(v), p.trained_episodes);
      ASSERT_GE(p.trained_episodes, last);  // newer or the same, never older
      last = p.trained_episodes;
      ++seen;
    }
    if (done) break;  // the last publication was taken above, after the writer finished
  }
  writer.join();
  EXPECT_EQ(box.rt_current().trained_episodes, 2000);
  EXPECT_EQ(box.published(), 2000U);
  EXPECT_GT(seen, 0);
}

// The initial value selector chooses the set-points of the next episode where the critic expects
// the highest return from the state that episode starts in: after a stroke boundary where the
// last one ended, after a slice at the next contact as the sequencer hands it over (approach
// speed, contact force; not the last slice's first observation, whose force is the last item's
// stiffness), never the knife pressing on the board, a state no episode starts from.
TEST(Trainer, TheSelectorAsksTheCriticAboutTheStateTheNextEpisodeStartsIn) {
  common::Config cfg;
  cfg.learn.hidden_layers = 2;
  cfg.learn.hidden_units = 16;
  cfg.learn.random_init_episodes = 0;  // the critic chooses from the first episode on
  cfg.control.approach_speed_mps = 0.008;
  cfg.control.contact_force_n = 0.7;
  learn::Ppo ppo(cfg.learn, 0.9);
  learn::PolicyMailbox box(cfg.learn);
  learn::Trainer trainer(cfg, ppo, box, true);
  const learn::Obs handover = learn::make_observation(0, -0.008, 0, -0.7, 0, 0);
  EXPECT_EQ(trainer.contact_state(), handover);
  trainer.publish_start();
  EXPECT_EQ(trainer.selector_state(), handover);

  auto step = [&](int slice, int episode, const learn::Obs& o, double reward) {
    learn::AgentEvent e;
    e.kind = learn::AgentEvent::Kind::kStep;
    e.step.obs = o;
    e.step.action = 1;
    e.step.logp = std::log(0.25);
    e.step.reward = reward;
    e.slice = slice;
    e.episode = episode;
    EXPECT_FALSE(trainer.consume(e));
  };
  auto end = [&](int slice, int episode, const learn::Obs& next, bool slice_end) {
    learn::AgentEvent e;
    e.kind = learn::AgentEvent::Kind::kEpisodeEnd;
    e.next_obs = next;
    e.terminal = slice_end;
    e.slice_end = slice_end;
    e.slice = slice;
    e.episode = episode;
    EXPECT_TRUE(trainer.consume(e));
  };
  // (v_x, v_z [m/s], f_x, f_z [N], Fz~ [N], Vs~ [m/s]); a stiff item: 4.6 N by the first tick
  const learn::Obs contact = learn::make_observation(0, -0.008, 0.1, -4.6, -30, 0.004);
  const learn::Obs mid = learn::make_observation(0.004, -0.011, 0.8, -3.0, -28, 0.006);
  const learn::Obs stroke_end = learn::make_observation(-0.004, -0.011, -0.7, -3.2, -26, 0.006);
  const learn::Obs board = learn::make_observation(0, 0, 0.2, -30.0, -26, 0.006);
  const learn::Obs contact2 = learn::make_observation(0, -0.01, 0.0, -0.7, -24, 0.008);

  step(1, 0, contact, 1.0);
  step(1, 0, mid, 1.1);
  end(1, 0, stroke_end, false);  // a stroke boundary: the cut goes on from here
  EXPECT_EQ(trainer.selector_state(), stroke_end);
  step(1, 1, stroke_end, 1.0);
  end(1, 1, board, true);  // the slice is through: the next episode starts at the next contact
  EXPECT_EQ(trainer.selector_state(), handover);
  EXPECT_NE(trainer.selector_state(), contact);
  EXPECT_NE(trainer.selector_state(), board);
  ASSERT_TRUE(box.rt_acquire());
  const auto& pub = box.rt_current();
  ASSERT_TRUE(pub.have_initial);
  const auto [fz, vs] = ppo.best_initial(handover, learn::SetPointBox::from_config(cfg));
  EXPECT_EQ(pub.initial_fz_n, fz);
  EXPECT_EQ(pub.initial_vs_cm_s, vs);

  step(2, 0, contact2, 1.0);  // another item, another first observation: the same hand-over
  end(2, 0, board, true);
  EXPECT_EQ(trainer.selector_state(), handover);
  EXPECT_EQ(trainer.updates(), 3);
}
