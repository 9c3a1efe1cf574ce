// The force loop's command latency in the simulated cell: a new speedl written to the registers
// at a control tick (every 10 ms, at every phase of the program's loop) until the arm's velocity
// changes, in 2 ms controller cycles. The controller executes the register contract with the
// uploaded program's own timing (sim/program_model.hpp): the shipped program (speedl at the step
// time, moves in a thread) against the one robocut shipped before (speedl(..., 0.02), moves in
// the main loop). Deterministic: the counters are the figures, the time per iteration is not.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <vector>

#include "robocut/common/files.hpp"
#include "robocut/sim/food.hpp"
#include "robocut/sim/plant.hpp"
#include "robocut/sim/program_model.hpp"
#include "robocut/sim/sim_robot.hpp"
#include "robocut/ur/command_map.hpp"
#include "robocut/ur/register_map.hpp"
#include "robocut/ur/rtde_codec.hpp"

using namespace robocut;
namespace regs = ur::regs;

namespace {
const sim::FoodLibrary& foods() {
  static const auto f = sim::FoodLibrary::load(ROBOCUT_SOURCE_DIR "/firmware_cfg/foods.toml");
  return f;
}
const sim::KnifeLibrary& knives() {
  static const auto k = sim::KnifeLibrary::load(ROBOCUT_SOURCE_DIR "/firmware_cfg/knives.toml");
  return k;
}
sim::ProgramModel program(bool shipped) {
  const std::string path = shipped ? ROBOCUT_SOURCE_DIR "/firmware_cfg/robocut_control.script"
                                   : ROBOCUT_SOURCE_DIR "/tests/data/robocut_control_v1.script";
  std::string text = common::read_file(path);
  if (shipped) text = ur::prepare_control_program(text, path, 7, 2.0);
  return sim::parse_program(text).model;
}

void put(sim::SimRobot& r, const char* name, std::int32_t v) {
  std::uint8_t b[8];
  ur::rtde::put_u32(b, static_cast<std::uint32_t>(v));
  r.input_value(name, b);
}
void put_d(sim::SimRobot& r, int reg, double v) {
  std::uint8_t b[8];
  ur::rtde::put_f64(b, v);
  r.input_value("input_double_register_" + std::to_string(reg), b);
}
}  // namespace

static void BM_CommandLatency(benchmark::State& st) {
  const bool shipped = st.range(0) == 1;
  std::vector<int> cycles;
  for (auto _ : st) {
    cycles.clear();
    sim::Plant plant(foods(), knives(), sim::PlantConfig{}, 1);
    plant.load_food("potato", 1, false);
    plant.place_edge_above_food(0.05);
    sim::SimRobot robot(plant);
    (void)robot.request_program(program(shipped));
    double t = 0;
    put(robot, "input_int_register_26", 7);
    put(robot, "input_int_register_25", -1);
    put(robot, "input_int_register_24", regs::kCmdStop);
    put_d(robot, 24, 2.0);
    for (int i = 0; i < 10; ++i) robot.cycle(t += 0.002, true);
    put(robot, "input_int_register_24", regs::kCmdSpeedL);
    put_d(robot, 27, 1.0);  // acceleration
    double v = 0.005;
    int phase = 0;
    for (int change = 0; change < 200; ++change) {
      v = -v;  // a new velocity at this control tick
      put_d(robot, 26, v);
      // The command has reached the arm when its acceleration turns toward the new velocity.
      double prev = plant.arm().velocity().z();
      int n = 0;
      while (n < 100) {
        robot.cycle(t += 0.002, true);
        ++n;
        const double vz = plant.arm().velocity().z();
        if ((vz - prev) * (v > 0 ? 1 : -1) > 0) break;
        prev = vz;
      }
      cycles.push_back(n);
      // The next control tick comes 10 ms after this one: 5 cycles, shifted by one every 7
      // changes so every phase of the program's loop is met.
      const int rest = std::max(0, 5 - n) + ((++phase % 7 == 0) ? 1 : 0);
      for (int i = 0; i < rest; ++i) robot.cycle(t += 0.002, true);
    }
  }
  std::sort(cycles.begin(), cycles.end());
  st.counters["cycles_p50"] = cycles[cycles.size() / 2];
  st.counters["cycles_max"] = cycles.back();
  st.counters["ms_max"] = cycles.back() * 2.0;
  st.SetLabel(shipped ? "shipped program (speedl at get_steptime())"
                      : "v1 program (speedl t = 0.02 s)");
}
BENCHMARK(BM_CommandLatency)->Arg(1)->Arg(0)->Iterations(1);

BENCHMARK_MAIN();
