#include "robocut/eval/sweep.hpp"

#include <algorithm>

namespace robocut::eval {

SweepCell fixed_policy_point(sim::KnifeId k) {
  SweepCell c;
  c.fz_n = -30.0;
  c.vs_cm_s = k == sim::KnifeId::kSerrated ? 2.0 : 0.0;
  return c;
}

std::vector<double> default_sweep_forces() {
  std::vector<double> v;
  for (int i = 0; i < 12; ++i) v.push_back(-30.0 + 2.5 * i);
  return v;
}

std::vector<double> default_sweep_speeds() {
  std::vector<double> v;
  for (int i = 0; i < 9; ++i) v.push_back(0.25 * i);
  return v;
}

namespace {

SweepCell measure(const sim::Lockstep& ls, const SweepSpec& spec, double fz, double vs,
                  const std::function<void()>& tick) {
  SweepCell c;
  c.fz_n = fz;
  c.vs_cm_s = vs;
  double speed = 0;
  for (int s = 0; s < spec.seeds; ++s) {
    sim::SliceSpec sl;
    sl.food = spec.food;
    sl.knife = spec.knife;
    sl.fz_n = fz;
    sl.vs_cm_s = vs;
    sl.seed = spec.seed0 + static_cast<std::uint64_t>(s);
    sl.timeout_s = ls.config().safety.slice_timeout_s;
    const auto r = ls.run_slice(sl);
    ++c.runs;
    c.cuts += r.cut ? 1 : 0;
    c.time_s += r.metrics.time_s;
    c.energy_j += r.metrics.energy_j;
    c.peak_fz_n += r.peak_fz_n;
    c.peak_fx_n += r.peak_fx_n;
    c.reward += r.metrics.reward;
    c.discounted_return += r.metrics.discounted_return;
    c.cr_cm_s += r.metrics.cr_cm_s;
    speed += r.metrics.mean_vz_cm_s;
    if (tick) tick();
  }
  const double n = std::max(1, c.runs);
  c.cut_share = c.cuts / n;
  c.time_s /= n;
  c.energy_j /= n;
  c.peak_fz_n /= n;
  c.peak_fx_n /= n;
  c.reward /= n;
  c.discounted_return /= n;
  c.cr_cm_s /= n;
  c.ce = c.energy_j > 0 ? speed / n / c.energy_j : 0.0;
  return c;
}

}  // namespace

SweepResult run_sweep(const sim::Lockstep& ls, const SweepSpec& spec,
                      const std::function<void(int, int)>& progress) {
  SweepResult out;
  out.food = spec.food;
  out.knife = spec.knife;
  const int total = static_cast<int>(spec.fz_n.size() * spec.vs_cm_s.size() + 1) * spec.seeds;
  int done = 0;
  const auto tick = [&] {
    ++done;
    if (progress) progress(done, total);
  };
  for (const double fz : spec.fz_n) {
    for (const double vs : spec.vs_cm_s) out.cells.push_back(measure(ls, spec, fz, vs, tick));
  }
  const SweepCell fp = fixed_policy_point(spec.knife);
  out.fixed_policy = measure(ls, spec, fp.fz_n, fp.vs_cm_s, tick);
  for (std::size_t i = 0; i < out.cells.size(); ++i) {
    const auto& c = out.cells[i];
    if (c.cuts < c.runs) continue;
    if (out.best < 0 || c.reward > out.cells[static_cast<std::size_t>(out.best)].reward)
      out.best = static_cast<int>(i);
  }
  return out;
}

}  // namespace robocut::eval
