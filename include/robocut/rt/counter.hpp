// Statistics counters written by one thread and read by others: a relaxed load and store, no
// locked read-modify-write (the writer is the only one that changes it). RT-safe.
#pragma once

#include <atomic>
#include <cstdint>

namespace robocut::rt {

inline void bump(std::atomic<std::uint64_t>& c, std::uint64_t by = 1) noexcept {
  c.store(c.load(std::memory_order_relaxed) + by, std::memory_order_relaxed);
}

}  // namespace robocut::rt
