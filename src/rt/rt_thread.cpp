#include "robocut/rt/rt_thread.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstring>
#include <future>
#include <string>

#include "robocut/common/error.hpp"

namespace robocut::rt {
namespace {

void prefault_stack(std::size_t bytes) {
  if (bytes == 0) return;
  // alloca-free: a volatile VLA-sized walk via a fixed chunked recursion would be overkill; a
  // single large local array touched once per page is what cyclictest does.
  constexpr std::size_t kMax = 1024 * 1024;
  if (bytes > kMax) bytes = kMax;
  volatile unsigned char* p = static_cast<volatile unsigned char*>(__builtin_alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += 4096) p[i] = 0;
}

std::string rlimit_hint() {
  rlimit rl{};
  if (getrlimit(RLIMIT_RTPRIO, &rl) == 0) {
    return " (RLIMIT_RTPRIO is " + std::to_string(rl.rlim_cur) +
           "; grant it with LimitRTPRIO= in the systemd unit or an rtprio line in "
           "/etc/security/limits.conf, or run as root)";
  }
  return "";
}

}  // namespace

RtPolicy parse_rt_policy(const std::string& s) {
  if (s == "enforce") return RtPolicy::kEnforce;
  if (s == "best_effort") return RtPolicy::kBestEffort;
  throw UsageError("unknown real-time policy '" + s + "': use \"enforce\" or \"best_effort\"");
}

RtSetupReport configure_current_thread(const RtThreadSpec& spec) {
  RtSetupReport r;
  std::string name = spec.name.substr(0, 15);
  pthread_setname_np(pthread_self(), name.c_str());

  if (spec.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      r.memory_locked = true;
    } else {
      const int e = errno;
      r.warnings += "mlockall failed: " + errno_text(e) +
                    " (raise RLIMIT_MEMLOCK: LimitMEMLOCK=infinity in the unit)\n";
    }
  }
  if (spec.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(spec.cpu), &set);
    const int e = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (e == 0) {
      r.pinned = true;
    } else {
      r.warnings += "pinning '" + name + "' to CPU " + std::to_string(spec.cpu) +
                    " failed: " + errno_text(e) + " (does the CPU exist? see nproc)\n";
    }
  }
  if (spec.priority > 0) {
    sched_param sp{};
    sp.sched_priority = spec.priority;
    const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (e == 0) {
      r.fifo = true;
    } else {
      r.warnings += "SCHED_FIFO priority " + std::to_string(spec.priority) + " for '" + name +
                    "' failed: " + errno_text(e) + (e == EPERM ? rlimit_hint() : std::string()) +
                    "\n";
    }
  }
  prefault_stack(spec.stack_prefault_bytes);
  if (!r.warnings.empty() && spec.policy == RtPolicy::kEnforce) {
    throw RealtimeError("real-time set-up of thread '" + name + "' failed (policy enforce):\n" +
                        r.warnings + "set threads.rt_policy = \"best_effort\" to run without");
  }
  return r;
}

std::thread start_rt_thread(const RtThreadSpec& spec, std::function<void()> body,
                            RtSetupReport* report) {
  std::promise<RtSetupReport> ready;
  auto fut = ready.get_future();
  std::thread th([spec, body = std::move(body), &ready]() mutable {
    RtSetupReport rep;
    try {
      rep = configure_current_thread(spec);
    } catch (...) {
      ready.set_exception(std::current_exception());
      return;
    }
    ready.set_value(rep);
    body();
  });
  try {
    RtSetupReport rep = fut.get();
    if (report != nullptr) *report = rep;
  } catch (...) {
    th.join();
    throw;
  }
  return th;
}

void set_default_thread_stack(std::size_t bytes) {
  pthread_attr_t a;
  int e = pthread_attr_init(&a);
  if (e == 0) e = pthread_attr_setstacksize(&a, bytes);
  if (e == 0) e = pthread_setattr_default_np(&a);
  pthread_attr_destroy(&a);
  if (e != 0) {
    throw RealtimeError("cannot set the threads' stack to " + std::to_string(bytes) +
                        " bytes: " + errno_text(e));
  }
}

std::size_t default_thread_stack() {
  pthread_attr_t a;
  std::size_t bytes = 0;
  if (pthread_getattr_default_np(&a) == 0) {
    pthread_attr_getstacksize(&a, &bytes);
    pthread_attr_destroy(&a);
  }
  return bytes;
}

}  // namespace robocut::rt
