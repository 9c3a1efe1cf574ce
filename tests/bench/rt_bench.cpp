// Ring throughput, two-thread round-trip latency and latest-slot cost.
#include <benchmark/benchmark.h>

#include <atomic>
#include <thread>

#include "robocut/log/session_log.hpp"
#include "robocut/rt/latest_slot.hpp"
#include "robocut/rt/spsc_ring.hpp"

using robocut::rt::OnFull;
using robocut::rt::SpscRing;

// Single-thread push+pop of an 8-byte record (the cost floor).
static void BM_RingPushPopSameThread(benchmark::State& st) {
  SpscRing<std::uint64_t> q(1024);
  std::uint64_t v = 0;
  for (auto _ : st) {
    q.try_push(v);
    q.try_pop(v);
    benchmark::DoNotOptimize(v);
  }
  st.SetItemsProcessed(st.iterations());
}
BENCHMARK(BM_RingPushPopSameThread);

// Producer thread -> consumer thread throughput, items of 8 bytes or a full LogRecord.
template <typename T>
static void BM_RingThroughputTwoThreads(benchmark::State& st) {
  constexpr std::uint64_t kBatch = 1 << 16;
  SpscRing<T> q(4096);
  for (auto _ : st) {
    std::thread prod([&] {
      T item{};
      for (std::uint64_t i = 0; i < kBatch;) {
        if (q.try_push(item)) ++i;
      }
    });
    T out{};
    for (std::uint64_t got = 0; got < kBatch;) {
      if (q.try_pop(out)) ++got;
    }
    prod.join();
    benchmark::DoNotOptimize(out);
  }
  st.SetItemsProcessed(static_cast<std::int64_t>(st.iterations() * kBatch));
}
BENCHMARK_TEMPLATE(BM_RingThroughputTwoThreads, std::uint64_t)->UseRealTime();
BENCHMARK_TEMPLATE(BM_RingThroughputTwoThreads, robocut::log::LogRecord)->UseRealTime();

// Ping-pong through two rings: one iteration is one round trip between two threads.
static void BM_RingRoundTripTwoThreads(benchmark::State& st) {
  SpscRing<std::uint64_t> ping(16), pong(16);
  std::atomic<bool> stop{false};
  std::thread echo([&] {
    std::uint64_t v;
    while (!stop.load(std::memory_order_relaxed)) {
      if (ping.try_pop(v)) {
        while (!pong.try_push(v)) {
        }
      }
    }
  });
  std::uint64_t v = 0;
  for (auto _ : st) {
    while (!ping.try_push(v)) {
    }
    while (!pong.try_pop(v)) {
    }
    ++v;
  }
  stop = true;
  echo.join();
}
BENCHMARK(BM_RingRoundTripTwoThreads)->UseRealTime();

static void BM_SlotWriteLogRecord(benchmark::State& st) {
  robocut::rt::LatestSlot<robocut::log::LogRecord> s;
  robocut::log::LogRecord r{};
  for (auto _ : st) {
    r.t_s += 1;
    s.write(r);
  }
}
BENCHMARK(BM_SlotWriteLogRecord);

static void BM_SlotReadLogRecord(benchmark::State& st) {
  robocut::rt::LatestSlot<robocut::log::LogRecord> s;
  robocut::log::LogRecord r{};
  s.write(r);
  for (auto _ : st) {
    benchmark::DoNotOptimize(s.read(r));
  }
}
BENCHMARK(BM_SlotReadLogRecord);

BENCHMARK_MAIN();
