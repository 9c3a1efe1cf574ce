// A recorded F/T file as the daemon's sensor ([sensor] transport = "file"): a player thread
// sends the recorded samples at their recorded times (irregular stamps and gaps as recorded),
// stamps them with the host clock when it sends them, as a sensor's reader thread stamps what
// it receives, and conditions them like every source (ft::Conditioner: checks, gravity at the
// published orientation, host-side tare). At the end of the file it stops (the daemon sees the
// sensor go stale, as it would a sensor that stops sending) or starts again (loop: sequence
// numbers keep counting up, the first sample follows the last after the file's median interval).
//
// Thread contract: start()/stop()/tare()/stats() from the owning (non-RT) thread; rt_latest()
// and rt_next() from the control thread (allocation-free); the player thread is its own.
#pragma once

#include <atomic>
#include <optional>
#include <thread>

#include "robocut/ft/conditioner.hpp"
#include "robocut/ft/file_source.hpp"
#include "robocut/rt/latest_slot.hpp"
#include "robocut/rt/rt_thread.hpp"
#include "robocut/rt/spsc_ring.hpp"

namespace robocut::ft {

/// What a recorded file holds, as timing: for reports and the player.
struct RecordingTiming {
  std::size_t samples = 0;
  double span_s = 0;   ///< first to last stamp
  double rate_hz = 0;  ///< (samples - 1) / span
  double median_dt_s = 0;
  double max_dt_s = 0;
  std::uint64_t gaps = 0;  ///< intervals longer than 3 x the median
  static RecordingTiming of(const RecordedWrenches& r);
};

class FilePlayerSource final : public WrenchSource {
 public:
  /// Refuses (FormatError) a recording with fewer than 2 usable samples or no time span.
  FilePlayerSource(RecordedWrenches data, bool loop, const rt::RtThreadSpec* thread = nullptr);
  ~FilePlayerSource() override;
  FilePlayerSource(const FilePlayerSource&) = delete;
  FilePlayerSource& operator=(const FilePlayerSource&) = delete;
  void start() override;
  void stop() override;
  bool rt_latest(FtSample& out) const noexcept override { return slot_.read(out) > 0; }
  bool rt_next(FtSample& out) noexcept override { return ring_.try_pop(out); }
  /// Measured once known, else the file's nominal rate.
  [[nodiscard]] double rate_hz() const noexcept override {
    const double r = measured_hz_.load(std::memory_order_relaxed);
    return r > 0 ? r : timing_.rate_hz;
  }
  [[nodiscard]] FtStats stats() const override;
  void tare(int samples) override { cond_.request_tare(samples); }
  void set_gravity(const GravityModel& g, const rt::LatestSlot<Rotation>* orientation);
  [[nodiscard]] const RecordingTiming& timing() const noexcept { return timing_; }
  /// The whole file was sent (never, with loop).
  [[nodiscard]] bool finished() const noexcept { return finished_.load(); }
  /// Times the file started again (loop).
  [[nodiscard]] std::uint64_t laps() const noexcept { return laps_.load(); }

 private:
  void run();
  RecordedWrenches d_;
  RecordingTiming timing_;
  bool loop_;
  std::optional<rt::RtThreadSpec> thread_spec_;
  std::thread th_;
  std::atomic<bool> running_{false}, finished_{false};
  Conditioner cond_;
  const rt::LatestSlot<Rotation>* orientation_ = nullptr;
  rt::LatestSlot<FtSample> slot_;
  rt::SpscRing<FtSample> ring_{4096, rt::OnFull::kOverwriteOldest};
  std::atomic<std::uint64_t> sent_{0}, laps_{0}, rate_estimates_{0}, gaps_{0};
  std::atomic<double> measured_hz_{0};
};

}  // namespace robocut::ft
