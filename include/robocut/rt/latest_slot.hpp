// Latest-value slot: one writer publishes, any number of readers take the newest value.
//
// Two seqlocked buffers and a publication counter. The writer fills the buffer that is not the
// current one and then publishes it, so a reader always has a complete copy to take: a writer
// preempted half-way through a write (an interrupt, a higher-priority thread, a descheduled vCPU)
// does not block readers the way a single-buffer seqlock does. A reader retries only when the
// writer laps it (two whole writes during one copy), at most `max_tries` times, so an RT reader is
// bounded; the writer is wait-free.
//
// Payloads are copied through atomic words (well defined in C++). No standalone fences (TSan
// cannot check them): payload stores are release and payload loads acquire, which orders
// "sequence odd" before every payload word and every payload word before the re-check (free on
// x86, where these are plain moves).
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
    write_observed(v, [] {});
  }

  /// write() that calls `mid()` while the buffer is half written (tests: a preempted writer).
  template <typename F>
  void write_observed(const T& v, F&& mid) noexcept {
    // Write m goes to buffer m % 2; its sequence is 2m - 1 while in progress, 2m when complete.
    const std::uint64_t m = count_.load(std::memory_order_relaxed) + 1;
    Buffer& b = buf_[m & 1U];
    b.seq.store(2 * m - 1, std::memory_order_relaxed);
    // Release on each word: a reader that sees any new word also sees the odd sequence.
    b.data.store(v, std::memory_order_release);
    mid();
    b.seq.store(2 * m, std::memory_order_release);
    count_.store(m, std::memory_order_release);
  }

  /// Copy the newest value into `out`. Returns the version read (number of writes so far, 0 if
  /// nothing was ever written: `out` is then untouched), or -1 if no consistent copy was had in
  /// `max_tries` attempts (the writer lapped the reader every time).
  std::int64_t read(T& out, int max_tries = 64) const noexcept {
    for (int i = 0; i < max_tries; ++i) {
      const std::uint64_t n = count_.load(std::memory_order_acquire);
      if (n == 0) return 0;
      const Buffer& b = buf_[n & 1U];
      // Anything but "write n, complete" means the writer lapped this reader: take the new count.
      if (b.seq.load(std::memory_order_acquire) != 2 * n) continue;
      T tmp;
      b.data.load(tmp, std::memory_order_acquire);  // keeps the re-check after the copy
      if (b.seq.load(std::memory_order_relaxed) == 2 * n) {
        out = tmp;
        return static_cast<std::int64_t>(n);
      }
    }
    return -1;
  }

  /// Number of completed writes.
  [[nodiscard]] std::uint64_t version() const noexcept {
    return count_.load(std::memory_order_acquire);
  }

 private:
  struct Buffer {
    std::atomic<std::uint64_t> seq{0};
    AtomicStorage<T> data{};
  };
  std::atomic<std::uint64_t> count_{0};
  Buffer buf_[2];
};

}  // namespace robocut::rt
