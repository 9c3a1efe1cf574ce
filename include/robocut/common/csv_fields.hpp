// Fields of the CSV exports the project reads that are not its own session logs (ROS
// `rostopic echo -p`, plain t,x,y,z tracks): split a line, parse a finite number, parse a time
// stamp (integer nanoseconds as rostopic prints them, or seconds with a fraction). Strict: the
// whole field must parse, NaN and infinities are refused.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

namespace robocut::common {

inline std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  std::stringstream ss(line);
  while (std::getline(ss, cur, ',')) out.push_back(cur);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

inline bool parse_finite(const std::string& s, double& v) {
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return !s.empty() && r.ec == std::errc{} && r.ptr == s.data() + s.size() && std::isfinite(v);
}

inline bool parse_stamp_ns(const std::string& s, std::int64_t& ns) {
  std::int64_t v = 0;
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (!s.empty() && r.ec == std::errc{} && r.ptr == s.data() + s.size()) {
    ns = v;
    return true;
  }
  double d = 0;
  if (!parse_finite(s, d) || std::abs(d) > 9.2e9) return false;
  ns = static_cast<std::int64_t>(std::llround(d * 1e9));
  return true;
}

}  // namespace robocut::common
