// Strict TOML table reader shared by the configuration and the simulator's libraries: every
// problem is collected as "file:line: key = value: what is allowed", and unknown keys are errors.
// Private header (src/common): not part of the public API.
#pragma once

#include <toml++/toml.h>

#include <array>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace robocut::common::detail {

inline std::string fmt_num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

inline std::string describe(const toml::node& n) {
  std::ostringstream os;
  if (n.is_string()) {
    os << '"' << *n.value<std::string>() << '"';
  } else if (n.is_table()) {
    os << "a table";
  } else if (n.is_array()) {
    os << "an array";
  } else {
    n.visit([&os](auto&& v) { os << v; });
  }
  return os.str();
}

/// Reads one TOML table into a struct, remembering which keys it used so the rest can be reported
/// as unknown. Errors are collected, not thrown, so one run reports every problem in the file.
class Section {
 public:
  Section(const toml::table* t, std::string path, std::string file, std::vector<std::string>& errs)
      : table_(t), path_(std::move(path)), file_(std::move(file)), errs_(errs) {}

  void number(std::string_view key, double& out, double lo, double hi) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    auto v = n->value<double>();
    if (!n->is_number() || !v) {
      type_error(*n, key, "a number");
      return;
    }
    if (!(*v >= lo && *v <= hi)) {
      error(*n, full(key) + " = " + fmt_num(*v) + ": must be in [" + fmt_num(lo) + ", " +
                    fmt_num(hi) + "]");
      return;
    }
    out = *v;
  }

  void integer(std::string_view key, int& out, int lo, int hi) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    if (!n->is_integer()) {
      type_error(*n, key, "an integer");
      return;
    }
    const auto v = *n->value<std::int64_t>();
    if (v < lo || v > hi) {
      error(*n, full(key) + " = " + std::to_string(v) + ": must be an integer in [" +
                    std::to_string(lo) + ", " + std::to_string(hi) + "]");
      return;
    }
    out = static_cast<int>(v);
  }

  void boolean(std::string_view key, bool& out) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    if (!n->is_boolean()) {
      type_error(*n, key, "true or false");
      return;
    }
    out = *n->value<bool>();
  }

  void string(std::string_view key, std::string& out, std::vector<std::string_view> choices = {}) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    if (!n->is_string()) {
      type_error(*n, key, "a string");
      return;
    }
    std::string v = *n->value<std::string>();
    if (!choices.empty()) {
      bool ok = false;
      std::string list;
      for (auto c : choices) {
        ok = ok || (c == v);
        list += (list.empty() ? "" : ", ") + std::string("\"") + std::string(c) + "\"";
      }
      if (!ok) {
        error(*n, full(key) + " = \"" + v + "\": must be one of " + list);
        return;
      }
    }
    out = std::move(v);
  }

  void vec3(std::string_view key, std::array<double, 3>& out, double lo, double hi) {
    const toml::node* n = find(key);
    if (n == nullptr) return;
    const toml::array* a = n->as_array();
    if (a == nullptr || a->size() != 3) {
      type_error(*n, key, "an array of 3 numbers");
      return;
    }
    std::array<double, 3> v{};
    for (std::size_t i = 0; i < 3; ++i) {
      auto x = (*a)[i].value<double>();
      if (!(*a)[i].is_number() || !x) {
        type_error(*n, key, "an array of 3 numbers");
        return;
      }
      if (!(*x >= lo && *x <= hi)) {
        error(*n, full(key) + "[" + std::to_string(i) + "] = " + fmt_num(*x) + ": must be in [" +
                      fmt_num(lo) + ", " + fmt_num(hi) + "]");
        return;
      }
      v[i] = *x;
    }
    out = v;
  }

  Section sub(std::string_view key) {
    const toml::node* n = find(key);
    const toml::table* t = nullptr;
    if (n != nullptr) {
      t = n->as_table();
      if (t == nullptr) type_error(*n, key, "a table");
    }
    return Section(t, full(key), file_, errs_);
  }

  /// A key that was renamed: its presence is an error that names the new key and why.
  void renamed(std::string_view old_key, const std::string& now) {
    const toml::node* n = find(old_key);
    if (n != nullptr) error(*n, full(old_key) + " was replaced: " + now);
  }

  /// Report every key of the table that no reader asked for.
  void finish() const {
    if (table_ == nullptr) return;
    for (auto&& [k, v] : *table_) {
      if (used_.count(std::string(k.str())) == 0) {
        std::string known;
        for (const auto& u : asked_) known += (known.empty() ? "" : ", ") + u;
        errs_.push_back(where(k.source()) + "unknown key '" + full(k.str()) + "'" +
                        (known.empty() ? "" : " (known here: " + known + ")"));
      }
    }
  }

  void error(const toml::node& n, const std::string& msg) {
    errs_.push_back(where(n.source()) + msg);
  }

  /// The underlying table (null when the section is absent).
  [[nodiscard]] const toml::table* table() const { return table_; }
  /// Mark `key` as known without reading it (the caller reads it itself).
  void accept(std::string_view key) { (void)find(key); }
  [[nodiscard]] bool has(std::string_view key) const {
    return table_ != nullptr && table_->get(key) != nullptr;
  }
  [[nodiscard]] const std::string& file() const { return file_; }
  [[nodiscard]] std::string full(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }

 private:
  const toml::node* find(std::string_view key) {
    asked_.emplace_back(key);
    if (table_ == nullptr) return nullptr;
    const toml::node* n = table_->get(key);
    if (n != nullptr) used_.insert(std::string(key));
    return n;
  }
  [[nodiscard]] std::string where(const toml::source_region& r) const {
    return file_ + ":" + std::to_string(r.begin.line) + ": ";
  }
  void type_error(const toml::node& n, std::string_view key, std::string_view expected) {
    error(n, full(key) + ": expected " + std::string(expected) + ", got " + describe(n));
  }

  const toml::table* table_;
  std::string path_;
  std::string file_;
  std::vector<std::string>& errs_;
  std::set<std::string> used_;
  std::vector<std::string> asked_;
};

/// Throw ConfigError listing `errs` if there are any.
void throw_if_errors(const std::vector<std::string>& errs);

}  // namespace robocut::common::detail
