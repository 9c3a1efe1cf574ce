// Net F/T / Axia RDT over UDP: a receive thread (real-time when configured) decodes datagrams,
// accounts sequences, converts counts to N and N m, rejects bad input, applies tare and gravity
// compensation, and publishes to a latest-value slot and a full-rate ring.
#pragma once

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include <Eigen/Core>

#include "robocut/common/clock.hpp"
#include "robocut/ft/conditioner.hpp"
#include "robocut/ft/gravity.hpp"
#include "robocut/ft/sequence.hpp"
#include "robocut/ft/status.hpp"
#include "robocut/ft/wrench_source.hpp"
#include "robocut/rt/latest_slot.hpp"
#include "robocut/rt/rt_thread.hpp"
#include "robocut/rt/spsc_ring.hpp"

namespace robocut::ft {

struct NetFtOptions {
  std::string host = "127.0.0.1";
  int port = 49152;
  double rate_hz = 1000;           ///< the RDT rate the sensor is configured for
  bool buffered = false;           ///< 0x0003 instead of 0x0002
  std::uint32_t sample_count = 0;  ///< 0 = stream until stop
  double counts_per_force = 1e6;
  double counts_per_torque = 1e6;
  DeviceFamily family = DeviceFamily::kNetFt;
  double max_force_n = 10000;  ///< |F| beyond this is impossible: rejected
  double max_torque_nm = 1000;
  int receive_timeout_ms = 100;      ///< a silent period this long counts as stale
  int start_retries = 10;            ///< resend the start request (UDP may lose it)
  std::size_t ring_capacity = 4096;  ///< full-rate samples for contact detection
  bool realtime_thread = false;      ///< receive on a SCHED_FIFO thread
  rt::RtThreadSpec thread{"rc-ft", 85, -1, false, 64 * 1024, rt::RtPolicy::kBestEffort};
  /// The receive thread's time: sample time stamps and the rate estimate's windows. nullptr:
  /// CLOCK_MONOTONIC. Tests pass a common::VirtualClock so the estimate does not depend on how
  /// the host schedules the fake sensor. The silence time-out stays in real time (poll).
  const common::Clock* clock = nullptr;
};

class NetFtUdpSource final : public WrenchSource {
 public:
  explicit NetFtUdpSource(NetFtOptions opt);
  ~NetFtUdpSource() override;

  void start() override;
  void stop() override;
  bool rt_latest(FtSample& out) const noexcept override { return slot_.read(out) > 0; }
  bool rt_next(FtSample& out) noexcept override { return ring_.try_pop(out); }
  /// The measured rate over the last second once streaming, else the configured one.
  [[nodiscard]] double rate_hz() const noexcept override {
    const double r = rate_hz_.load(std::memory_order_relaxed);
    return r > 0 ? r : opt_.rate_hz;
  }
  [[nodiscard]] FtStats stats() const override;
  void tare(int samples) override;
  void restart() override { restart_req_.store(true); }
  /// Ask the device to tare itself (command 0x0042).
  void device_bias();
  /// Gravity compensation with the sensor orientation published by the robot-state thread.
  void set_gravity(const GravityModel& g, const rt::LatestSlot<Rotation>* orientation);
  /// Full-rate samples (overwrite-oldest), for contact detection on the raw stream.
  rt::SpscRing<FtSample>& ring() noexcept { return ring_; }
  /// Local UDP port (after start).
  [[nodiscard]] int local_port() const noexcept { return local_port_; }

 private:
  void run();
  void send_command(std::uint16_t cmd, std::uint32_t count);
  bool rt_send_start() noexcept;  // no exceptions on the receive thread

  NetFtOptions opt_;
  int fd_ = -1;
  int local_port_ = 0;
  std::thread th_;
  std::atomic<bool> running_{false};
  std::atomic<int> rcvbuf_{0};
  rt::LatestSlot<FtSample> slot_;
  rt::SpscRing<FtSample> ring_;
  SequenceTracker seq_;
  std::atomic<bool> restart_req_{false};
  Conditioner cond_;
  const rt::LatestSlot<Rotation>* orientation_ = nullptr;
  // Counters written by the receive thread only.
  std::atomic<std::uint64_t> malformed_{0}, status_faults_{0}, saturated_{0}, stale_{0};
  std::atomic<std::uint64_t> received_{0}, lost_{0}, reordered_{0}, duplicated_{0}, stalled_{0},
      backward_{0}, out_of_window_{0}, resyncs_{0}, start_requests_{0};
  std::atomic<double> rate_hz_{0};
  std::atomic<std::uint64_t> rate_estimates_{0};
};

}  // namespace robocut::ft
