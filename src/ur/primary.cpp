#include "robocut/ur/primary.hpp"

#include <cstring>

#include "robocut/ur/rtde_codec.hpp"

namespace robocut::ur::primary {

namespace {

using rtde::get_u32;
using rtde::get_u64;

/// Reads big-endian fields from a package body; any read past the end sets `bad`.
struct Cursor {
  const std::uint8_t* p;
  std::size_t n;
  std::size_t off = 0;
  bool bad = false;
  bool need(std::size_t k) {
    if (off + k > n) bad = true;
    return !bad;
  }
  std::uint8_t u8() { return need(1) ? p[off++] : 0; }
  std::int32_t i32() {
    if (!need(4)) return 0;
    const auto v = static_cast<std::int32_t>(get_u32(p + off));
    off += 4;
    return v;
  }
  std::uint64_t u64() {
    if (!need(8)) return 0;
    const auto v = get_u64(p + off);
    off += 8;
    return v;
  }
  std::string str(std::size_t k) {
    if (!need(k)) return {};
    std::string s(reinterpret_cast<const char*>(p + off), k);
    off += k;
    return s;
  }
  std::string rest() { return str(n - off); }
};

struct Writer {
  std::vector<std::uint8_t> b{0, 0, 0, 0};
  void u8(std::uint8_t v) { b.push_back(v); }
  void i32(std::int32_t v) {
    std::uint8_t t[4];
    rtde::put_u32(t, static_cast<std::uint32_t>(v));
    b.insert(b.end(), t, t + 4);
  }
  void u64(std::uint64_t v) {
    std::uint8_t t[8];
    rtde::put_u64(t, v);
    b.insert(b.end(), t, t + 8);
  }
  void f64(double v) {
    std::uint8_t t[8];
    rtde::put_f64(t, v);
    b.insert(b.end(), t, t + 8);
  }
  void str(const std::string& s) { b.insert(b.end(), s.begin(), s.end()); }
  std::vector<std::uint8_t> done() {
    rtde::put_u32(b.data(), static_cast<std::uint32_t>(b.size()));
    return std::move(b);
  }
};

Writer message(std::uint64_t t_us, MessageType type) {
  Writer w;
  w.u8(kRobotMessage);
  w.u64(t_us);
  w.u8(static_cast<std::uint8_t>(-2));  // source: the controller
  w.u8(static_cast<std::uint8_t>(type));
  return w;
}

}  // namespace

void Reassembler::feed(const std::uint8_t* p, std::size_t n) { buf_.insert(buf_.end(), p, p + n); }

bool Reassembler::next(std::vector<std::uint8_t>& pkg) {
  if (error_ || buf_.size() < 4) return false;
  const std::uint32_t len = get_u32(buf_.data());
  if (len < 5 || len > kMaxPackage) {
    error_ = true;
    return false;
  }
  if (buf_.size() < len) return false;
  pkg.assign(buf_.begin(), buf_.begin() + len);
  buf_.erase(buf_.begin(), buf_.begin() + len);
  return true;
}

bool decode(std::span<const std::uint8_t> pkg, Message& out, bool& malformed) {
  malformed = false;
  if (pkg.size() < 5 || get_u32(pkg.data()) != pkg.size()) {
    malformed = true;
    return false;
  }
  if (pkg[4] != kRobotMessage) return false;
  Cursor c{pkg.data() + 5, pkg.size() - 5};
  Message m;
  m.timestamp_us = c.u64();
  m.source = static_cast<std::int8_t>(c.u8());
  const std::uint8_t type = c.u8();
  if (c.bad) {
    malformed = true;
    return false;
  }
  switch (type) {
    case static_cast<std::uint8_t>(MessageType::kText):
      m.text = c.rest();
      break;
    case static_cast<std::uint8_t>(MessageType::kVersion):
      m.project = c.str(c.u8());
      m.major = c.u8();
      m.minor = c.u8();
      m.bugfix = c.i32();
      m.build = c.i32();
      m.text = c.rest();
      break;
    case static_cast<std::uint8_t>(MessageType::kErrorCode):
      m.code = c.i32();
      m.argument = c.i32();
      m.level = c.i32();
      (void)c.u8();   // data type
      (void)c.i32();  // data
      m.text = c.rest();
      break;
    case static_cast<std::uint8_t>(MessageType::kKey):
      m.code = c.i32();
      m.argument = c.i32();
      m.title = c.str(c.u8());
      m.text = c.rest();
      break;
    case static_cast<std::uint8_t>(MessageType::kRuntimeException):
      m.line = c.i32();
      m.column = c.i32();
      m.text = c.rest();
      break;
    default:
      return false;  // popups, labels, safety-mode messages: not needed
  }
  if (c.bad) {
    malformed = true;
    return false;
  }
  m.type = static_cast<MessageType>(type);
  out = std::move(m);
  return true;
}

std::vector<std::uint8_t> encode_text(std::uint64_t t_us, const std::string& text) {
  Writer w = message(t_us, MessageType::kText);
  w.str(text);
  return w.done();
}

std::vector<std::uint8_t> encode_version(std::uint64_t t_us, const std::string& project,
                                         std::uint8_t major, std::uint8_t minor,
                                         std::int32_t bugfix, std::int32_t build) {
  Writer w = message(t_us, MessageType::kVersion);
  w.u8(static_cast<std::uint8_t>(project.size()));
  w.str(project);
  w.u8(major);
  w.u8(minor);
  w.i32(bugfix);
  w.i32(build);
  w.str("15-12-2026, 07:00:00");
  return w.done();
}

std::vector<std::uint8_t> encode_error_code(std::uint64_t t_us, std::int32_t code,
                                            std::int32_t argument, std::int32_t level,
                                            const std::string& text) {
  Writer w = message(t_us, MessageType::kErrorCode);
  w.i32(code);
  w.i32(argument);
  w.i32(level);
  w.u8(0);
  w.i32(0);
  w.str(text);
  return w.done();
}

std::vector<std::uint8_t> encode_key(std::uint64_t t_us, const std::string& title,
                                     const std::string& text) {
  Writer w = message(t_us, MessageType::kKey);
  w.i32(0);
  w.i32(0);
  w.u8(static_cast<std::uint8_t>(title.size()));
  w.str(title);
  w.str(text);
  return w.done();
}

std::vector<std::uint8_t> encode_runtime_exception(std::uint64_t t_us, std::int32_t line,
                                                   std::int32_t column, const std::string& text) {
  Writer w = message(t_us, MessageType::kRuntimeException);
  w.i32(line);
  w.i32(column);
  w.str(text);
  return w.done();
}

std::vector<std::uint8_t> encode_robot_state(std::uint64_t t_us, std::uint8_t robot_mode,
                                             bool protective_stopped, bool program_running) {
  Writer w;
  w.u8(kRobotState);
  // Robot mode data (sub-package type 0): length, type, timestamp, seven flags, mode, control
  // mode, target speed fraction, speed scaling, target speed fraction limit.
  const std::size_t at = w.b.size();
  w.i32(0);
  w.u8(0);
  w.u64(t_us);
  w.u8(1);                        // physical robot connected
  w.u8(1);                        // real robot enabled
  w.u8(robot_mode >= 4 ? 1 : 0);  // robot power on
  w.u8(0);                        // emergency stopped
  w.u8(protective_stopped ? 1 : 0);
  w.u8(program_running ? 1 : 0);
  w.u8(0);  // program paused
  w.u8(robot_mode);
  w.u8(0);  // control mode: position
  w.f64(1.0);
  w.f64(1.0);
  w.f64(1.0);
  rtde::put_u32(w.b.data() + at, static_cast<std::uint32_t>(w.b.size() - at));
  return w.done();
}

std::string describe(const Message& m) {
  switch (m.type) {
    case MessageType::kRuntimeException:
      return "runtime exception at line " + std::to_string(m.line) + ", column " +
             std::to_string(m.column) + ": " + m.text;
    case MessageType::kErrorCode:
      return "C" + std::to_string(m.code) + "A" + std::to_string(m.argument) + " (level " +
             std::to_string(m.level) + ")" + (m.text.empty() ? "" : ": " + m.text);
    case MessageType::kKey:
      return m.title + " " + m.text;
    case MessageType::kVersion:
      return "controller " + m.project + " " + std::to_string(m.major) + "." +
             std::to_string(m.minor) + "." + std::to_string(m.bugfix) + "." +
             std::to_string(m.build);
    case MessageType::kText:
      return m.text;
  }
  return m.text;
}

}  // namespace robocut::ur::primary
