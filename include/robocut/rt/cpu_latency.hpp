// Holding the CPUs out of deep idle states while the real-time threads run: the kernel's PM QoS
// interface (/dev/cpu_dma_latency) keeps the requested wake-up latency bound for as long as the
// file stays open, as cyclictest does by default. An idle core woken from a deep C-state is late
// by up to milliseconds (docs/performance.md); a value of 0 asks for the shallowest state.
//
// Thread contract: construct and destroy on the thread that starts and stops the RT threads.
#pragma once

#include <cstdint>
#include <string>

namespace robocut::rt {

inline constexpr const char* kCpuDmaLatencyPath = "/dev/cpu_dma_latency";

class CpuLatencyHold {
 public:
  /// Ask for at most `us` microseconds of wake-up latency until destroyed. Never throws: held()
  /// is false and error() says why (the file, what the system said) when it could not.
  explicit CpuLatencyHold(std::int32_t us, const std::string& path = kCpuDmaLatencyPath);
  ~CpuLatencyHold();
  CpuLatencyHold(const CpuLatencyHold&) = delete;
  CpuLatencyHold& operator=(const CpuLatencyHold&) = delete;

  [[nodiscard]] bool held() const noexcept { return fd_ >= 0; }
  [[nodiscard]] std::int32_t value_us() const noexcept { return us_; }
  [[nodiscard]] const std::string& error() const noexcept { return error_; }

 private:
  int fd_ = -1;
  std::int32_t us_;
  std::string error_;
};

}  // namespace robocut::rt
