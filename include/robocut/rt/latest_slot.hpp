// Latest-value slot: one writer publishes, any number of readers take the newest value.
// A seqlock whose payload is copied through atomic words (well defined in C++). No standalone
// fences (TSan cannot check them): payload stores are release and payload loads acquire, which
// orders "sequence odd" before every payload word and every payload word before the re-check
// (free on x86, where these are plain moves). The writer is wait-free; a reader retries while a
// write is in progress, at most `max_tries` times, so an RT reader is bounded too.
//
// Thread contract: one writer thread calls write(); any thread may call read()/version().
#pragma once

#include <atomic>
#include <cstdint>

#include "robocut/rt/atomic_copy.hpp"

namespace robocut::rt {

template <typename T>
class LatestSlot {
 public:
  /// Publish `v`. Wait-free, never allocates.
  void write(const T& v) noexcept {
    const std::uint64_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);  // odd: write in progress
    // Release on each word: a reader that sees any new word also sees the odd sequence.
    data_.store(v, std::memory_order_release);
    seq_.store(s + 2, std::memory_order_release);
  }

  /// Copy the newest value into `out`. Returns the version read (number of writes so far, 0 if
  /// nothing was ever written: `out` is then untouched), or -1 if no consistent copy was had in
  /// `max_tries` attempts (the writer kept writing).
  std::int64_t read(T& out, int max_tries = 64) const noexcept {
    for (int i = 0; i < max_tries; ++i) {
      const std::uint64_t s1 = seq_.load(std::memory_order_acquire);
      if (s1 == 0) return 0;
      if ((s1 & 1U) != 0U) continue;
      T tmp;
      data_.load(tmp, std::memory_order_acquire);  // keeps the re-check after the copy
      const std::uint64_t s2 = seq_.load(std::memory_order_relaxed);
      if (s1 == s2) {
        out = tmp;
        return static_cast<std::int64_t>(s1 / 2);
      }
    }
    return -1;
  }

  /// Number of completed writes.
  [[nodiscard]] std::uint64_t version() const noexcept {
    return seq_.load(std::memory_order_acquire) / 2;
  }

 private:
  std::atomic<std::uint64_t> seq_{0};
  AtomicStorage<T> data_{};
};

}  // namespace robocut::rt
