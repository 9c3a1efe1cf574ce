#include "robocut/ft/file_source.hpp"

#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>

#include "robocut/common/csv_fields.hpp"
#include "robocut/common/error.hpp"
#include "robocut/log/session_log.hpp"

namespace robocut::ft {
namespace {

using common::split_csv;

bool plausible(const common::Wrench& w, double max_f) {
  return w.all_finite() && w.force_n.cwiseAbs().maxCoeff() <= max_f &&
         w.torque_nm.cwiseAbs().maxCoeff() <= max_f;
}

RecordedWrenches load_ros(std::ifstream& in, const std::string& path, const std::string& header,
                          double max_f) {
  RecordedWrenches r;
  r.format = "ros-wrenchstamped";
  const auto cols = split_csv(header);
  auto find = [&](const std::string& name) -> int {
    for (std::size_t i = 0; i < cols.size(); ++i) {
      if (cols[i] == name) return static_cast<int>(i);
    }
    return -1;
  };
  const char* names[6] = {"field.wrench.force.x",  "field.wrench.force.y",
                          "field.wrench.force.z",  "field.wrench.torque.x",
                          "field.wrench.torque.y", "field.wrench.torque.z"};
  int idx[6];
  for (int i = 0; i < 6; ++i) {
    idx[i] = find(names[i]);
    if (idx[i] < 0) throw FormatError(path + ":1: ROS export lacks column '" + names[i] + "'");
  }
  const int stamp = find("field.header.stamp");
  const int time = find("%time");
  if (stamp < 0 && time < 0)
    throw FormatError(path + ":1: ROS export has neither field.header.stamp nor %time");
  std::string line;
  bool have_first = false;
  std::int64_t first = 0, last = INT64_MIN;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const auto f = split_csv(line);
    if (f.size() != cols.size()) {
      ++r.rejected_rows;
      continue;
    }
    std::int64_t t = 0;
    // Re-time from the header stamp (when the sensor sampled), not %time (when rostopic printed).
    if (!common::parse_stamp_ns(f[static_cast<std::size_t>(stamp >= 0 ? stamp : time)], t)) {
      ++r.rejected_rows;
      continue;
    }
    FtSample s;
    bool ok = true;
    for (int i = 0; i < 6; ++i) {
      double v = 0;
      ok = ok && common::parse_finite(f[static_cast<std::size_t>(idx[i])], v);
      s.raw[i] = ok ? v : 0;
    }
    if (!ok || !plausible(s.raw_wrench(), max_f)) {
      ++r.rejected_rows;
      continue;
    }
    if (t < last) {
      ++r.out_of_order;
      continue;
    }
    last = t;
    if (!have_first) {
      first = t;
      have_first = true;
      r.t0_ns = t;
    }
    s.t_ns = t - first;
    std::copy(s.raw, s.raw + 6, s.comp);
    s.sequence = static_cast<std::uint32_t>(r.samples.size() + 1);
    r.samples.push_back(s);
  }
  return r;
}

}  // namespace

RecordedWrenches RecordedWrenches::load(const std::string& path, double max_f) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open '" + path + "': " + errno_text(errno));
  std::string first;
  if (!std::getline(in, first)) throw FormatError(path + ":1: empty file");
  if (!first.empty() && first.back() == '\r') first.pop_back();
  if (first.rfind("%time", 0) == 0) return load_ros(in, path, first, max_f);
  if (first.rfind("# robocut-session", 0) == 0) {
    in.close();
    RecordedWrenches r;
    r.format = "robocut-session";
    log::SessionLogReader rd(path);
    log::LogRecord rec;
    double t0 = std::nan("");
    while (rd.next(rec)) {
      FtSample s;
      std::copy(rec.wrench, rec.wrench + 6, s.raw);
      if (!plausible(s.raw_wrench(), max_f)) {
        ++r.rejected_rows;
        continue;
      }
      if (std::isnan(t0)) t0 = rec.t_s;
      s.t_ns = static_cast<common::TimeNs>(std::llround((rec.t_s - t0) * 1e9));
      std::copy(s.raw, s.raw + 6, s.comp);
      s.sequence = static_cast<std::uint32_t>(r.samples.size() + 1);
      r.samples.push_back(s);
    }
    return r;
  }
  throw FormatError(path +
                    ":1: neither a robocut session log ('# robocut-session') nor a ROS "
                    "rostopic echo -p export ('%time,...')");
}

FileWrenchSource::FileWrenchSource(RecordedWrenches d, const common::Clock& clock)
    : d_(std::move(d)), clock_(clock) {
  const auto n = d_.samples.size();
  if (n >= 2 && d_.samples.back().t_ns > d_.samples.front().t_ns) {
    rate_ = static_cast<double>(n - 1) * 1e9 /
            static_cast<double>(d_.samples.back().t_ns - d_.samples.front().t_ns);
  }
}

void FileWrenchSource::start() {
  t0_ = clock_.now_ns();
  pos_ = 0;
  next_ = 0;
}

bool FileWrenchSource::rt_next(FtSample& out) noexcept {
  const common::TimeNs t = clock_.now_ns() - t0_;
  if (next_ >= d_.samples.size() || d_.samples[next_].t_ns > t) return false;
  out = d_.samples[next_++];
  out.set_wrench(common::Wrench::from_vector(out.raw_wrench().as_vector() - bias_));
  return true;
}

bool FileWrenchSource::rt_latest(FtSample& out) const noexcept {
  const common::TimeNs t = clock_.now_ns() - t0_;
  while (pos_ + 1 < d_.samples.size() && d_.samples[pos_ + 1].t_ns <= t) ++pos_;
  if (d_.samples.empty() || d_.samples[pos_].t_ns > t) return false;
  out = d_.samples[pos_];
  out.set_wrench(common::Wrench::from_vector(out.raw_wrench().as_vector() - bias_));
  return true;
}

bool FileWrenchSource::finished() const noexcept { return pos_ + 1 >= d_.samples.size(); }

FtStats FileWrenchSource::stats() const {
  FtStats s;
  s.received = pos_ + (d_.samples.empty() ? 0 : 1);
  s.rejected = d_.rejected_rows;
  s.reordered = d_.out_of_order;
  return s;
}

void FileWrenchSource::tare(int samples) {
  common::Vec6 sum = common::Vec6::Zero();
  int n = 0;
  for (std::size_t i = pos_; i < d_.samples.size() && n < samples; ++i, ++n) {
    sum += d_.samples[i].raw_wrench().as_vector();
  }
  if (n > 0) bias_ = sum / n;
}

}  // namespace robocut::ft
