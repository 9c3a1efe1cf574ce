// Real-time thread set-up: SCHED_FIFO priority, CPU affinity, mlockall, stack prefault, name.
#pragma once

#include <functional>
#include <string>
#include <thread>

namespace robocut::rt {

enum class RtPolicy {
  kEnforce,     ///< failing to get real time is an error (RealtimeError)
  kBestEffort,  ///< failing to get real time is reported once and the thread runs anyway
};

/// Parse "enforce" / "best_effort"; throws UsageError otherwise.
RtPolicy parse_rt_policy(const std::string& s);

struct RtThreadSpec {
  std::string name = "rt";                        ///< at most 15 characters (pthread limit)
  int priority = 80;                              ///< SCHED_FIFO 1..99; 0 = stay SCHED_OTHER
  int cpu = -1;                                   ///< pin to this CPU, -1 = no pinning
  bool lock_memory = true;                        ///< mlockall(MCL_CURRENT | MCL_FUTURE)
  std::size_t stack_prefault_bytes = 256 * 1024;  ///< touch this much stack up front
  RtPolicy policy = RtPolicy::kBestEffort;
};

/// What could and could not be had. `warnings` is empty when everything succeeded.
struct RtSetupReport {
  bool fifo = false;
  bool pinned = false;
  bool memory_locked = false;
  std::string warnings;  ///< one line per failure, with errno explained and what to do
};

/// Apply `spec` to the calling thread. Under kEnforce any failure throws RealtimeError with the
/// report's text; under kBestEffort the report is returned for the caller to log once.
RtSetupReport configure_current_thread(const RtThreadSpec& spec);

/// Start a thread, apply `spec` inside it, then run `body`. Returns once set-up is done; throws
/// RealtimeError (and joins the thread, which never runs `body`) if set-up failed under kEnforce.
/// `report` receives the set-up report.
std::thread start_rt_thread(const RtThreadSpec& spec, std::function<void()> body,
                            RtSetupReport* report = nullptr);

/// The stack of every thread this process starts from now on (std::thread included), instead
/// of glibc's default of RLIMIT_STACK (8 MiB here). Under mlockall(MCL_FUTURE) each thread's
/// whole stack is locked, so the default costs 8 MiB of RAM per thread. robocutd uses 2 MiB,
/// eight times the prefault of the real-time threads (RtThreadSpec::stack_prefault_bytes), and
/// keeps glibc's default in sanitizer builds (a ThreadSanitizer robocutd overflowed 1 MiB).
/// Call before the first thread starts; throws RealtimeError naming errno when glibc refuses.
inline constexpr std::size_t kDaemonThreadStackBytes = 2 * 1024 * 1024;
void set_default_thread_stack(std::size_t bytes);
/// The stack size new threads get now (for tests and the memory report).
std::size_t default_thread_stack();

}  // namespace robocut::rt
