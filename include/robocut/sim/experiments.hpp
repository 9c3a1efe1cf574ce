// Offline experiments on the lockstep plant: the knife-class table and the minimal cutting force.
#pragma once

#include <string>
#include <vector>

#include "robocut/sim/lockstep.hpp"

namespace robocut::sim {

/// The paper's fixed policies and its labelling rule.
struct NamedPolicy {
  std::string name;
  double fz_n;
  double vs_cm_s;
};
/// chop (-30 N, 0), saw (-30 N, 2 cm/s), label (-15 N, 1 cm/s).
const std::vector<NamedPolicy>& paper_policies();

struct TableRow {
  std::string food;
  std::string label;
  KnifeId knife;
  std::string policy;
  SliceResult result;
};

/// Every food x knife x paper policy, nominal samples, seed `seed`.
std::vector<TableRow> outcome_table(Lockstep& ls, const FoodLibrary& foods, std::uint64_t seed);

/// Class of `food` by the paper's rule on one sample: "serrated" if the fruit knife is stuck under
/// (-15 N, 1 cm/s) within 10 s, else "fruit".
std::string rule_label(Lockstep& ls, const std::string& food, std::uint64_t seed, bool randomise);

/// Smallest |Fz~| (1 N steps, 1..30 N) that cuts within the time-out; 0 if none does.
/// Assumes cutting is monotone in |Fz~| (bisection).
int min_cutting_force(Lockstep& ls, const std::string& food, KnifeId knife, double vs_cm_s,
                      std::uint64_t seed);

}  // namespace robocut::sim
