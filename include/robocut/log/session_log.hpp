// The session log: a commented metadata header, then one CSV row per control tick, SI units.
// The format is documented column by column in docs/log-format.md.
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "robocut/common/config.hpp"
#include "robocut/common/fault.hpp"
#include "robocut/common/phase.hpp"

namespace robocut::log {

/// Written: v4 (v3's columns; the row that ends a slice at the time-out carries the limits bit
/// common::kLimitSliceTimeout). Read: v1 (without q6_rad,
/// motion_done), v2, v3 (v2's columns, then the raw wrench when the writer was asked for it,
/// announced by the column line) and v4.
inline constexpr int kFormatVersion = 4;
inline constexpr const char* kMagic = "robocut-session";

/// One control tick. Trivially copyable: it crosses the RT boundary through an SpscRing.
struct LogRecord {
  double t_s = 0;            ///< time since session start [s]
  double wrench[6] = {};     ///< measured, compensated Fx Fy Fz [N] Tx Ty Tz [N m]
  double tcp_pose[6] = {};   ///< x y z [m], rx ry rz rotation vector [rad]
  double tcp_speed[6] = {};  ///< vx vy vz [m/s], wx wy wz [rad/s]
  double target_fz_n = 0;    ///< commanded target force Fz~ [N]
  double target_vs_mps = 0;  ///< commanded sawing speed Vs~ [m/s]
  double cmd_vx_mps = 0;     ///< commanded TCP velocity x [m/s]
  double cmd_vz_mps = 0;     ///< commanded TCP velocity z [m/s]
  common::Phase phase = common::Phase::kIdle;
  common::Fault fault = common::Fault::kNone;
  std::uint32_t limits = 0;  ///< common::LimitFlag bits
  std::int32_t slice = 0;    ///< slice index (0-based), -1 when not cutting
  std::int32_t episode = 0;  ///< episode index within the slice
  double q6_rad = 0;         ///< wrist 3 joint angle [rad] (v2)
  bool motion_done = false;  ///< the robot reported the last discrete move finished (v2)
  /// The sample as the sensor sent it: sensor frame, not compensated, not tared (v3, optional:
  /// sensor.log_raw; what robocut-ft-calib fits from).
  double raw_wrench[6] = {};
};

/// Column names, in file order: v2's 30, then the 6 optional raw ones (raw_fx_n ... raw_tz_nm).
const std::vector<std::string>& column_names();
/// Number of columns of format `version` (1 to 4), with or without the raw wrench (v3 on).
std::size_t column_count(int version, bool raw = false);

/// Metadata keys written by every writer: format, robocut_version, git_hash, control_rate_hz,
/// config_digest, start_time; plus any extra ones (food, knife, policy, seed, ...).
using Metadata = std::map<std::string, std::string>;

/// Fill format, robocut_version, git_hash and start_time (UTC, ISO 8601) into `m`.
void add_standard_metadata(Metadata& m);
/// The same, and the control step's: control_rate_hz and config_digest of `cfg`.
void add_standard_metadata(Metadata& m, const common::Config& cfg);

/// Writes a session file. Not RT-safe: used by the recorder thread and by lockstep tools.
class SessionLogWriter {
 public:
  /// Creates `path` (truncating) and writes the header. Throws IoError naming the path.
  /// `raw`: also the raw sensor-frame wrench (six more columns).
  SessionLogWriter(const std::string& path, const Metadata& meta, bool raw = false);
  ~SessionLogWriter();
  SessionLogWriter(const SessionLogWriter&) = delete;
  SessionLogWriter& operator=(const SessionLogWriter&) = delete;

  /// Append one row. Throws IoError (disk full, ...) naming the path.
  void write(const LogRecord& r);
  /// Push buffered rows to the kernel and the disk (fflush + fdatasync).
  void flush();
  /// Flush and close; further writes throw. Called by the destructor if not done.
  void close();
  [[nodiscard]] std::uint64_t rows() const { return rows_; }
  [[nodiscard]] std::uint64_t bytes() const { return bytes_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] bool raw() const { return raw_; }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
  bool raw_ = false;
  std::uint64_t rows_ = 0;
  std::uint64_t bytes_ = 0;
};

/// Streams a session file in constant memory.
class SessionLogReader {
 public:
  /// Opens `path` and reads the header. Throws IoError or FormatError (naming the line).
  explicit SessionLogReader(const std::string& path);
  ~SessionLogReader();
  SessionLogReader(const SessionLogReader&) = delete;
  SessionLogReader& operator=(const SessionLogReader&) = delete;

  [[nodiscard]] const Metadata& metadata() const { return meta_; }
  /// Next row into `out`; false at the end. A malformed complete line throws FormatError naming
  /// its line number; a final line without a newline (a crash mid-write) ends the stream and sets
  /// truncated_tail().
  bool next(LogRecord& out);
  [[nodiscard]] bool truncated_tail() const { return truncated_; }
  [[nodiscard]] std::uint64_t line_number() const { return line_; }
  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] int version() const { return version_; }
  /// The file carries the raw wrench columns (v3 written with sensor.log_raw).
  [[nodiscard]] bool raw() const { return raw_; }

 private:
  bool read_line(std::string& line, bool& complete);
  std::string path_;
  std::FILE* f_ = nullptr;
  Metadata meta_;
  std::uint64_t line_ = 0;
  bool truncated_ = false;
  int version_ = kFormatVersion;
  bool raw_ = false;
  std::string buf_;
};

/// Parse one data row; returns an empty string on success, else what is wrong.
/// Parse one data row of format `version`; "" or what is wrong with it.
std::string parse_row(const std::string& line, LogRecord& out, int version = kFormatVersion,
                      bool raw = false);

}  // namespace robocut::log
