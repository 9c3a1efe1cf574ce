// Recorded wrenches for replay: robocut session logs and ROS `rostopic echo -p` exports of
// geometry_msgs/WrenchStamped (columns %time, field.header.stamp, field.wrench.force.x, ...),
// re-timed from the header stamps. Bad rows (wrong column count, NaN, impossible values) are
// counted and dropped, never passed on; a malformed header is an error.
#pragma once

#include <string>
#include <vector>

#include "robocut/ft/wrench_source.hpp"

namespace robocut::ft {

struct RecordedWrenches {
  std::string format;             ///< "robocut-session" or "ros-wrenchstamped"
  std::vector<FtSample> samples;  ///< t_ns from 0 at the first sample, in file order
  std::uint64_t rejected_rows = 0;
  std::uint64_t out_of_order = 0;  ///< stamps going backwards (dropped)
  std::int64_t t0_ns = 0;          ///< the first sample's own stamp (ROS: epoch ns; session log: 0)

  /// Throws IoError or FormatError naming the file and line.
  static RecordedWrenches load(const std::string& path, double max_force_n = 10000);
};

/// A recorded stream played on a clock (virtual in replay): rt_latest() gives the newest sample
/// whose time has come.
class FileWrenchSource final : public WrenchSource {
 public:
  FileWrenchSource(RecordedWrenches data, const common::Clock& clock);
  void start() override;
  void stop() override {}
  bool rt_latest(FtSample& out) const noexcept override;
  bool rt_next(FtSample& out) noexcept override;
  /// From the recording's stamps: samples over their span.
  [[nodiscard]] double rate_hz() const noexcept override { return rate_; }
  [[nodiscard]] FtStats stats() const override;
  void tare(int samples) override;
  [[nodiscard]] bool finished() const noexcept;

 private:
  RecordedWrenches d_;
  const common::Clock& clock_;
  common::TimeNs t0_ = 0;
  mutable std::size_t pos_ = 0;
  std::size_t next_ = 0;  // the full-rate cursor
  double rate_ = 0;
  common::Vec6 bias_ = common::Vec6::Zero();
};

}  // namespace robocut::ft
