// Latency samples [ns] into benchmark counters: p50, p99, max [us] and the sample count.
#pragma once

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

namespace robocut::bench {

inline void report_latency(benchmark::State& st, std::vector<std::int64_t>& ns,
                           const std::string& count_name) {
  if (ns.empty()) {
    st.SkipWithError("no latency samples");
    return;
  }
  std::sort(ns.begin(), ns.end());
  auto us_at = [&](double q) {
    return static_cast<double>(
               ns[static_cast<std::size_t>(q * static_cast<double>(ns.size() - 1))]) /
           1000.0;
  };
  st.counters["p50_us"] = us_at(0.5);
  st.counters["p99_us"] = us_at(0.99);
  st.counters["max_us"] = static_cast<double>(ns.back()) / 1000.0;
  st.counters[count_name] = static_cast<double>(ns.size());
}

}  // namespace robocut::bench
