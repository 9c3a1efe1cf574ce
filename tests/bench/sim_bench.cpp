// Simulator speed: a full slice (1 kHz physics + 100 Hz control) in lockstep, on one core.
// Reports simulated seconds per wall-clock second ("x_realtime") and memory per plant instance.
#include <benchmark/benchmark.h>
#include <malloc.h>

#include <memory>

#include "robocut/common/config.hpp"
#include "robocut/sim/lockstep.hpp"

using namespace robocut;

namespace {
struct Libs {
  sim::FoodLibrary foods = sim::FoodLibrary::load(sim::firmware_path("foods.toml"));
  sim::KnifeLibrary knives = sim::KnifeLibrary::load(sim::firmware_path("knives.toml"));
  common::Config cfg = common::load_config(sim::firmware_path("robocut.toml"));
};
Libs& libs() {
  static Libs l;
  return l;
}
}  // namespace

// One full slice per iteration. "x_realtime": all the virtual time the slice simulated (the
// approach from 1 cm above the food, the tare, the cut, the retract) per wall-clock second;
// "x_realtime_cutting": the cutting ticks plus the 0.1 s tare only (the figure reported before
// 2026-12-22, which left the approach and the retract out of the simulated time).
static void BM_FullSlice(benchmark::State& st, const char* food, sim::KnifeId knife, double fz,
                         double vs) {
  sim::Lockstep ls(libs().foods, libs().knives, libs().cfg);
  sim::SliceSpec s;
  s.food = food;
  s.knife = knife;
  s.fz_n = fz;
  s.vs_cm_s = vs;
  s.randomise = true;
  double sim_s = 0, cut_s = 0;
  std::uint64_t seed = 1;
  for (auto _ : st) {
    s.seed = seed++;
    const auto r = ls.run_slice(s);
    sim_s += r.simulated_s;
    cut_s += r.control_ticks * libs().cfg.control.period_ms * 1e-3 + 0.1;
    benchmark::DoNotOptimize(r);
  }
  st.counters["x_realtime"] = benchmark::Counter(sim_s, benchmark::Counter::kIsRate);
  st.counters["x_realtime_cutting"] = benchmark::Counter(cut_s, benchmark::Counter::kIsRate);
  st.counters["sim_s_per_slice"] = sim_s / static_cast<double>(st.iterations());
}
BENCHMARK_CAPTURE(BM_FullSlice, potato_serrated_saw, "potato", sim::KnifeId::kSerrated, -30, 2)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_FullSlice, cucumber_fruit_chop, "cucumber", sim::KnifeId::kFruit, -30, 0)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_FullSlice, carrot_fruit_stuck_10s, "carrot", sim::KnifeId::kFruit, -15, 1)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

// Heap and object size of one plant with a food loaded.
static void BM_PlantMemory(benchmark::State& st) {
  std::size_t heap = 0;
  for (auto _ : st) {
    const auto before = mallinfo2().uordblks;
    auto p = std::make_unique<sim::Plant>(libs().foods, libs().knives, sim::PlantConfig{}, 1);
    p->load_food("potato", 1, true);
    heap = mallinfo2().uordblks - before;
    benchmark::DoNotOptimize(p);
  }
  st.counters["bytes_per_plant"] = static_cast<double>(heap);
}
BENCHMARK(BM_PlantMemory)->Iterations(10);

// The physics step alone.
static void BM_PlantStep(benchmark::State& st) {
  sim::Plant p(libs().foods, libs().knives, sim::PlantConfig{}, 1);
  p.load_food("potato", 1, true);
  p.arm().set_wrist(M_PI);
  p.place_edge_above_food(0.0);
  p.arm().command_velocity(common::Vec3(0.01, 0, -0.002), 1.0);
  for (auto _ : st) {
    p.step();
    benchmark::DoNotOptimize(p.sensor_reading());
  }
}
BENCHMARK(BM_PlantStep);

BENCHMARK_MAIN();
