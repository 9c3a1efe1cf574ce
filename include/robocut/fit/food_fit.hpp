// Fit the simulator's food model to recorded cuts (docs/simulator.md, "Fitting the model to your
// own cuts"): the recorded motion of each slice is re-simulated through the cutting model
// (sim::CuttingModel, the plant's contact law, with its structural compliance), the predicted
// contact force passes the same 30 Hz measurement filter, and the food's free parameters
// minimise the residual to the measured force with Ceres (Huber loss, bounds, parameters in log
// space so that every one stays positive). Each slice also gets a force offset and drift (the
// sensor's zero is never exact), fitted with it. The uncertainty comes from the Jacobian at the
// optimum (Ceres covariance, scaled by the residual variance), where it is full rank.
#pragma once

#include <string>
#include <vector>

#include "robocut/sim/food.hpp"

namespace robocut::fit {

/// One recorded slice, ready to re-simulate: the rows from just above the food to the end of
/// the cutting phase.
struct CutTrace {
  std::string source;  ///< "LOG (slice N)"
  sim::KnifeId knife = sim::KnifeId::kFruit;
  std::vector<double> t_s, depth_m, fz_n, fx_n, x_m;  ///< per row; depth of the edge below the top
  double dt_s = 0.01;                                 ///< median row interval
};

/// The slices of a robocut session log (every slice in its cutting phase). The edge offset and
/// board height come from the log's metadata when it has them, else from `knives` and z = 0; the
/// food's top is the board plus the template's height. Throws IoError / FormatError (no slice).
std::vector<CutTrace> load_traces(const std::string& log_path, const sim::FoodParams& tmpl,
                                  const sim::KnifeLibrary& knives);

/// The parameters that can be set free, by their foods.toml key.
const std::vector<std::string>& fittable_parameters();

struct FitSpec {
  std::vector<std::string> free = {"r_j_m2", "e_pa", "mu"};
  double huber_n = 1.0;  ///< robust loss scale [N]
  double bound_factor =
      30;  ///< each parameter within prior / f .. prior * f (mu, chi: [0, 2], [0, 1])
  int max_iterations = 60;
  double filter_cutoff_hz = 30;            ///< the measurement filter (sensor.filter_cutoff_hz)
  double structure_stiffness_n_m = 30000;  ///< the plant's (sim::PlantConfig)
  /// Throws UsageError naming an unknown or unusable parameter.
  void validate(const sim::FoodParams& prior) const;
};

struct ParamEstimate {
  std::string name;
  double prior = 0, value = 0;
  double rel_sd = -1;  ///< 1-sigma relative uncertainty (-1: not identifiable here)
  bool at_bound = false;
};

struct FitResult {
  sim::FoodParams fitted;
  std::vector<ParamEstimate> params;
  std::vector<double> rms_prior_n, rms_fit_n;  ///< per trace, force residual RMS (Fz and Fx)
  int iterations = 0;
  bool converged = false;
  std::string report;  ///< Ceres' brief report
};

FitResult fit_food(const sim::FoodParams& prior, const sim::KnifeLibrary& knives,
                   const std::vector<CutTrace>& traces, const FitSpec& spec);

/// Force residual RMS of `food` on a trace (with its own best offset and drift), for held-out
/// logs; and the predicted forces (filtered, offset removed) for plots.
double rms_residual(const sim::FoodParams& food, const sim::KnifeLibrary& knives,
                    const CutTrace& trace, const FitSpec& spec,
                    std::vector<double>* fz_pred = nullptr, std::vector<double>* fx_pred = nullptr);

/// A food entry ready for foods.toml ([food.ID], its foam/variability/sources tables).
std::string food_toml(const sim::FoodParams& f, const std::string& id,
                      const std::vector<std::pair<std::string, std::string>>& extra_sources = {});

}  // namespace robocut::fit
