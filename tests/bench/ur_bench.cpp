// RTDE figures: encode and decode cost per data package, and latency from a state change in the
// simulator to the value being visible in the client's slot (500 Hz, 10 s).
#include <benchmark/benchmark.h>

#include "latency_counters.hpp"

#include <algorithm>
#include <atomic>
#include <ctime>
#include <vector>

#include "robocut/common/clock.hpp"
#include "robocut/sim/rtde_server.hpp"
#include "robocut/ur/register_map.hpp"
#include "robocut/ur/robot_state.hpp"
#include "robocut/ur/rtde_client.hpp"

using namespace robocut;
namespace rtde = ur::rtde;

namespace {
ur::Recipe output_recipe() {
  const std::string types = ur::default_output_types();
  return ur::Recipe::from_reply(ur::default_output_fields(), types, 1, false);
}
}  // namespace

static void BM_DecodeRobotStatePackage(benchmark::State& st) {
  const auto r = output_recipe();
  ur::StateDecoder d(r);
  std::vector<std::uint8_t> payload(r.bytes, 0x3F);
  ur::RobotState s;
  for (auto _ : st) {
    benchmark::DoNotOptimize(d.rt_decode(payload, s));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_DecodeRobotStatePackage);

static void BM_ReassembleAndDecode(benchmark::State& st) {
  const auto r = output_recipe();
  ur::StateDecoder d(r);
  std::vector<std::uint8_t> payload(r.bytes, 0x3F);
  std::uint8_t pkg[rtde::kMaxPackage];
  const auto n = rtde::encode_data_package(1, payload, pkg);
  rtde::Reassembler ra;
  ur::RobotState s;
  rtde::Package p;
  rtde::Reassembler::Error e;
  for (auto _ : st) {
    ra.feed({pkg, n});
    ra.next(p, e);
    d.rt_decode(p.payload.subspan(1), s);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ReassembleAndDecode);

static void BM_EncodeCommandPackage(benchmark::State& st) {
  const auto r = ur::Recipe::from_reply(
      ur::command_input_fields(),
      "INT32,INT32,INT32,DOUBLE,DOUBLE,DOUBLE,DOUBLE,DOUBLE,DOUBLE,DOUBLE,DOUBLE", 1, true);
  ur::CommandEncoder enc(r);
  const double p[8] = {0.01, 0, -0.02, 1, 0, 0, 0, 0};
  std::int32_t seq = 0;
  for (auto _ : st) benchmark::DoNotOptimize(enc.rt_encode(ur::regs::kCmdSpeedL, ++seq, 7, p));
}
BENCHMARK(BM_EncodeCommandPackage);

namespace {
/// A controller whose output register 24 changes every 10th cycle, stamping when.
class Stamper final : public sim::RtdeBackend {
 public:
  std::vector<std::int64_t> t_change = std::vector<std::int64_t>(10000, 0);
  std::atomic<int> value{0};
  common::MonotonicClock clock;
  std::uint64_t n = 0;
  bool output_type(std::string_view name, rtde::FieldType& t) const override {
    t = name == "timestamp" ? rtde::FieldType::kDouble
        : (name.find("double") != std::string_view::npos ||
           name.find("TCP") != std::string_view::npos || name == "actual_q")
            ? (name.find("register") != std::string_view::npos ? rtde::FieldType::kDouble
                                                               : rtde::FieldType::kVector6d)
        : (name.find("bits") != std::string_view::npos || name == "runtime_state")
            ? rtde::FieldType::kUint32
            : rtde::FieldType::kInt32;
    return true;
  }
  void output_value(std::string_view name, std::uint8_t* out) const override {
    rtde::FieldType t;
    output_type(name, t);
    std::fill(out, out + rtde::field_size(t), 0);
    if (name == "output_int_register_24")
      rtde::put_u32(out, static_cast<std::uint32_t>(value.load()));
  }
  bool input_type(std::string_view, rtde::FieldType& t) const override {
    t = rtde::FieldType::kDouble;
    return true;
  }
  void input_value(std::string_view, const std::uint8_t*) override {}
  void cycle(double, bool) override {
    if (++n % 10 == 0 && value.load() + 1 < static_cast<int>(t_change.size())) {
      t_change[static_cast<std::size_t>(value.load() + 1)] = clock.now_ns();
      value.store(value.load() + 1);
    }
  }
};
}  // namespace

static void BM_StateChangeToClientSlotLatency(benchmark::State& st) {
  for (auto _ : st) {
    Stamper backend;
    sim::RtdeServer server({}, backend);
    server.start();
    ur::RtdeClientOptions o;
    o.port = server.port();
    o.realtime_thread = true;
    ur::RtdeClient c(o);
    c.connect();
    common::MonotonicClock clock;
    std::vector<std::int64_t> lat;
    int seen = 0;
    ur::RobotState s;
    const auto t_end = clock.now_ns() + 10 * common::kNsPerS;
    // Poll at 2 kHz (a busy spin would compete for the 2 cores with the threads measured); the
    // client stamps each state when it lands in the slot (received_ns).
    timespec ts{0, 500'000};
    while (clock.now_ns() < t_end) {
      if (c.rt_latest(s) && s.out_int[0] > seen) {
        seen = s.out_int[0];
        if (backend.t_change[static_cast<std::size_t>(seen)] != 0) {
          lat.push_back(s.received_ns - backend.t_change[static_cast<std::size_t>(seen)]);
        }
      }
      nanosleep(&ts, nullptr);
    }
    c.disconnect();
    server.stop();
    bench::report_latency(st, lat, "changes");
  }
}
BENCHMARK(BM_StateChangeToClientSlotLatency)
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

BENCHMARK_MAIN();
