// PPO training and evaluation in lockstep: the daemon's control step (sim::LockstepCell) with the
// PolicyAgent as its set-point source, and the learner's side (learn::Ppo) run between ticks, on
// the same hand-off the daemon uses (an SPSC ring of transitions, a triple buffer of weights
// adopted at episode starts). One food item, `slices` slices in one cut request (approach,
// cut, retract, advance), a fresh cross-section per slice.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "robocut/learn/metrics.hpp"
#include "robocut/learn/ppo.hpp"
#include "robocut/learn/trainer.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/sim/lockstep.hpp"

namespace robocut::eval {

struct TrainSpec {
  std::string food;
  sim::KnifeId knife = sim::KnifeId::kFruit;
  int slices = 10;
  std::uint64_t seed = 1;  ///< food sample, sensor noise and action sampling
  bool randomise = true;
  bool frozen = false;  ///< run the policy without learning
  bool greedy = false;  ///< take the most probable action (evaluation)
  /// Every control tick of the cut (time from the request), a session log robocut-replay
  /// reproduces and `--metrics` measures as the run did. Not owned; written between ticks.
  log::SessionLogWriter* log = nullptr;
};

using learn::EpisodeRecord;

/// Converged at slice k (1-based) when over slices k-2..k the R values lie within 10 % (or
/// 0.05) of their mean and the mean policy entropy of each is below 0.7 nats (ln 4 = 1.39
/// is uniform over the four actions; at a corner of the box two actions are both clamped no-ops,
/// so a converged policy may keep ln 2 = 0.69 between them): the paper's "reward flat, entropy
/// low".
struct Convergence {
  int slice = -1;  ///< -1: not converged
  static constexpr double kRewardBand = 0.10, kRewardAbs = 0.05, kEntropy = 0.7;
};

/// The set-points in force at one policy step (Fz~ [N], Vs~ [cm/s]).
struct SetPointSample {
  int slice = 0, step = 0;
  double fz_n = 0, vs_cm_s = 0;
};

struct TrainResult {
  std::vector<learn::SliceMetrics> slices;
  std::vector<SetPointSample> trace;  ///< every policy step's set-points, in order
  std::vector<double> slice_entropy;  ///< mean policy entropy per slice
  std::vector<EpisodeRecord> episodes;
  learn::MetricsSummary last3;
  Convergence convergence;
  std::int64_t dropped = 0;  ///< transitions the ring refused (0 unless something is wrong)
  double wall_s = 0;
  double sim_s = 0;
  common::Fault fault = common::Fault::kNone;
};

/// The paper's convergence test over per-slice R and entropy (see Convergence): the first slice
/// (1-based) that ends a window of 3 meeting it, -1 if none does.
int convergence_slice(const std::vector<learn::SliceMetrics>& s, const std::vector<double>& ent);

/// Whether slices k-2..k (0-based, k >= 2) meet the convergence criterion: all cut, R within
/// the band of their mean, each slice's mean entropy below Convergence::kEntropy.
bool converged_over(const std::vector<learn::SliceMetrics>& s, const std::vector<double>& ent,
                    std::size_t k);

/// One seeded pre-training run, as the choice of the model to ship sees it.
struct PretrainCandidate {
  int seed = 0;
  bool converged_at_end = false;  ///< its last 3 slices meet the convergence criterion
  double entropy_last3 = 0;       ///< mean of the last 3 slices' mean policy entropy [nats]
  double r_last3 = 0;             ///< R over the last 3 slices
  int converged_at_slice = -1;    ///< first slice meeting the criterion (-1: none)
};

/// How far below the best converged candidate's R a candidate may be and still be shipped.
inline constexpr double kPretrainRWithin = 0.05;
/// The candidate to ship (index into `c`), from the training runs alone: of those whose last 3
/// slices meet the convergence criterion and whose R over them is within kPretrainRWithin (5 %)
/// of the best such R, the one with the lowest mean entropy over them (the paper's "entropy ->
/// 0": the policy that has settled, on a setting as good as the others found); ties go to the
/// lower seed. -1 when no candidate ends converged.
int pick_pretrained(const std::vector<PretrainCandidate>& c);

/// `run`'s slices and entropies as a candidate of seed `seed`.
PretrainCandidate pretrain_candidate(int seed, const TrainResult& run);

/// Train (or run, with spec.frozen) `ppo` on `spec.slices` slices of one food. `progress` is
/// called after every slice with (slices done, its metrics).
TrainResult run_ppo(const sim::Lockstep& ls, learn::Ppo& ppo, const TrainSpec& spec,
                    const std::function<void(int, const learn::SliceMetrics&)>& progress = {});

}  // namespace robocut::eval
