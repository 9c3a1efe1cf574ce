// The learner's costs: actor inference on the control thread (goal <= 10 us), one PPO update after
// an episode (goal <= 20 ms, learner thread), the initial value selector, and lockstep training
// throughput (slices per second through the control step with the agent and the updates).
#include <benchmark/benchmark.h>

#include "robocut/common/config.hpp"
#include "robocut/eval/ppo_training.hpp"
#include "robocut/learn/ppo.hpp"

using namespace robocut;

namespace {
const common::Config& cfg() {
  static const common::Config c = common::load_config(sim::firmware_path("robocut.toml"));
  return c;
}
learn::Episode episode(learn::Ppo& ppo, int steps, std::uint64_t seed) {
  common::Rng rng(seed);
  learn::Episode ep;
  for (int k = 0; k < steps; ++k) {
    learn::Transition t;
    t.obs = {
        rng.normal(), -1 + 0.3 * rng.normal(), 3 * rng.normal(), -8 + 3 * rng.normal(), -20, 1};
    t.action = ppo.actor().rt_act(t.obs, rng, false, t.logp);
    t.reward = rng.normal();
    ep.steps.push_back(t);
  }
  ep.next_obs = ep.steps.back().obs;
  return ep;
}
}  // namespace

static void BM_ActorInference(benchmark::State& st) {
  learn::Ppo ppo(cfg().learn, cfg().reward.gamma);
  common::Rng rng(1);
  const learn::Obs o{0.5, -1.0, 2.0, -6.0, -20.0, 1.0};
  double logp = 0;
  int a = 0;
  for (auto _ : st) {
    a += ppo.actor().rt_act(o, rng, false, logp);
    benchmark::DoNotOptimize(a);
  }
}
BENCHMARK(BM_ActorInference);

// A stroke at 2 cm/s is 30-60 policy steps; a 10 s time-out is 100.
// Each iteration updates a fresh copy of the same policy on its own episode (repeating updates
// on one episode would drift from the collecting policy and stop early on the KL).
static void BM_PpoUpdate(benchmark::State& st) {
  const learn::Ppo pristine(cfg().learn, cfg().reward.gamma);
  learn::Ppo tmp = pristine;
  const auto ep = episode(tmp, static_cast<int>(st.range(0)), 3);
  double epochs = 0, n = 0;
  for (auto _ : st) {
    st.PauseTiming();
    learn::Ppo ppo = pristine;
    st.ResumeTiming();
    const auto s = ppo.update(ep);
    benchmark::DoNotOptimize(s.policy_loss);
    epochs += s.epochs;
    n += 1;
  }
  st.counters["epochs_run"] = epochs / n;
}
BENCHMARK(BM_PpoUpdate)->Arg(30)->Arg(100)->Unit(benchmark::kMillisecond);

static void BM_InitialValueSelector(benchmark::State& st) {
  learn::Ppo ppo(cfg().learn, cfg().reward.gamma);
  const auto box = learn::SetPointBox::from_config(cfg());
  const learn::Obs o{0.5, -1.0, 2.0, -6.0, -20.0, 1.0};
  for (auto _ : st) {
    const auto r = ppo.best_initial(o, box);
    benchmark::DoNotOptimize(r.first);
  }
}
BENCHMARK(BM_InitialValueSelector)->Unit(benchmark::kMillisecond);

// Training from scratch on one food, 5 slices per iteration: the throughput in slices/s.
static void BM_LockstepTraining(benchmark::State& st, const char* food, sim::KnifeId k) {
  static const sim::FoodLibrary foods = sim::FoodLibrary::load(sim::firmware_path("foods.toml"));
  static const sim::KnifeLibrary knives =
      sim::KnifeLibrary::load(sim::firmware_path("knives.toml"));
  const sim::Lockstep ls(foods, knives, cfg());
  std::int64_t slices = 0;
  std::uint64_t seed = 1;
  for (auto _ : st) {
    learn::Ppo ppo(cfg().learn, cfg().reward.gamma);
    eval::TrainSpec s;
    s.food = food;
    s.knife = k;
    s.slices = 5;
    s.seed = seed++;
    const auto r = eval::run_ppo(ls, ppo, s);
    slices += static_cast<std::int64_t>(r.slices.size());
  }
  st.counters["slices_per_s"] =
      benchmark::Counter(static_cast<double>(slices), benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_LockstepTraining, cucumber, "cucumber", sim::KnifeId::kFruit)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_LockstepTraining, baguette, "baguette", sim::KnifeId::kSerrated)
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
