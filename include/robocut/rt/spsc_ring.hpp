// Single-producer single-consumer ring of trivially copyable records.
//
// Why our own rather than boost::lockfree::spsc_queue: we need a per-ring policy on full that can
// overwrite the oldest record (the full-rate sensor stream wants the newest samples), a drop
// counter, and a capacity chosen at run time but allocated once at construction. Boost's queue has
// neither overwrite nor counters.
//
// Thread contract: exactly one thread calls try_push(), exactly one (other) thread calls
// try_pop(); counters may be read from any thread. Neither side blocks or allocates.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>

#include "robocut/rt/atomic_copy.hpp"
#include "robocut/rt/counter.hpp"

namespace robocut::rt {

enum class OnFull : std::uint8_t {
  kRejectNew,       ///< try_push() returns false, the record is counted in dropped()
  kOverwriteOldest  ///< the oldest unread record is discarded and counted in overwritten()
};

inline constexpr std::size_t kCacheLine = 64;

template <typename T>
class SpscRing {
 public:
  /// Allocates `capacity` (>= 1) slots once; nothing allocates after this.
  explicit SpscRing(std::size_t capacity, OnFull policy = OnFull::kRejectNew)
      : capacity_(capacity < 1 ? 1 : capacity),
        slots_(pow2_above(capacity_)),
        mask_(slots_ - 1),
        policy_(policy),
        storage_(new AtomicStorage<T>[slots_]) {}

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  /// Producer side. Returns false only under kRejectNew when full. (Counters are the producer's:
  /// rt::bump, no locked read-modify-write.)
  bool try_push(const T& v) noexcept {
    const std::uint64_t t = tail_.load(std::memory_order_relaxed);
    // The head only moves forward: a stale copy can only make the ring look fuller than it is,
    // so reload it only then (saves a shared cache line per push).
    std::uint64_t h = head_cache_;
    if (t - h >= capacity_) {
      h = head_cache_ = head_.load(std::memory_order_acquire);
    }
    if (t - h >= capacity_) {
      if (policy_ == OnFull::kRejectNew) {
        bump(dropped_);
        return false;
      }
      // Take the oldest record away from the consumer. If the CAS fails the consumer just
      // popped it, so there is room either way.
      if (head_.compare_exchange_strong(h, h + 1, std::memory_order_acq_rel)) {
        bump(overwritten_);
      }
    }
    // With more slots than capacity the slot written here is never the one at head.
    storage_[t & mask_].store(v);
    tail_.store(t + 1, std::memory_order_release);
    bump(pushed_);
    return true;
  }

  /// Consumer side. Returns false when empty.
  bool try_pop(T& out) noexcept {
    if (policy_ == OnFull::kRejectNew) {
      // Only the consumer moves the head: no CAS needed.
      const std::uint64_t h = head_.load(std::memory_order_relaxed);
      if (h == tail_cache_) {
        tail_cache_ = tail_.load(std::memory_order_acquire);
        if (h == tail_cache_) return false;
      }
      storage_[h & mask_].load(out);
      head_.store(h + 1, std::memory_order_release);
      return true;
    }
    std::uint64_t h = head_.load(std::memory_order_acquire);
    for (;;) {
      const std::uint64_t t = tail_.load(std::memory_order_acquire);
      if (h == t) return false;
      storage_[h & mask_].load(out);
      // Claim it; a failure means the producer overwrote this record meanwhile: the copy may be
      // torn, so drop it and read the new oldest.
      if (head_.compare_exchange_strong(h, h + 1, std::memory_order_acq_rel)) return true;
    }
  }

  [[nodiscard]] std::size_t capacity() const noexcept { return capacity_; }
  /// Records waiting; exact when called from either side while the other is idle.
  [[nodiscard]] std::size_t size() const noexcept {
    return static_cast<std::size_t>(tail_.load(std::memory_order_acquire) -
                                    head_.load(std::memory_order_acquire));
  }
  [[nodiscard]] bool empty() const noexcept { return size() == 0; }
  [[nodiscard]] std::uint64_t pushed() const noexcept {
    return pushed_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t dropped() const noexcept {
    return dropped_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::uint64_t overwritten() const noexcept {
    return overwritten_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] OnFull policy() const noexcept { return policy_; }

 private:
  /// Smallest power of two strictly greater than n (slots index by mask, not modulo).
  static std::size_t pow2_above(std::size_t n) noexcept {
    std::size_t p = 1;
    while (p <= n) p <<= 1;
    return p;
  }
  const std::size_t capacity_;
  const std::size_t slots_;
  const std::size_t mask_;
  const OnFull policy_;
  std::unique_ptr<AtomicStorage<T>[]> storage_;
  alignas(kCacheLine) std::atomic<std::uint64_t> head_{0};  // next record to read
  std::uint64_t tail_cache_ = 0;                            // consumer's copy of tail_
  alignas(kCacheLine) std::atomic<std::uint64_t> tail_{0};  // next slot to write
  std::uint64_t head_cache_ = 0;                            // producer's copy of head_
  alignas(kCacheLine) std::atomic<std::uint64_t> pushed_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> overwritten_{0};
};

}  // namespace robocut::rt
