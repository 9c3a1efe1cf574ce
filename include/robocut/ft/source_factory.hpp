// Build the configured F/T source: [sensor] transport = "netft_udp" or "can".
#pragma once

#include <memory>

#include "robocut/common/config.hpp"
#include "robocut/ft/can.hpp"
#include "robocut/ft/conditioner.hpp"
#include "robocut/ft/gravity.hpp"
#include "robocut/ft/wrench_source.hpp"
#include "robocut/rt/latest_slot.hpp"
#include "robocut/rt/rt_thread.hpp"
#include "robocut/rt/spsc_ring.hpp"

#include <atomic>
#include <optional>
#include <thread>

namespace robocut::ft {

/// ATI Net CAN OEM board as a WrenchSource: a polling thread (real-time when `thread` is given,
/// set up by rt::start_rt_thread) reads the gauges at `rate_hz`, conditions them like every
/// source (ft::Conditioner: checks, gravity at the published orientation, host-side tare over
/// the requested number of samples) and reports the bus state (bus-off is a fault of its own).
class CanWrenchSource final : public WrenchSource {
 public:
  /// Takes ownership of the transport.
  CanWrenchSource(std::unique_ptr<CanTransport> t, int base, double rate_hz, int timeout_ms,
                  const rt::RtThreadSpec* thread = nullptr);
  ~CanWrenchSource() override;
  void start() override;
  void stop() override;
  bool rt_latest(FtSample& out) const noexcept override { return slot_.read(out) > 0; }
  bool rt_next(FtSample& out) noexcept override { return ring_.try_pop(out); }
  /// Measured once known (the poll rate the board really answers at), else the configured one.
  [[nodiscard]] double rate_hz() const noexcept override {
    const double r = measured_hz_.load(std::memory_order_relaxed);
    return r > 0 ? r : rate_hz_;
  }
  [[nodiscard]] bool rt_bus_off() const noexcept override {
    return bus_off_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] FtStats stats() const override;
  void tare(int samples) override;
  /// Gravity compensation with the sensor orientation the control loop publishes.
  void set_gravity(const GravityModel& g, const rt::LatestSlot<Rotation>* orientation);

 private:
  void run();
  std::unique_ptr<CanTransport> t_;
  AtiCanOemSensor sensor_;
  double rate_hz_;
  std::optional<rt::RtThreadSpec> thread_spec_;
  std::thread th_;
  std::atomic<bool> running_{false};
  Conditioner cond_;
  const rt::LatestSlot<Rotation>* orientation_ = nullptr;
  rt::LatestSlot<FtSample> slot_;
  rt::SpscRing<FtSample> ring_{4096, rt::OnFull::kOverwriteOldest};
  std::atomic<std::uint64_t> received_{0}, status_faults_{0}, timeouts_{0};
  std::atomic<std::uint64_t> bus_errors_{0}, restarts_{0}, stale_frames_{0}, bad_{0};
  std::atomic<bool> bus_off_{false};
  std::atomic<double> measured_hz_{0};
  std::atomic<std::uint64_t> rate_estimates_{0};
};

/// The source named by the configuration. With `thread`, a Net F/T source receives on a
/// real-time thread set up by that spec. A configured gravity model compensates at the sensor
/// orientation read from `orientation` for every sample (sensor-to-base; the daemon's control
/// loop publishes it from the robot state), or at identity without one. Throws IoError /
/// UsageError with what to fix.
std::unique_ptr<WrenchSource> make_wrench_source(
    const common::SensorConfig& cfg, const rt::RtThreadSpec* thread = nullptr,
    const rt::LatestSlot<Rotation>* orientation = nullptr);

}  // namespace robocut::ft
