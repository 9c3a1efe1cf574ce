// robocut-jitter: a cyclictest-like measurement of the periodic timer used by the control loop.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "exit_codes.hpp"
#include "robocut/common/clock.hpp"
#include "robocut/common/error.hpp"
#include "robocut/rt/cpu_latency.hpp"
#include "robocut/rt/periodic_timer.hpp"
#include "robocut/rt/rt_thread.hpp"

using robocut::common::kNsPerS;

int main(int argc, char** argv) {
  CLI::App app{"robocut-jitter: wake-up latency of the periodic timer on a SCHED_FIFO thread"};
  double rate_hz = 100;
  double seconds = 10;
  int priority = 80;
  int cpu = -1;
  int busy_cpu = -2;
  int dma_latency_us = 0;
  bool json = false;
  app.add_option("--rate", rate_hz, "Timer rate [Hz]")->check(CLI::Range(1.0, 10000.0));
  app.add_option("--seconds", seconds, "Duration [s]")->check(CLI::Range(0.1, 86400.0));
  app.add_option("--priority", priority, "SCHED_FIFO priority (0 = SCHED_OTHER)")
      ->check(CLI::Range(0, 99));
  app.add_option("--cpu", cpu, "Pin the timer thread to this CPU (-1 = no pinning)");
  app.add_option("--busy-cpu", busy_cpu,
                 "Run a CPU-bound SCHED_OTHER load pinned to this CPU (-1 = unpinned)");
  app.add_option("--dma-latency", dma_latency_us,
                 "Hold /dev/cpu_dma_latency at this many us while measuring, as robocutd "
                 "(threads.cpu_dma_latency_us) and cyclictest do (-1 = do not hold)")
      ->check(CLI::Range(-1, 1000000));
  app.add_flag("--json", json, "Print the result as one JSON object");
  app.footer(std::string(robocut::apps::kExitCodesHelp) +
             " (1 here: the real-time thread could not be started.)\nCompare with cyclictest: "
             "tools/bench-jitter.sh runs both interleaved.");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return robocut::apps::parse_exit(app, e);
  }

  std::unique_ptr<robocut::rt::CpuLatencyHold> hold;
  if (dma_latency_us >= 0) {
    hold = std::make_unique<robocut::rt::CpuLatencyHold>(dma_latency_us);
    if (!hold->held())
      std::cerr << "robocut-jitter: warning: /dev/cpu_dma_latency not held: " << hold->error()
                << '\n';
  }
  const bool held = hold && hold->held();

  std::atomic<bool> stop{false};
  std::thread busy;
  if (busy_cpu >= -1) {
    busy = std::thread([&] {
      if (busy_cpu >= 0) {
        cpu_set_t set;
        CPU_ZERO(&set);
        CPU_SET(static_cast<unsigned>(busy_cpu), &set);
        pthread_setaffinity_np(pthread_self(), sizeof set, &set);
      }
      volatile double x = 1.0;
      while (!stop.load(std::memory_order_relaxed)) x = x * 1.0000001 + 1e-9;
    });
  }

  robocut::rt::RtThreadSpec spec;
  spec.name = "rc-jitter";
  spec.priority = priority;
  spec.cpu = cpu;
  spec.policy = robocut::rt::RtPolicy::kBestEffort;
  robocut::rt::TimerStats stats;
  const auto period = static_cast<robocut::common::TimeNs>(1e9 / rate_hz);
  const auto ticks = static_cast<std::uint64_t>(seconds * rate_hz);
  robocut::rt::RtSetupReport report;
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  try {
    auto th = robocut::rt::start_rt_thread(
        spec,
        [&] {
          robocut::common::MonotonicClock clock;
          robocut::rt::PeriodicTimer timer(clock, period);
          timer.start();
          const auto every = static_cast<std::uint64_t>(rate_hz);
          for (std::uint64_t i = 0; i < ticks; ++i) {
            auto info = timer.rt_wait_next();
            if (!json && every > 0 && info.tick % every == 0 && info.tick > 0 &&
                (tty || (info.tick / every) % 10 == 0)) {
              // Progress every second (every 10 s, a line each, when stderr is not a
              // terminal), off the measured path (after the wake-up was stamped).
              std::fprintf(stderr, tty ? "\r%llu/%llu s" : "%llu/%llu s\n",
                           static_cast<unsigned long long>(info.tick / every),
                           static_cast<unsigned long long>(ticks / every));
            }
          }
          stats = timer.stats();
        },
        &report);
    th.join();
  } catch (const std::exception& e) {
    stop = true;
    if (busy.joinable()) busy.join();
    return robocut::apps::report_error("robocut-jitter", e);
  }
  stop = true;
  if (busy.joinable()) busy.join();
  if (!json && tty) std::fprintf(stderr, "\n");
  if (!report.warnings.empty()) std::cerr << "robocut-jitter: warning: " << report.warnings;

  const auto& h = stats.latency;
  auto us = [](std::int64_t ns) { return static_cast<double>(ns) / 1000.0; };
  if (json) {
    nlohmann::json j{
        {"rate_hz", rate_hz},
        {"seconds", seconds},
        {"priority", priority},
        {"fifo", report.fifo},
        {"cpu", cpu},
        {"busy_cpu", busy_cpu},
        {"cpu_dma_latency_us", held ? nlohmann::json(dma_latency_us) : nlohmann::json(nullptr)},
        {"ticks", stats.ticks},
        {"overruns", stats.overruns},
        {"missed", stats.missed},
        {"min_us", us(h.min_ns())},
        {"mean_us", h.mean_ns() / 1000.0},
        {"p50_us", us(h.percentile_ns(0.5))},
        {"p99_us", us(h.percentile_ns(0.99))},
        {"p999_us", us(h.percentile_ns(0.999))},
        {"max_us", us(h.max_ns())}};
    std::cout << j.dump() << '\n';
  } else {
    std::printf("rate %.0f Hz, %llu wake-ups, SCHED_FIFO %s, busy load %s, cpu_dma_latency %s\n",
                rate_hz, static_cast<unsigned long long>(stats.ticks), report.fifo ? "yes" : "no",
                busy_cpu >= -1 ? "on" : "off",
                held ? (std::to_string(dma_latency_us) + " us held").c_str() : "not held");
    std::printf("latency [us]: min %.1f  p50 %.1f  p99 %.1f  p99.9 %.1f  max %.1f\n",
                us(h.min_ns()), us(h.percentile_ns(0.5)), us(h.percentile_ns(0.99)),
                us(h.percentile_ns(0.999)), us(h.max_ns()));
    std::printf("overruns %llu (periods missed %llu)\n",
                static_cast<unsigned long long>(stats.overruns),
                static_cast<unsigned long long>(stats.missed));
  }
  (void)kNsPerS;
  return 0;
}
