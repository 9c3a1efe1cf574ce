// One interface for every F/T source (Net F/T UDP, ATI CAN, recorded files, future sensors such
// as the Nordbo NRS-6050): start, stop, the latest compensated sample into a caller-owned struct,
// statistics. A new sensor is one class and one configuration section.
#pragma once

#include <cstdint>

#include "robocut/common/clock.hpp"
#include "robocut/common/types.hpp"

#include <Eigen/Core>

namespace robocut::ft {

/// One compensated sample, sensor frame, SI units. Plain arrays (trivially copyable: it crosses
/// threads through rings and slots); Eigen views through the accessors.
struct FtSample {
  common::TimeNs t_ns = 0;     ///< host receive time (monotonic), or the recorded stamp
  std::uint32_t sequence = 0;  ///< transport sequence (rdt_sequence, CAN sample number)
  std::uint32_t status = 0;    ///< device status word
  double comp[6] = {};         ///< Fx Fy Fz [N] Tx Ty Tz [N m] after tare and gravity
  double raw[6] = {};          ///< as converted from counts, before tare and compensation

  [[nodiscard]] common::Wrench wrench() const noexcept { return from(comp); }
  [[nodiscard]] common::Wrench raw_wrench() const noexcept { return from(raw); }
  void set_wrench(const common::Wrench& w) noexcept { to(w, comp); }
  void set_raw(const common::Wrench& w) noexcept { to(w, raw); }

 private:
  static common::Wrench from(const double* v) noexcept {
    return {common::Vec3(v[0], v[1], v[2]), common::Vec3(v[3], v[4], v[5])};
  }
  static void to(const common::Wrench& w, double* v) noexcept {
    for (int i = 0; i < 3; ++i) {
      v[i] = w.force_n[i];
      v[i + 3] = w.torque_nm[i];
    }
  }
};

/// A rotation as a plain row-major array, for the orientation slot (robot state -> sensor).
struct Rotation {
  double m[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  [[nodiscard]] Eigen::Matrix3d matrix() const noexcept {
    Eigen::Matrix3d r;
    r << m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8];
    return r;
  }
  static Rotation of(const Eigen::Matrix3d& r) noexcept {
    Rotation o;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) o.m[3 * i + j] = r(i, j);
    return o;
  }
};

struct FtStats {
  std::uint64_t received = 0;        ///< samples accepted
  std::uint64_t lost = 0;            ///< transport gaps (UDP loss)
  std::uint64_t reordered = 0;       ///< arrived late, dropped
  std::uint64_t duplicated = 0;      ///< seen before, dropped
  std::uint64_t ft_stalled = 0;      ///< the device's own sample counter did not advance
  std::uint64_t ft_backward = 0;     ///< ... or went backwards (device restart)
  std::uint64_t malformed = 0;       ///< wrong header, wrong length: dropped
  std::uint64_t rejected = 0;        ///< NaN or impossible values: dropped
  std::uint64_t status_faults = 0;   ///< samples with an error or saturation status: dropped
  std::uint64_t saturated = 0;       ///< of which saturation
  std::uint64_t stale = 0;           ///< receive time-outs (no data for the configured time)
  std::uint64_t out_of_window = 0;   ///< sequence numbers far outside the window: discarded
  std::uint64_t resyncs = 0;         ///< resynchronised to a consistent run of such records
  std::uint64_t start_requests = 0;  ///< start requests sent after the first (silence, restart)
  std::uint64_t unoriented = 0;      ///< withheld: gravity model set, no orientation published yet
  std::uint64_t tares = 0;           ///< tares completed (the new zero is in use)
  std::uint64_t bus_errors = 0;      ///< CAN error frames
  std::uint64_t bus_restarts = 0;    ///< CAN controller restarts seen (after a bus-off)
  bool bus_off = false;              ///< CAN: the controller is bus-off now
  int receive_buffer_bytes = 0;      ///< Net F/T: the socket receive buffer the kernel granted
  double rate_hz = 0;  ///< measured sample rate (the first estimate after 0.25 s of data, then
                       ///< over each second; 0 while nothing arrives)
  /// Estimates made of the current stream (Net F/T: since the last start request; the second is
  /// the first over a whole second of it).
  std::uint64_t rate_estimates = 0;
};

class WrenchSource {
 public:
  virtual ~WrenchSource() = default;
  /// Begin streaming. Throws IoError (with what to do) if the device cannot be reached.
  virtual void start() = 0;
  /// Stop streaming (and tell the device to stop). Safe to call twice.
  virtual void stop() = 0;
  /// Newest sample into `out`; false if none yet. RT-safe, wait-free for the caller.
  virtual bool rt_latest(FtSample& out) const noexcept = 0;
  /// The full-rate stream: the next sample in order (every one the source produced, up to its
  /// buffer's capacity, oldest first); false when none is waiting. RT-safe; one consumer (the
  /// control step's measurement path).
  virtual bool rt_next(FtSample& out) noexcept = 0;
  /// The stream's sample rate [Hz]: measured once the source knows it, else the configured one.
  [[nodiscard]] virtual double rate_hz() const noexcept = 0;
  /// Statistics snapshot.
  [[nodiscard]] virtual FtStats stats() const = 0;
  /// Host-side tare: the mean of the next `samples` samples becomes the zero.
  virtual void tare(int samples) = 0;
  /// Ask the device for its stream again and forget the stream's sequence state (a `reset`
  /// after a stale or stolen stream). Returns at once; the source's own thread does it.
  virtual void restart() {}
  /// The transport itself is down in a way samples cannot show (CAN bus-off). RT-safe.
  [[nodiscard]] virtual bool rt_bus_off() const noexcept { return false; }
};

}  // namespace robocut::ft
