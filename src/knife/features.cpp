#include "robocut/knife/features.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "robocut/common/error.hpp"

namespace robocut::knife {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

double to_double(const std::string& s, const std::string& what) {
  double v = 0;
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc{} || r.ptr != s.data() + s.size() || !std::isfinite(v)) {
    throw FormatError("feature spec: " + what + " '" + s + "' is not a number");
  }
  return v;
}

int to_int(const std::string& s, const std::string& what) {
  int v = 0;
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc{} || r.ptr != s.data() + s.size()) {
    throw FormatError("feature spec: " + what + " '" + s + "' is not an integer");
  }
  return v;
}

std::vector<std::string> split(const std::string& s, char c) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, c)) out.push_back(cur);
  return out;
}

}  // namespace

std::string FeatureSpec::to_string() const {
  std::string t;
  for (const auto& tc : trials) t += (t.empty() ? "" : ",") + num(tc.fz_n) + ":" + num(tc.vs_cm_s);
  return "trials=" + t + ";samples=" + std::to_string(samples) +
         ";drop=" + std::to_string(drop_first) + "," + std::to_string(drop_last) +
         ";fx=" + (fx_abs ? "abs" : "signed") + (descent ? ";descent=on" : "");
}

FeatureSpec FeatureSpec::parse(const std::string& s) {
  FeatureSpec f;
  f.trials.clear();
  bool have[4] = {false, false, false, false};
  for (const auto& part : split(s, ';')) {
    const auto eq = part.find('=');
    if (eq == std::string::npos) throw FormatError("feature spec: '" + part + "' is not key=value");
    const std::string k = part.substr(0, eq), v = part.substr(eq + 1);
    if (k == "trials") {
      for (const auto& t : split(v, ',')) {
        const auto colon = t.find(':');
        if (colon == std::string::npos)
          throw FormatError("feature spec: trial '" + t + "' is not FZ:VS");
        f.trials.push_back({to_double(t.substr(0, colon), "trial force"),
                            to_double(t.substr(colon + 1), "trial speed")});
      }
      have[0] = true;
    } else if (k == "samples") {
      f.samples = to_int(v, "samples");
      have[1] = true;
    } else if (k == "drop") {
      const auto d = split(v, ',');
      if (d.size() != 2) throw FormatError("feature spec: drop must be FIRST,LAST");
      f.drop_first = to_int(d[0], "drop");
      f.drop_last = to_int(d[1], "drop");
      have[2] = true;
    } else if (k == "fx") {
      if (v != "abs" && v != "signed") throw FormatError("feature spec: fx must be abs or signed");
      f.fx_abs = v == "abs";
      have[3] = true;
    } else if (k == "descent") {
      if (v != "on" && v != "off") throw FormatError("feature spec: descent must be on or off");
      f.descent = v == "on";
    } else {
      throw FormatError("feature spec: unknown key '" + k + "'");
    }
  }
  for (bool h : have) {
    if (!h) throw FormatError("feature spec '" + s + "' lacks one of trials, samples, drop, fx");
  }
  f.validate();
  return f;
}

void FeatureSpec::validate() const {
  if (trials.empty()) throw UsageError("feature spec: at least one trial cut is needed");
  for (const auto& t : trials) {
    if (!(t.fz_n >= -30.0 && t.fz_n <= 0.0)) {
      throw UsageError("feature spec: trial force " + num(t.fz_n) + " N outside [-30, 0]");
    }
    if (!(t.vs_cm_s >= 0.0 && t.vs_cm_s <= 2.0)) {
      throw UsageError("feature spec: trial speed " + num(t.vs_cm_s) + " cm/s outside [0, 2]");
    }
  }
  if (samples < 1 || drop_first < 0 || drop_last < 0 || samples - drop_first - drop_last < 1) {
    throw UsageError("feature spec: " + std::to_string(samples) + " samples minus drop " +
                     std::to_string(drop_first) + " + " + std::to_string(drop_last) +
                     " leaves nothing to average");
  }
}

TrialFeatures trial_features(const std::vector<double>& fx, const std::vector<double>& fz,
                             const FeatureSpec& spec) {
  if (static_cast<int>(fx.size()) < spec.samples || static_cast<int>(fz.size()) < spec.samples) {
    throw InsufficientDataError("trial cut has " + std::to_string(std::min(fx.size(), fz.size())) +
                                " samples, the feature spec needs " + std::to_string(spec.samples));
  }
  TrialFeatures f;
  const int a = spec.drop_first, b = spec.samples - spec.drop_last;
  for (int i = a; i < b; ++i) {
    const double x = fx[static_cast<std::size_t>(i)], z = fz[static_cast<std::size_t>(i)];
    if (!std::isfinite(x) || !std::isfinite(z)) {
      throw FormatError("trial cut sample " + std::to_string(i) + " is not finite");
    }
    f.fx_n += spec.fx_abs ? std::abs(x) : x;
    f.fz_n += z;
  }
  f.fx_n /= (b - a);
  f.fz_n /= (b - a);
  return f;
}

TrialFeatures trial_features(const std::vector<double>& fx, const std::vector<double>& fz,
                             const std::vector<double>& z, const FeatureSpec& spec) {
  TrialFeatures f = trial_features(fx, fz, spec);
  if (static_cast<int>(z.size()) < spec.samples) {
    throw InsufficientDataError("trial cut has " + std::to_string(z.size()) +
                                " TCP heights, the feature spec needs " +
                                std::to_string(spec.samples));
  }
  const double z0 = z[static_cast<std::size_t>(spec.drop_first)];
  const double z1 = z[static_cast<std::size_t>(spec.samples - spec.drop_last - 1)];
  if (!std::isfinite(z0) || !std::isfinite(z1)) {
    throw FormatError("trial cut TCP height is not finite");
  }
  f.descent_mm = (z0 - z1) * 1000.0;
  return f;
}

}  // namespace robocut::knife
