// Copy a trivially copyable object into or out of an array of relaxed atomic words. This is what
// makes the racy payload copies in SpscRing (overwrite mode) and LatestSlot well defined under the
// C++ memory model (Boehm, "Can seqlocks get along with programming language memory models?").
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace robocut::rt {

template <typename T>
constexpr std::size_t kWordsFor = (sizeof(T) + sizeof(std::uint64_t) - 1) / sizeof(std::uint64_t);

template <typename T>
struct AtomicStorage {
  static_assert(std::is_trivially_copyable_v<T>, "payload must be trivially copyable");
  std::atomic<std::uint64_t> words[kWordsFor<T>];

  void store(const T& v, std::memory_order order = std::memory_order_relaxed) noexcept {
    std::uint64_t buf[kWordsFor<T>] = {};
    std::memcpy(buf, &v, sizeof(T));
    for (std::size_t i = 0; i < kWordsFor<T>; ++i) words[i].store(buf[i], order);
  }
  void load(T& out, std::memory_order order = std::memory_order_relaxed) const noexcept {
    std::uint64_t buf[kWordsFor<T>];
    for (std::size_t i = 0; i < kWordsFor<T>; ++i) buf[i] = words[i].load(order);
    std::memcpy(&out, buf, sizeof(T));
  }
};

}  // namespace robocut::rt
