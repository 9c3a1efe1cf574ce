#include "robocut/log/session_recorder.hpp"

#include "robocut/common/error.hpp"
#include "robocut/rt/periodic_timer.hpp"

namespace robocut::log {

SessionRecorder::SessionRecorder(std::size_t capacity, common::TimeNs flush_period_ns,
                                 common::TimeNs poll_period_ns)
    : ring_(capacity, rt::OnFull::kRejectNew),
      flush_period_ns_(flush_period_ns),
      poll_period_ns_(poll_period_ns) {}

SessionRecorder::~SessionRecorder() {
  if (thread_.joinable()) stop();
}

void SessionRecorder::start(const std::string& path, const Metadata& meta, bool raw) {
  if (running_.load()) throw UsageError("already recording to '" + writer_->path() + "'");
  // Drain rows pushed by nobody (there are none while not running, but be exact).
  LogRecord tmp;
  while (ring_.try_pop(tmp)) {
  }
  writer_ = std::make_unique<SessionLogWriter>(path, meta, raw);
  rows_ = 0;
  flushes_ = 0;
  bytes_ = writer_->bytes();
  failed_ = false;
  error_.clear();
  dropped_at_start_ = ring_.dropped();
  stop_.store(false);
  running_.store(true, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
}

void SessionRecorder::run() {
  pthread_setname_np(pthread_self(), "rc-logger");
  common::MonotonicClock clock;
  rt::PeriodicTimer timer(clock, poll_period_ns_);
  timer.start();
  common::TimeNs last_flush = clock.now_ns();
  LogRecord r;
  for (;;) {
    const bool stopping = stop_.load(std::memory_order_acquire);
    try {
      while (ring_.try_pop(r)) {
        writer_->write(r);
        rows_.fetch_add(1, std::memory_order_relaxed);
      }
      const common::TimeNs now = clock.now_ns();
      if (stopping || now - last_flush >= flush_period_ns_) {
        writer_->flush();
        flushes_.fetch_add(1, std::memory_order_relaxed);
        last_flush = now;
      }
      bytes_.store(writer_->bytes(), std::memory_order_relaxed);
    } catch (const std::exception& e) {
      error_ = e.what();
      failed_.store(true);
      running_.store(false, std::memory_order_release);
      return;
    }
    if (stopping) return;
    timer.rt_wait_next();
  }
}

RecorderStats SessionRecorder::stop() {
  if (!thread_.joinable()) return stats();
  // Stop accepting first, then let the drain thread empty the ring one last time.
  running_.store(false, std::memory_order_release);
  stop_.store(true, std::memory_order_release);
  thread_.join();
  if (writer_) {
    try {
      // A push that raced with the stop flag may have landed after the thread's last drain.
      LogRecord r;
      while (!failed_ && ring_.try_pop(r)) {
        writer_->write(r);
        rows_.fetch_add(1, std::memory_order_relaxed);
      }
      writer_->close();
    } catch (const std::exception& e) {
      if (error_.empty()) error_ = e.what();
      failed_ = true;
    }
  }
  return stats();
}

RecorderStats SessionRecorder::stats() const {
  RecorderStats s;
  s.rows_written = rows_.load();
  s.rows_dropped = ring_.dropped() - dropped_at_start_;
  s.flushes = flushes_.load();
  s.bytes = bytes_.load();
  s.failed = failed_.load();
  return s;
}

}  // namespace robocut::log
