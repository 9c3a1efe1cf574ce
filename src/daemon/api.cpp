#include "robocut/daemon/api.hpp"

#include <algorithm>

#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <set>

namespace robocut::daemon {

using nlohmann::json;

namespace {

struct Spec {
  Command cmd;
  std::string_view name;
  std::set<std::string_view> fields;  // besides cmd and id
};

const std::array<Spec, 16>& specs() {
  static const std::array<Spec, 16> kSpecs{{
      {Command::kStatus, "status", {}},
      {Command::kVersion, "version", {}},
      {Command::kSubscribe, "subscribe", {}},
      {Command::kHome, "home", {"wait"}},
      {Command::kTrialCut, "trial_cut", {"wait", "fz_n", "vs_cm_s", "samples", "record", "food"}},
      {Command::kSelectKnife, "select_knife", {"wait", "record", "dataset", "food", "label"}},
      {Command::kSwitchKnife, "switch_knife", {"wait"}},
      {Command::kCut,
       "cut",
       {"wait", "slices", "policy", "fz_n", "vs_cm_s", "record", "food", "model", "frozen",
        "peak_bound_n", "tune_slices"}},
      {Command::kStop, "stop", {}},
      {Command::kReset, "reset", {"protective_stop"}},
      {Command::kRecordStart, "record_start", {"path"}},
      {Command::kRecordStop, "record_stop", {}},
      {Command::kLoadFood, "load_food", {"food", "seed"}},
      {Command::kSimFault, "sim_fault", {"fault", "force_n"}},
      {Command::kShutdown, "shutdown", {}},
      {Command::kSaveModel, "save_model", {"path"}},
  }};
  return kSpecs;
}

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

struct Bad {
  const char* code;
  std::string msg;
};

double number(const json& j, const char* key, double lo, double hi, const char* unit) {
  const json& v = j.at(key);
  if (!v.is_number()) throw Bad{errc::kBadRequest, std::string(key) + " must be a number"};
  const double d = v.get<double>();
  if (!std::isfinite(d) || d < lo || d > hi) {
    throw Bad{errc::kOutOfRange, std::string(key) + " = " + v.dump() + ": allowed [" + fmt(lo) +
                                     ", " + fmt(hi) + "] " + unit};
  }
  return d;
}

int integer(const json& j, const char* key, int lo, int hi) {
  const json& v = j.at(key);
  if (!v.is_number_integer())
    throw Bad{errc::kBadRequest, std::string(key) + " must be an integer"};
  const auto d = v.get<std::int64_t>();
  if (d < lo || d > hi) {
    throw Bad{errc::kOutOfRange, std::string(key) + " = " + v.dump() + ": allowed " +
                                     std::to_string(lo) + ".." + std::to_string(hi)};
  }
  return static_cast<int>(d);
}

bool boolean(const json& j, const char* key) {
  const json& v = j.at(key);
  if (!v.is_boolean()) throw Bad{errc::kBadRequest, std::string(key) + " must be true or false"};
  return v.get<bool>();
}

std::string text(const json& j, const char* key, std::size_t max = 4096) {
  const json& v = j.at(key);
  if (!v.is_string()) throw Bad{errc::kBadRequest, std::string(key) + " must be a string"};
  auto s = v.get<std::string>();
  if (s.size() > max) {
    throw Bad{errc::kOutOfRange,
              std::string(key) + " is longer than " + std::to_string(max) + " characters"};
  }
  return s;
}

/// A file name inside a directory: no separators, no leading dot.
void plain_name(const std::string& s, const char* key) {
  if (s.empty() || s.find('/') != std::string::npos || s.front() == '.' ||
      s.find('\0') != std::string::npos) {
    throw Bad{errc::kBadRequest, std::string(key) + " = \"" + s +
                                     "\": a plain file name is expected (no '/', no leading '.')"};
  }
}

}  // namespace

std::string_view sim_fault_name(SimFault f) {
  for (const auto& e : kSimFaults)
    if (e.fault == f) return e.name;
  return "?";
}

std::string_view command_name(Command c) {
  for (const auto& s : specs())
    if (s.cmd == c) return s.name;
  return "?";
}

bool is_read_only(Command c) {
  return c == Command::kStatus || c == Command::kVersion || c == Command::kSubscribe;
}

bool is_motion(Command c) {
  return c == Command::kHome || c == Command::kTrialCut || c == Command::kSelectKnife ||
         c == Command::kSwitchKnife || c == Command::kCut;
}

ParseResult parse_request(std::string_view line, const common::ControlConfig& bounds) {
  ParseResult r;
  if (line.size() > kMaxRequestBytes) {
    r.error = {errc::kTooLong,
               "request of " + std::to_string(line.size()) + " bytes; at most " +
                   std::to_string(kMaxRequestBytes) + " per line",
               ""};
    return r;
  }
  json j;
  try {
    j = json::parse(line);
  } catch (const json::exception& e) {
    // Any malformed line: syntax, ill-formed UTF-8, a number beyond double (1e400). The parser's
    // message quotes the offending bytes: made printable before it goes into a reply.
    r.error = {errc::kParse, "not valid JSON: " + printable(e.what(), 300), ""};
    return r;
  }
  if (!j.is_object()) {
    r.error = {errc::kParse, "a request is a JSON object, e.g. {\"cmd\":\"status\"}", ""};
    return r;
  }
  Request q;
  if (j.contains("id")) q.id_json = j["id"].dump(-1, ' ', false, json::error_handler_t::replace);
  try {
    if (!j.contains("cmd")) throw Bad{errc::kBadRequest, "missing \"cmd\""};
    if (!j["cmd"].is_string()) throw Bad{errc::kBadRequest, "\"cmd\" must be a string"};
    const std::string name = j["cmd"].get<std::string>();
    const Spec* spec = nullptr;
    for (const auto& s : specs())
      if (s.name == name) spec = &s;
    if (spec == nullptr) {
      std::string all;
      for (const auto& s : specs()) all += (all.empty() ? "" : ", ") + std::string(s.name);
      throw Bad{errc::kBadRequest, "unknown command \"" + name + "\"; commands: " + all};
    }
    q.cmd = spec->cmd;
    for (const auto& [k, v] : j.items()) {
      (void)v;
      if (k == "cmd" || k == "id") continue;
      if (spec->fields.count(k) == 0) {
        std::string all;
        for (const auto& f : spec->fields) all += (all.empty() ? "" : ", ") + std::string(f);
        throw Bad{errc::kBadRequest, "unknown field \"" + k + "\" for " + name +
                                         (all.empty() ? " (it takes none)" : "; fields: " + all)};
      }
    }
    if (j.contains("wait")) q.wait = boolean(j, "wait");
    if (j.contains("record")) q.record = boolean(j, "record");
    if (j.contains("fz_n"))
      q.fz_n = number(j, "fz_n", bounds.target_force_min_n, bounds.target_force_max_n, "N");
    if (j.contains("vs_cm_s"))
      q.vs_cm_s = number(j, "vs_cm_s", 0.0, bounds.saw_speed_max_cm_s, "cm/s");
    if (j.contains("slices")) q.slices = integer(j, "slices", 1, 100);
    if (j.contains("samples")) q.samples = integer(j, "samples", 1, 1000);
    if (j.contains("policy")) {
      q.policy = text(j, "policy", 64);
      if (q.policy != "fixed" && q.policy != "ppo" && q.policy != "tuned") {
        throw Bad{errc::kBadRequest,
                  "policy = \"" + q.policy +
                      "\": \"fixed\" (constant set-points), \"ppo\" (the learned policy) or "
                      "\"tuned\" (constant set-points per slice, chosen by the few-trial tuner)"};
      }
    }
    if (j.contains("model")) {
      q.model = text(j, "model", 1024);
      if (q.model.empty() || q.model.find('\0') != std::string::npos)
        throw Bad{errc::kBadRequest, "model must name a file"};
    }
    if (j.contains("frozen")) q.frozen = boolean(j, "frozen");
    if (q.policy != "ppo" && (j.contains("model") || j.contains("frozen"))) {
      throw Bad{errc::kBadRequest, std::string(j.contains("model") ? "model" : "frozen") +
                                       " belongs to the learned policy: add \"policy\": \"ppo\""};
    }
    if (j.contains("peak_bound_n")) q.peak_bound_n = number(j, "peak_bound_n", 2.0, 200.0, "N");
    if (j.contains("tune_slices")) q.tune_slices = integer(j, "tune_slices", 1, 100);
    if (q.policy != "tuned" && (j.contains("peak_bound_n") || j.contains("tune_slices"))) {
      throw Bad{errc::kBadRequest,
                std::string(j.contains("peak_bound_n") ? "peak_bound_n" : "tune_slices") +
                    " belongs to the tuner: add \"policy\": \"tuned\""};
    }
    if (q.tune_slices && q.slices > 0 && *q.tune_slices > q.slices) {
      throw Bad{errc::kBadRequest, "tune_slices = " + std::to_string(*q.tune_slices) +
                                       " is more than slices = " + std::to_string(q.slices)};
    }
    if (j.contains("dataset")) {
      q.dataset = text(j, "dataset");
      plain_name(q.dataset, "dataset");
    }
    if (j.contains("food")) {
      q.food = text(j, "food", 64);
      for (char ch : q.food) {
        if (!((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_')) {
          throw Bad{errc::kBadRequest,
                    "food = \"" + q.food + "\": identifiers are lower case with underscores"};
        }
      }
    }
    if (j.contains("label")) {
      q.label = text(j, "label", 16);
      if (q.label != "fruit" && q.label != "serrated")
        throw Bad{errc::kBadRequest, "label = \"" + q.label + "\": \"fruit\" or \"serrated\""};
    }
    if (!q.dataset.empty() && (q.label.empty() || q.food.empty())) {
      throw Bad{errc::kBadRequest,
                "a dataset row needs the food and its true class: add \"food\" and \"label\""};
    }
    if (q.cmd == Command::kLoadFood && q.food.empty())
      throw Bad{errc::kBadRequest, "load_food needs \"food\""};
    if (j.contains("seed")) q.seed = static_cast<std::uint64_t>(integer(j, "seed", 0, 1 << 30));
    if (j.contains("fault")) {
      const std::string f = text(j, "fault", 64);
      for (const auto& e : kSimFaults)
        if (e.name == f) q.fault = e.fault;
      if (!q.fault) {
        std::string list;
        for (const auto& e : kSimFaults) list += (list.empty() ? "" : ", ") + std::string(e.name);
        throw Bad{errc::kBadRequest, "fault = \"" + f + "\": one of " + list};
      }
    }
    if (j.contains("force_n")) q.force_n = number(j, "force_n", -1000.0, 1000.0, "N");
    if (j.contains("protective_stop")) q.protective_stop = boolean(j, "protective_stop");
    if (q.cmd == Command::kSimFault && !q.fault)
      throw Bad{errc::kBadRequest, "sim_fault needs \"fault\""};
    if (j.contains("path")) {
      q.path = text(j, "path", 200);
      plain_name(q.path, "path");
    }
    if (q.cmd == Command::kSaveModel && q.path.empty())
      throw Bad{errc::kBadRequest, "save_model needs \"path\": a file name in paths.model_dir"};
  } catch (const Bad& b) {
    r.error = {b.code, b.msg, q.id_json};
    return r;
  }
  r.request = std::move(q);
  return r;
}

std::string error_reply(const ApiError& e) {
  json j{{"ok", false}, {"error", {{"code", e.code}, {"message", e.message}}}};
  if (!e.id_json.empty()) j["id"] = json::parse(e.id_json, nullptr, false);
  // Never throws on text that is not UTF-8: such bytes become U+FFFD.
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

bool is_stop_request(std::string_view line) {
  const json j = json::parse(line, nullptr, false);  // no exceptions: discarded on error
  return j.is_object() && j.contains("cmd") && j["cmd"] == "stop";
}

std::string printable(std::string_view b, std::size_t max) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  const std::size_t n = std::min(b.size(), max);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(b[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  if (b.size() > max) out += "...";
  return out;
}

}  // namespace robocut::daemon
