// PPO for the two set-points (the paper's "RL adaptive controller", docs/learning.md).
//
// Observation (6): [v_x, v_z, f_x, f_z, Fz~, Vs~] at the policy rate, in cm/s and N; actions (4):
// Fz~ -unit (press harder), Fz~ +unit, Vs~ -unit, Vs~ +unit. Actor and critic are separate MLPs
// (6 -> 128 -> 128 -> 128 -> 4 logits, and -> 1 value). An episode is one back-and-forth stroke;
// PPO updates after every episode (10 epochs of minibatches of 64, clip 0.2, GAE gamma 0.9,
// lambda 0.95, Adam 1e-3 decayed x0.3 every 50 epochs), with advantage normalisation, observation
// normalisation frozen while an episode runs, an entropy bonus, a value-loss weight,
// gradient-norm clipping and an approximate-KL early stop. An episode that ends at the board is
// terminal; one that ends at a stroke boundary or at the time-out is truncated and bootstraps
// from the critic's value of the state it stopped in.
//
// Thread contract: ActorPolicy::rt_act is RT-safe (control thread, on its own ActorPolicy); Ppo
// belongs to the learner thread (update() allocates).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/common/random.hpp"
#include "robocut/learn/mlp.hpp"

namespace robocut::learn {

inline constexpr int kObsDim = 6;
inline constexpr int kNumActions = 4;
using Obs = std::array<double, kObsDim>;

/// The four discrete actions.
enum class Action : int { kFzDown = 0, kFzUp = 1, kVsDown = 2, kVsUp = 3 };

/// Bounds and step sizes of the set-points the actions move.
struct SetPointBox {
  double fz_min_n = -30, fz_max_n = 0;  ///< Fz~ bounds [N]
  double vs_max_cm_s = 2;               ///< Vs~ in [0, vs_max] [cm/s]
  double fz_unit_n = 2, vs_unit_cm_s = 0.2;
  static SetPointBox from_config(const common::Config& cfg);
};

/// Set-points after an action, clamped to the box; `limited` says a bound stopped it.
struct ActionResult {
  double fz_n = 0, vs_cm_s = 0;
  bool limited = false;
};
ActionResult apply_action(const SetPointBox& box, double fz_n, double vs_cm_s, int action) noexcept;

/// The observation vector (units: cm/s and N) from the quantities the controller sees.
Obs make_observation(double vx_mps, double vz_mps, double fx_n, double fz_n, double fz_target_n,
                     double vs_mps) noexcept;

/// Running mean and variance of the observations (Welford), with a prior that puts the raw
/// quantities on a unit scale before any data. Frozen while an episode runs: update() is called
/// with an episode's observations after its PPO update.
struct ObsNorm {
  Obs mean{}, m2{};
  double count = 0;
  ObsNorm();  ///< the prior (docs/learning.md)
  void update(const Obs& x) noexcept;
  [[nodiscard]] double std_of(int i) const noexcept;
  /// Normalised and clipped to +-clip (computed in double, then rounded to T). RT-safe.
  template <class T>
  void rt_apply(const Obs& raw, double clip, T* out) const noexcept {
    for (int i = 0; i < kObsDim; ++i) {
      const double z =
          (raw[static_cast<std::size_t>(i)] - mean[static_cast<std::size_t>(i)]) / std_of(i);
      out[i] = static_cast<T>(z < -clip ? -clip : (z > clip ? clip : z));
    }
  }
};

/// The control thread's side: the actor, the frozen normalisation and the sampling.
class ActorPolicy {
 public:
  explicit ActorPolicy(const common::LearnConfig& cfg);
  /// Sample an action (or take the most probable with `greedy`); `logp` = its log-probability
  /// and `probs` the distribution. RT-safe.
  int rt_act(const Obs& obs, common::Rng& rng, bool greedy, double& logp) noexcept;
  [[nodiscard]] const std::array<double, kNumActions>& probs() const noexcept { return probs_; }
  [[nodiscard]] double entropy() const noexcept;
  Mlp& net() noexcept { return net_; }
  ObsNorm& norm() noexcept { return norm_; }
  [[nodiscard]] const Mlp& net() const noexcept { return net_; }
  [[nodiscard]] const ObsNorm& norm() const noexcept { return norm_; }
  /// Take weights and normalisation from another policy of the same shape (no allocation).
  void copy_from(const ActorPolicy& o) noexcept;

 private:
  Mlp net_;
  ObsNorm norm_;
  double clip_;
  std::array<Real, kObsDim> x_{};
  std::array<double, kNumActions> probs_{};
};

/// One policy step as the learner receives it.
struct Transition {
  Obs obs{};
  int action = 0;
  double logp = 0;    ///< log-probability under the policy that acted
  double reward = 0;  ///< the step's reward (learn/metrics.hpp), penalty included
};

struct Episode {
  std::vector<Transition> steps;
  Obs next_obs{};         ///< the state after the last step (bootstraps a truncated episode)
  bool terminal = false;  ///< ended at the board: nothing follows; otherwise truncated
};

struct UpdateStats {
  int steps = 0;
  int epochs = 0;  ///< epochs run (fewer than configured after a KL early stop)
  bool kl_stop = false;
  double policy_loss = 0, value_loss = 0, entropy = 0;
  double approx_kl = 0;  ///< mean over the last epoch's minibatches, (r - 1) - log r
  /// How far the policy that collected the episode is from the one the update starts from:
  /// k3 estimate of KL(behaviour || proximal), 0 when the episode ran on the newest policy
  /// (in the daemon an episode that starts at a stroke reversal runs on the policy one update
  /// older, because the update of the episode that just ended is still being computed).
  double stale_kl = 0;
  double max_weight = 1;   ///< largest importance weight proximal / behaviour, before truncation
  int gradient_steps = 0;  ///< minibatch steps applied (0: stopped before the first)
  double clip_fraction = 0;
  double grad_norm = 0;  ///< actor's, before clipping, last minibatch
  double lr = 0;
  double explained_variance = 0;
  double episode_return = 0;  ///< undiscounted sum of the episode's rewards
  double update_ms = 0;       ///< wall time of the update (learner thread)
};

/// GAE(gamma, lambda) advantages and value targets of one episode; `values` has one entry per
/// step and `bootstrap` is the value after the last step (0 for a terminal episode). Pure.
void gae(const std::vector<double>& rewards, const std::vector<double>& values, double bootstrap,
         double gamma, double lambda, std::vector<double>& adv, std::vector<double>& ret);

/// The PPO policy objective on a minibatch: loss = mean(-w min(r A, clip(r) A)) - c_e mean(H),
/// with r = exp(logp - logp_prox) against the proximal policy (the one the update started from)
/// and w its importance weight pi_prox / pi_behaviour, a constant: the decoupled objective of
/// Hilton, Cobbe and Schulman, "Batch size-invariance for policy optimization" (NeurIPS 2022).
/// `weight` empty: w = 1, the proximal policy collected the data (plain PPO). `dlogits` (actions x
/// batch) receives d loss / d logits. Also the k3 approximate KL mean((r - 1) - log r) from the
/// proximal policy, the mean entropy and the clipped fraction. Pure.
struct PolicyLoss {
  double loss = 0, approx_kl = 0, entropy = 0, clip_fraction = 0;
};
PolicyLoss policy_loss(const Eigen::MatrixXd& logits, const std::vector<int>& actions,
                       const std::vector<double>& logp_prox, const std::vector<double>& adv,
                       double clip, double entropy_coef, Eigen::MatrixXd& dlogits,
                       const std::vector<double>& weight = {});

class Ppo {
 public:
  Ppo(const common::LearnConfig& cfg, double gamma);

  /// One PPO update on a finished episode, then the normalisation takes in its observations.
  UpdateStats update(const Episode& ep);
  /// Critic's value of a raw observation (learner thread).
  double value(const Obs& raw);
  /// The initial value selector: (Fz~, Vs~) in the box that maximises the critic's value with
  /// the rest of the observation from `at` (NLopt, bounded, from a coarse grid's best point).
  std::pair<double, double> best_initial(const Obs& at, const SetPointBox& box);

  ActorPolicy& actor() noexcept { return actor_; }
  [[nodiscard]] const ActorPolicy& actor() const noexcept { return actor_; }
  Mlp& critic() noexcept { return critic_; }
  [[nodiscard]] const Mlp& critic() const noexcept { return critic_; }
  [[nodiscard]] const common::LearnConfig& config() const noexcept { return cfg_; }
  [[nodiscard]] double gamma() const noexcept { return gamma_; }

  std::int64_t episodes = 0;      ///< episodes trained on
  std::int64_t epochs_total = 0;  ///< epochs run (the learning-rate schedule's clock)
  /// Fine-tune from here: restart the learning-rate schedule, at `fine_tune_learning_rate`,
  /// and the optimiser (a pre-trained model on a new food); the entropy bonus becomes
  /// `fine_tune_entropy_coef`.
  void restart_schedule();
  /// Whether this policy is being fine-tuned (its schedule runs from fine_tune_learning_rate,
  /// its bonus is fine_tune_entropy_coef); stored in the model file, so a resumed fine-tuning
  /// keeps both.
  [[nodiscard]] bool fine_tuning() const noexcept { return fine_tuning_; }
  void set_fine_tuning(bool on) noexcept { fine_tuning_ = on; }
  [[nodiscard]] double learning_rate() const noexcept;

  // Optimiser state (saved with the model so training can resume bit-exactly).
  Adam& actor_adam() noexcept { return actor_adam_; }
  Adam& critic_adam() noexcept { return critic_adam_; }
  [[nodiscard]] const Adam& actor_adam() const noexcept { return actor_adam_; }
  [[nodiscard]] const Adam& critic_adam() const noexcept { return critic_adam_; }
  common::Rng& rng() noexcept { return rng_; }

 private:
  common::LearnConfig cfg_;
  double gamma_;
  ActorPolicy actor_;
  Mlp critic_;
  Adam actor_adam_, critic_adam_;
  common::Rng rng_;
  bool fine_tuning_ = false;
};

/// The network shape a configuration asks for: {6, units x layers, outputs}.
std::vector<int> network_sizes(const common::LearnConfig& cfg, int outputs);

}  // namespace robocut::learn
