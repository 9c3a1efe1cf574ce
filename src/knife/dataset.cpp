#include "robocut/knife/dataset.hpp"

#include <sys/stat.h>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "robocut/common/error.hpp"
#include "robocut/common/files.hpp"

namespace robocut::knife {
namespace {

std::string fmt(double v) {
  char buf[40];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

/// One CSV line; `v1`: without the descent column (appending to an older dataset).
std::string row_text(const TrialRow& r, bool v1 = false) {
  std::string t = r.food + "," + r.label + "," + std::to_string(r.rep) + "," +
                  std::to_string(r.seed) + "," + fmt(r.fz_n) + "," + fmt(r.vs_cm_s) + "," +
                  fmt(r.fx_mean_n) + "," + fmt(r.fz_mean_n);
  if (!v1) t += "," + (std::isfinite(r.descent_mm) ? fmt(r.descent_mm) : std::string());
  return t + "\n";
}

/// The header line of an existing dataset ("" if it cannot be read).
std::string header_of(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

bool near(double a, double b) { return std::abs(a - b) < 1e-9; }

}  // namespace

int label_sign(const std::string& label) {
  if (label == "serrated") return 1;
  if (label == "fruit") return -1;
  throw UsageError("unknown knife label '" + label + "': use fruit or serrated");
}

const char* label_name(int sign) { return sign > 0 ? "serrated" : "fruit"; }

Dataset Dataset::load(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError("cannot open dataset '" + path + "': " + errno_text(errno));
  Dataset d;
  std::string line;
  int n = 0;
  if (!std::getline(in, line))
    throw FormatError(path + ":1: empty file, expected the header '" + std::string(kDatasetHeader) +
                      "'");
  ++n;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const bool v1 = line == kDatasetHeaderV1;
  if (line != kDatasetHeader && !v1) {
    throw FormatError(path + ":1: header '" + line + "' differs from '" + kDatasetHeader +
                      "' (or the older '" + kDatasetHeaderV1 + "')");
  }
  const std::size_t cols = v1 ? 8 : 9;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    if (!line.empty() && line.back() == ',') f.push_back("");
    if (f.size() != cols) {
      throw FormatError(path + ":" + std::to_string(n) + ": " + std::to_string(f.size()) +
                        " columns, expected " + std::to_string(cols) + " (" +
                        (v1 ? kDatasetHeaderV1 : kDatasetHeader) + ")");
    }
    TrialRow r;
    r.food = f[0];
    r.label = f[1];
    try {
      (void)label_sign(r.label);
    } catch (const UsageError& e) {
      throw FormatError(path + ":" + std::to_string(n) + ": " + e.what());
    }
    auto num = [&](const std::string& s, const char* col, double& out) {
      auto res = std::from_chars(s.data(), s.data() + s.size(), out);
      if (s.empty() || res.ec != std::errc{} || res.ptr != s.data() + s.size() ||
          !std::isfinite(out)) {
        throw FormatError(path + ":" + std::to_string(n) + ": column " + col + ": '" + s +
                          "' is not a finite number");
      }
    };
    double rep = 0, seed = 0;
    num(f[2], "rep", rep);
    num(f[3], "seed", seed);
    r.rep = static_cast<int>(rep);
    r.seed = static_cast<std::uint64_t>(seed);
    num(f[4], "fz_n", r.fz_n);
    num(f[5], "vs_cm_s", r.vs_cm_s);
    num(f[6], "fx_mean_n", r.fx_mean_n);
    num(f[7], "fz_mean_n", r.fz_mean_n);
    if (!v1 && !f[8].empty()) num(f[8], "descent_mm", r.descent_mm);
    if (r.food.empty()) throw FormatError(path + ":" + std::to_string(n) + ": empty food");
    d.rows.push_back(r);
  }
  return d;
}

void Dataset::save(const std::string& path) const {
  std::string text = std::string(kDatasetHeader) + "\n";
  for (const auto& r : rows) text += row_text(r);
  common::write_file_atomic(path, text);
}

void Dataset::append(const std::string& path, const std::vector<TrialRow>& rows) {
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0 && st.st_size > 0;
  if (exists) (void)Dataset::load(path);  // refuse to append to a file that is not a dataset
  // An older dataset keeps its columns: its rows go on without the descent.
  const bool v1 = exists && header_of(path) == kDatasetHeaderV1;
  std::ofstream out(path, std::ios::app);
  if (!out) throw IoError("cannot append to dataset '" + path + "': " + errno_text(errno));
  if (!exists) out << kDatasetHeader << "\n";
  for (const auto& r : rows) out << row_text(r, v1);
  out.flush();
  if (!out) throw IoError("writing dataset '" + path + "' failed: " + errno_text(errno));
}

std::vector<Sample> Dataset::samples(const FeatureSpec& spec) const {
  // (food, rep) -> one row per trial of the spec
  std::map<std::pair<std::string, int>, std::vector<const TrialRow*>> groups;
  std::vector<std::pair<std::string, int>> order;
  bool any = false;
  for (const auto& r : rows) {
    for (std::size_t t = 0; t < spec.trials.size(); ++t) {
      if (near(r.fz_n, spec.trials[t].fz_n) && near(r.vs_cm_s, spec.trials[t].vs_cm_s)) {
        auto key = std::make_pair(r.food, r.rep);
        auto [it, fresh] = groups.try_emplace(key, spec.trials.size(), nullptr);
        if (fresh) order.push_back(key);
        it->second[t] = &r;
        any = true;
      }
    }
  }
  if (!any) {
    throw InsufficientDataError("the dataset has no trial cut matching the feature spec " +
                                spec.to_string());
  }
  std::vector<Sample> out;
  for (const auto& key : order) {
    const auto& g = groups[key];
    Sample s;
    s.food = key.first;
    s.rep = key.second;
    for (std::size_t t = 0; t < g.size(); ++t) {
      if (g[t] == nullptr) {
        throw InsufficientDataError("food '" + key.first + "' rep " + std::to_string(key.second) +
                                    " has no trial cut at Fz~ = " + fmt(spec.trials[t].fz_n) +
                                    " N, Vs~ = " + fmt(spec.trials[t].vs_cm_s) + " cm/s");
      }
      s.x.push_back(g[t]->fx_mean_n);
      s.x.push_back(g[t]->fz_mean_n);
      if (spec.descent) {
        if (!std::isfinite(g[t]->descent_mm)) {
          throw InsufficientDataError(
              "food '" + key.first + "' rep " + std::to_string(key.second) +
              ": the trial cut at Fz~ = " + fmt(spec.trials[t].fz_n) +
              " N has no descent recorded (a dataset written before the descent "
              "feature): record its trial cuts again or train without descent");
        }
        s.x.push_back(g[t]->descent_mm);
      }
      s.y = label_sign(g[t]->label);
    }
    out.push_back(std::move(s));
  }
  return out;
}

void check_trainable(const std::vector<Sample>& s, int folds) {
  int pos = 0, neg = 0;
  for (const auto& x : s) (x.y > 0 ? pos : neg)++;
  if (pos == 0 || neg == 0) {
    throw InsufficientDataError("training set has one class only (" + std::to_string(pos) +
                                " serrated, " + std::to_string(neg) +
                                " fruit): both knives are needed");
  }
  if (static_cast<int>(s.size()) < folds) {
    throw InsufficientDataError("training set has " + std::to_string(s.size()) +
                                " samples, fewer than the " + std::to_string(folds) +
                                " cross-validation folds");
  }
}

}  // namespace robocut::knife
