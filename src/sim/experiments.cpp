#include "robocut/sim/experiments.hpp"

namespace robocut::sim {

const std::vector<NamedPolicy>& paper_policies() {
  static const std::vector<NamedPolicy> kPolicies{
      {"chop", -30.0, 0.0}, {"saw", -30.0, 2.0}, {"label", -15.0, 1.0}};
  return kPolicies;
}

std::vector<TableRow> outcome_table(Lockstep& ls, const FoodLibrary& foods, std::uint64_t seed) {
  std::vector<TableRow> rows;
  for (const auto& id : foods.ids()) {
    for (KnifeId k : {KnifeId::kFruit, KnifeId::kSerrated}) {
      for (const auto& pol : paper_policies()) {
        SliceSpec s;
        s.food = id;
        s.knife = k;
        s.fz_n = pol.fz_n;
        s.vs_cm_s = pol.vs_cm_s;
        s.seed = seed;
        s.randomise = false;
        rows.push_back({id, foods.get(id).label, k, pol.name, ls.run_slice(s)});
      }
    }
  }
  return rows;
}

std::string rule_label(Lockstep& ls, const std::string& food, std::uint64_t seed, bool randomise) {
  SliceSpec s;
  s.food = food;
  s.knife = KnifeId::kFruit;
  s.fz_n = -15.0;
  s.vs_cm_s = 1.0;
  s.seed = seed;
  s.randomise = randomise;
  return ls.run_slice(s).cut ? "fruit" : "serrated";
}

int min_cutting_force(Lockstep& ls, const std::string& food, KnifeId knife, double vs_cm_s,
                      std::uint64_t seed) {
  auto cuts = [&](int f) {
    SliceSpec s;
    s.food = food;
    s.knife = knife;
    s.fz_n = -static_cast<double>(f);
    s.vs_cm_s = vs_cm_s;
    s.seed = seed;
    s.randomise = false;
    return ls.run_slice(s).cut;
  };
  if (!cuts(30)) return 0;
  int lo = 0, hi = 30;  // cuts(hi) is true; cuts(lo) taken as false
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    if (cuts(mid)) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  return hi;
}

}  // namespace robocut::sim
