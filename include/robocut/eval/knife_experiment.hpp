// Trial-cut collection on the lockstep plant (through the control step) and the paper's
// knife-selection experiments: module eval (the knife module itself needs no simulator).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "robocut/knife/classifier.hpp"
#include "robocut/knife/dataset.hpp"
#include "robocut/sim/lockstep.hpp"

namespace robocut::eval {

using knife::Dataset;
using knife::FeatureSpec;
using knife::GridOptions;
using knife::KnifeModel;
using knife::Sample;
using knife::TrialCut;
using knife::TrialFeatures;
using knife::TrialRow;

/// The paper's six parameter sets: Fz~ in {-5, -10} N x Vs~ in {0, 0.5, 1.0} cm/s.
std::vector<TrialCut> paper_parameter_sets();
/// The paper's single-set accuracies (table in paper-spec.md), 0 if not a paper set.
double paper_single_set_accuracy(const TrialCut& t);

/// One trial cut in lockstep (fruit knife, randomised sample); returns its features.
TrialFeatures run_trial(sim::Lockstep& ls, const std::string& food, const TrialCut& t,
                        std::uint64_t seed, int trial_index, const FeatureSpec& spec);

/// Trial cuts for every food x parameter set x repetition. The trials of one (food, rep) are cut
/// on the same randomised sample (as a pair in the vise). Labels from the food library.
std::vector<TrialRow> collect(sim::Lockstep& ls, const sim::FoodLibrary& foods,
                              const std::vector<std::string>& food_ids,
                              const std::vector<TrialCut>& sets, int reps, std::uint64_t seed,
                              const FeatureSpec& spec,
                              const std::function<void(int, int)>& progress = {});

struct SingleSetResult {
  TrialCut set;
  double accuracy = 0;
  double paper = 0;
};

struct FoodHoldoutStat {
  std::string food;
  std::string label;
  int held_out = 0;        ///< splits in which the food was unseen
  double error_rate = 0;   ///< share of its samples misclassified when unseen
  double mean_margin = 0;  ///< mean y * decision over those samples (> 0: right side)
  double min_margin = 0;
};

struct HoldoutResult {
  int splits = 0;
  double mean = 0, worst = 1;
  std::vector<std::string> worst_split;  ///< held-out foods of the worst split
  std::vector<FoodHoldoutStat> foods;    ///< sorted hardest first
};

struct ExperimentOptions {
  int reps = 5;
  std::uint64_t seed = 1;
  double train_fraction = 0.3;  ///< the paper's 3:7 split
  std::vector<std::string> unseen{"bread", "apple", "tomato", "zucchini"};
  bool holdout = true;  ///< all C(n, 4) splits
  /// Also the pair with the knife's descent as a third feature per trial (issue 11): (2), (3)
  /// and (4) again with it, reported beside the paper's features.
  bool descent = true;
  GridOptions grid;
  GridOptions holdout_grid;  ///< grid for the 1001 splits (coarser by default)
  ExperimentOptions();
};

struct ExperimentResult {
  std::vector<SingleSetResult> single_set;
  double pair_accuracy = 0;
  std::vector<std::string> unseen;
  double unseen_split_accuracy = 0;
  HoldoutResult holdout;
  /// The same with the descent feature (ExperimentOptions::descent; otherwise unset).
  bool descent = false;
  double pair_descent_accuracy = 0;
  double unseen_split_descent_accuracy = 0;
  HoldoutResult holdout_descent;
  int trials = 0;
};

/// Stratified split of samples into (train, validation) with `train_fraction` of each class.
void stratified_split(const std::vector<Sample>& all, double train_fraction, std::uint64_t seed,
                      std::vector<Sample>& train, std::vector<Sample>& validation);

ExperimentResult run_experiment(const std::vector<TrialRow>& rows, const ExperimentOptions& opt,
                                const std::function<void(const std::string&)>& progress = {});

}  // namespace robocut::eval
