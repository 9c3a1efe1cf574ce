#include "robocut/log/session_log.hpp"

#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <ctime>
#include <system_error>

#include "robocut/common/error.hpp"
#include "robocut/common/version.hpp"

namespace robocut::log {

const std::vector<std::string>& column_names() {
  static const std::vector<std::string> kCols{
      "t_s",      "fx_n",        "fy_n",          "fz_n",       "tx_nm",      "ty_nm",
      "tz_nm",    "x_m",         "y_m",           "z_m",        "rx_rad",     "ry_rad",
      "rz_rad",   "vx_mps",      "vy_mps",        "vz_mps",     "wx_rps",     "wy_rps",
      "wz_rps",   "target_fz_n", "target_vs_mps", "cmd_vx_mps", "cmd_vz_mps", "phase",
      "fault",    "limits",      "slice",         "episode",    "q6_rad",     "motion_done",
      "raw_fx_n", "raw_fy_n",    "raw_fz_n",      "raw_tx_nm",  "raw_ty_nm",  "raw_tz_nm"};
  return kCols;
}

std::size_t column_count(int version, bool raw) {
  return version == 1 ? 28 : (version >= 3 && raw ? 36 : 30);
}

void add_standard_metadata(Metadata& m) {
  m["format"] = std::string(kMagic) + " v" + std::to_string(kFormatVersion);
  m["robocut_version"] = version_string();
  m["git_hash"] = git_hash();
  char buf[32];
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  if (m.count("start_time") == 0) m["start_time"] = buf;
}

void add_standard_metadata(Metadata& m, const common::Config& cfg) {
  add_standard_metadata(m);
  m["control_rate_hz"] = std::to_string(1000.0 / cfg.control.period_ms);
  m["config_digest"] = common::config_digest(cfg);
}

SessionLogWriter::SessionLogWriter(const std::string& path, const Metadata& meta, bool raw)
    : path_(path), raw_(raw) {
  f_ = std::fopen(path.c_str(), "w");
  if (f_ == nullptr) {
    throw IoError("cannot create session log '" + path + "': " + errno_text(errno));
  }
  std::string head = "# " + std::string(kMagic) + " v" + std::to_string(kFormatVersion) + "\n";
  for (const auto& [k, v] : meta) {
    if (k == "format") continue;
    std::string clean = v;
    for (char& c : clean) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    head += "# " + k + ": " + clean + "\n";
  }
  const auto& cols = column_names();
  for (std::size_t i = 0; i < column_count(kFormatVersion, raw_); ++i)
    head += (i ? "," : "") + cols[i];
  head += "\n";
  if (std::fwrite(head.data(), 1, head.size(), f_) != head.size()) {
    const int e = errno;
    std::fclose(f_);
    f_ = nullptr;
    throw IoError("cannot write session log header to '" + path + "': " + errno_text(e));
  }
  bytes_ = head.size();
}

SessionLogWriter::~SessionLogWriter() {
  try {
    close();
  } catch (...) {
    // Destructors do not throw; close() errors are reported when called explicitly.
  }
}

void SessionLogWriter::write(const LogRecord& r) {
  if (f_ == nullptr) throw IoError("session log '" + path_ + "' is closed");
  char buf[1024];
  const auto& w = r.wrench;
  const auto& p = r.tcp_pose;
  const auto& s = r.tcp_speed;
  const int n = std::snprintf(
      buf, sizeof buf,
      "%.9f,%.6f,%.6f,%.6f,%.5f,%.5f,%.5f,%.9f,%.9f,%.9f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.5f,%.5f,"
      "%.5f,%.6f,%.9f,%.6f,%.6f,%s,%s,%u,%d,%d,%.6f,%d\n",
      r.t_s, w[0], w[1], w[2], w[3], w[4], w[5], p[0], p[1], p[2], p[3], p[4], p[5], s[0], s[1],
      s[2], s[3], s[4], s[5], r.target_fz_n, r.target_vs_mps, r.cmd_vx_mps, r.cmd_vz_mps,
      std::string(common::phase_name(r.phase)).c_str(),
      std::string(common::fault_name(r.fault)).c_str(), r.limits, r.slice, r.episode, r.q6_rad,
      r.motion_done ? 1 : 0);
  int m = 0;
  if (raw_ && n > 0 && static_cast<std::size_t>(n) < sizeof buf) {
    const auto& q = r.raw_wrench;
    m = std::snprintf(buf + n - 1, sizeof buf - static_cast<std::size_t>(n) + 1,
                      ",%.4f,%.4f,%.4f,%.5f,%.5f,%.5f\n", q[0], q[1], q[2], q[3], q[4], q[5]) -
        1;
  }
  if (n < 0 || m < 0 || static_cast<std::size_t>(n + m) >= sizeof buf) {
    throw IoError("session log row too long for '" + path_ + "'");
  }
  const auto len = static_cast<std::size_t>(n + m);
  if (std::fwrite(buf, 1, len, f_) != len) {
    throw IoError("writing session log '" + path_ + "' failed: " + errno_text(errno));
  }
  ++rows_;
  bytes_ += len;
}

void SessionLogWriter::flush() {
  if (f_ == nullptr) return;
  if (std::fflush(f_) != 0) {
    throw IoError("flushing session log '" + path_ + "' failed: " + errno_text(errno));
  }
  fdatasync(fileno(f_));
}

void SessionLogWriter::close() {
  if (f_ == nullptr) return;
  std::FILE* f = f_;
  f_ = nullptr;
  const bool ok = std::fflush(f) == 0;
  const int e = errno;
  if (ok) fdatasync(fileno(f));
  std::fclose(f);
  if (!ok) throw IoError("closing session log '" + path_ + "' failed: " + errno_text(e));
}

// ---------------------------------------------------------------------------------------------

namespace {

bool parse_double(std::string_view s, double& out) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  auto res = std::from_chars(b, e, out);
  return res.ec == std::errc{} && res.ptr == e && std::isfinite(out);
}

template <typename I>
bool parse_int(std::string_view s, I& out) {
  if (s.empty()) return false;
  auto res = std::from_chars(s.data(), s.data() + s.size(), out);
  return res.ec == std::errc{} && res.ptr == s.data() + s.size();
}

}  // namespace

std::string parse_row(const std::string& line, LogRecord& r, int version, bool raw) {
  const auto& cols = column_names();
  const std::size_t n = column_count(version, raw);
  std::string_view rest(line);
  std::size_t i = 0;
  std::string_view f[36];
  while (i < n) {
    const auto comma = rest.find(',');
    f[i++] = rest.substr(0, comma);
    if (comma == std::string_view::npos) {
      rest = {};
      break;
    }
    rest.remove_prefix(comma + 1);
    if (i == n) return "more than " + std::to_string(n) + " fields";
  }
  if (i != n) {
    return std::to_string(i) + " fields, expected " + std::to_string(n);
  }
  double* dbl[23] = {&r.t_s};
  for (int k = 0; k < 6; ++k) dbl[1 + k] = &r.wrench[k];
  for (int k = 0; k < 6; ++k) dbl[7 + k] = &r.tcp_pose[k];
  for (int k = 0; k < 6; ++k) dbl[13 + k] = &r.tcp_speed[k];
  dbl[19] = &r.target_fz_n;
  dbl[20] = &r.target_vs_mps;
  dbl[21] = &r.cmd_vx_mps;
  dbl[22] = &r.cmd_vz_mps;
  for (std::size_t k = 0; k < 23; ++k) {
    if (!parse_double(f[k], *dbl[k])) {
      return "column '" + cols[k] + "': '" + std::string(f[k]) + "' is not a finite number";
    }
  }
  auto ph = common::phase_from_name(f[23]);
  if (!ph) return "column 'phase': unknown phase '" + std::string(f[23]) + "'";
  r.phase = *ph;
  auto fa = common::fault_from_name(f[24]);
  if (!fa) return "column 'fault': unknown fault '" + std::string(f[24]) + "'";
  r.fault = *fa;
  if (!parse_int(f[25], r.limits)) return "column 'limits': '" + std::string(f[25]) + "'";
  if (!parse_int(f[26], r.slice)) return "column 'slice': '" + std::string(f[26]) + "'";
  if (!parse_int(f[27], r.episode)) return "column 'episode': '" + std::string(f[27]) + "'";
  r.q6_rad = 0;
  r.motion_done = false;
  if (version >= 2) {
    if (!parse_double(f[28], r.q6_rad))
      return "column 'q6_rad': '" + std::string(f[28]) + "' is not a finite number";
    if (f[29] != "0" && f[29] != "1")
      return "column 'motion_done': '" + std::string(f[29]) + "' (0 or 1)";
    r.motion_done = f[29] == "1";
  }
  for (std::size_t k = 0; k < 6; ++k) {
    r.raw_wrench[k] = 0;
    if (n == 36 && !parse_double(f[30 + k], r.raw_wrench[k])) {
      return "column '" + cols[30 + k] + "': '" + std::string(f[30 + k]) +
             "' is not a finite number";
    }
  }
  return {};
}

SessionLogReader::SessionLogReader(const std::string& path) : path_(path) {
  f_ = std::fopen(path.c_str(), "r");
  if (f_ == nullptr) throw IoError("cannot open session log '" + path + "': " + errno_text(errno));
  std::string line;
  bool complete = false;
  if (!read_line(line, complete)) {
    std::fclose(f_);
    f_ = nullptr;
    throw FormatError(path + ":1: empty file, expected '# " + kMagic + " v" +
                      std::to_string(kFormatVersion) + "'");
  }
  const std::string magic = "# " + std::string(kMagic) + " v";
  if (line.rfind(magic, 0) != 0) {
    std::fclose(f_);
    f_ = nullptr;
    throw FormatError(path + ":1: not a robocut session log (first line must start with '" + magic +
                      "')");
  }
  int ver = 0;
  if (!parse_int(std::string_view(line).substr(magic.size()), ver) || ver < 1 ||
      ver > kFormatVersion) {
    std::fclose(f_);
    f_ = nullptr;
    throw FormatError(path + ":1: unsupported session log version '" + line.substr(magic.size()) +
                      "' (this build reads v1 to v" + std::to_string(kFormatVersion) + ")");
  }
  version_ = ver;
  meta_["format"] = line.substr(2);
  for (;;) {
    if (!read_line(line, complete) || !complete) {
      std::fclose(f_);
      f_ = nullptr;
      throw FormatError(path + ":" + std::to_string(line_) +
                        ": file ends inside the header (no column line)");
    }
    if (line.rfind("# ", 0) == 0) {
      const auto colon = line.find(": ");
      if (colon == std::string::npos) {
        std::fclose(f_);
        f_ = nullptr;
        throw FormatError(path + ":" + std::to_string(line_) +
                          ": metadata line must read '# key: value'");
      }
      meta_[line.substr(2, colon - 2)] = line.substr(colon + 2);
      continue;
    }
    const auto& cols = column_names();
    const auto column_line = [&](bool raw) {
      std::string e;
      for (std::size_t i = 0; i < column_count(version_, raw); ++i) e += (i ? "," : "") + cols[i];
      return e;
    };
    const std::string expected = column_line(false);
    raw_ = version_ >= 3 && line == column_line(true);
    if (line != expected && !raw_) {
      std::fclose(f_);
      f_ = nullptr;
      throw FormatError(path + ":" + std::to_string(line_) + ": column line differs from v" +
                        std::to_string(version_) + " (expected '" + expected + "')");
    }
    break;
  }
}

SessionLogReader::~SessionLogReader() {
  if (f_ != nullptr) std::fclose(f_);
}

bool SessionLogReader::read_line(std::string& line, bool& complete) {
  line.clear();
  complete = false;
  int c;
  bool any = false;
  while ((c = std::fgetc(f_)) != EOF) {
    any = true;
    if (c == '\n') {
      complete = true;
      break;
    }
    if (line.size() > 4096) {
      throw FormatError(path_ + ":" + std::to_string(line_ + 1) + ": line longer than 4096 bytes");
    }
    line.push_back(static_cast<char>(c));
  }
  if (any) ++line_;
  return any;
}

bool SessionLogReader::next(LogRecord& out) {
  if (f_ == nullptr || truncated_) return false;
  bool complete = false;
  if (!read_line(buf_, complete)) return false;
  if (!complete) {
    truncated_ = true;  // a crash left half a row: drop it, keep everything before
    return false;
  }
  const std::string err = parse_row(buf_, out, version_, raw_);
  if (!err.empty()) throw FormatError(path_ + ":" + std::to_string(line_) + ": " + err);
  return true;
}

}  // namespace robocut::log
