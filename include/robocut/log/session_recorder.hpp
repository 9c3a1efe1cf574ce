// Session recorder: the control thread pushes LogRecords into an SPSC ring (RT-safe, never
// blocks); a low-priority thread drains the ring into a SessionLogWriter and flushes at least
// once a second, so a crash or kill loses at most the last second.
//
// Thread contract: rt_push() from one (the control) thread; start/stop/stats from another.
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "robocut/common/clock.hpp"
#include "robocut/log/session_log.hpp"
#include "robocut/rt/spsc_ring.hpp"

namespace robocut::log {

struct RecorderStats {
  std::uint64_t rows_written = 0;
  std::uint64_t rows_dropped = 0;  ///< ring full: the writer fell behind
  std::uint64_t flushes = 0;
  std::uint64_t bytes = 0;
  bool failed = false;  ///< a write failed (disk full, ...); see error()
};

class SessionRecorder {
 public:
  /// `capacity` records of buffering between the control thread and the disk.
  explicit SessionRecorder(std::size_t capacity = 8192,
                           common::TimeNs flush_period_ns = common::kNsPerS,
                           common::TimeNs poll_period_ns = 20 * common::kNsPerMs);
  ~SessionRecorder();
  SessionRecorder(const SessionRecorder&) = delete;
  SessionRecorder& operator=(const SessionRecorder&) = delete;

  /// Open `path` and start the drain thread. Throws IoError if the file cannot be created, or
  /// UsageError if already recording.
  /// `raw`: the file also carries the raw sensor-frame wrench (sensor.log_raw).
  void start(const std::string& path, const Metadata& meta, bool raw = false);
  /// Drain what is queued, flush, close and join. Returns the final statistics.
  RecorderStats stop();
  [[nodiscard]] bool recording() const { return running_.load(std::memory_order_acquire); }

  /// RT side: queue one row; false if the ring is full (counted) or not recording.
  bool rt_push(const LogRecord& r) noexcept {
    if (!running_.load(std::memory_order_acquire)) return false;
    return ring_.try_push(r);
  }

  [[nodiscard]] RecorderStats stats() const;
  /// The error that made the recorder fail, empty if none. Call after stop().
  [[nodiscard]] std::string error() const { return error_; }

 private:
  void run();
  rt::SpscRing<LogRecord> ring_;
  common::TimeNs flush_period_ns_;
  common::TimeNs poll_period_ns_;
  std::unique_ptr<SessionLogWriter> writer_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> rows_{0};
  std::atomic<std::uint64_t> flushes_{0};
  std::atomic<std::uint64_t> bytes_{0};
  std::atomic<bool> failed_{false};
  std::uint64_t dropped_at_start_ = 0;
  std::string error_;
};

}  // namespace robocut::log
