#include "robocut/ur/robot_state.hpp"

#include <cstring>
#include <string_view>

#include "robocut/common/error.hpp"
#include "robocut/ur/register_map.hpp"

namespace robocut::ur {

const std::vector<std::string>& default_output_fields() {
  static const std::vector<std::string> kF = [] {
    std::vector<std::string> f{"timestamp",
                               "actual_TCP_pose",
                               "actual_TCP_speed",
                               "actual_q",
                               "tcp_offset",
                               "robot_mode",
                               "safety_mode",
                               "safety_status_bits",
                               "robot_status_bits",
                               "runtime_state",
                               "actual_digital_input_bits",
                               "input_int_register_" + std::to_string(regs::kSessionToken)};
    for (int i = 0; i < 4; ++i) f.push_back("output_int_register_" + std::to_string(24 + i));
    for (int i = 0; i < 4; ++i) f.push_back("output_double_register_" + std::to_string(24 + i));
    return f;
  }();
  return kF;
}

std::string default_output_types() {
  std::string t;
  for (const auto& f : default_output_fields()) {
    rtde::FieldType ft = rtde::FieldType::kNotFound;
    if (f == "timestamp" || f.rfind("output_double_register_", 0) == 0) {
      ft = rtde::FieldType::kDouble;
    } else if (f == "actual_TCP_pose" || f == "actual_TCP_speed" || f == "actual_q" ||
               f == "tcp_offset") {
      ft = rtde::FieldType::kVector6d;
    } else if (f == "robot_mode" || f == "safety_mode" || f.rfind("output_int_register_", 0) == 0 ||
               f.rfind("input_int_register_", 0) == 0) {
      ft = rtde::FieldType::kInt32;
    } else if (f == "safety_status_bits" || f == "robot_status_bits" || f == "runtime_state") {
      ft = rtde::FieldType::kUint32;
    } else if (f == "actual_digital_input_bits") {
      ft = rtde::FieldType::kUint64;
    }
    t += (t.empty() ? "" : ",") + std::string(rtde::field_type_name(ft));
  }
  return t;
}

const std::vector<std::string>& command_input_fields() {
  static const std::vector<std::string> kF = [] {
    std::vector<std::string> f{"input_int_register_" + std::to_string(regs::kCommand),
                               "input_int_register_" + std::to_string(regs::kCommandSeq),
                               "input_int_register_" + std::to_string(regs::kSessionToken)};
    for (int i = 0; i < regs::kParamCount; ++i)
      f.push_back("input_double_register_" + std::to_string(regs::kParam0 + i));
    return f;
  }();
  return kF;
}

Recipe Recipe::from_reply(const std::vector<std::string>& names, std::string_view types,
                          std::uint8_t id, bool inputs) {
  const auto t = rtde::split_names(types);
  if (t.size() != names.size()) {
    throw FormatError("RTDE setup reply lists " + std::to_string(t.size()) + " types for " +
                      std::to_string(names.size()) + " requested fields");
  }
  Recipe r;
  r.id = id;
  for (std::size_t i = 0; i < names.size(); ++i) {
    rtde::FieldType ft;
    if (!rtde::parse_field_type(t[i], ft))
      throw FormatError("RTDE setup reply: unknown type '" + t[i] + "' for " + names[i]);
    if (ft == rtde::FieldType::kNotFound) {
      throw FormatError(
          "RTDE " + std::string(inputs ? "input" : "output") + " field '" + names[i] +
          "' is NOT_FOUND: the controller does not know it (misspelt, or newer than its "
          "software version)");
    }
    if (ft == rtde::FieldType::kInUse) {
      throw FormatError(
          "RTDE input field '" + names[i] +
          "' is IN_USE: another RTDE client or a fieldbus (EtherNet/IP adapter, PROFINET, "
          "MODBUS) controls it; disable that or move robocut's registers");
    }
    r.fields.push_back({names[i], ft, r.bytes});
    r.bytes += rtde::field_size(ft);
  }
  if (id == 0) throw FormatError("RTDE recipe refused (recipe id 0)");
  return r;
}

namespace {

using Apply = void (*)(RobotState&, const std::uint8_t*, int);
void a_timestamp(RobotState& s, const std::uint8_t* p, int) { s.timestamp = rtde::get_f64(p); }
void a_pose(RobotState& s, const std::uint8_t* p, int) {
  for (int i = 0; i < 6; ++i) s.tcp_pose[i] = rtde::get_f64(p + 8 * i);
}
void a_speed(RobotState& s, const std::uint8_t* p, int) {
  for (int i = 0; i < 6; ++i) s.tcp_speed[i] = rtde::get_f64(p + 8 * i);
}
void a_q(RobotState& s, const std::uint8_t* p, int) {
  for (int i = 0; i < 6; ++i) s.q[i] = rtde::get_f64(p + 8 * i);
}
void a_robot_mode(RobotState& s, const std::uint8_t* p, int) {
  s.robot_mode = static_cast<std::int32_t>(rtde::get_u32(p));
}
void a_safety_mode(RobotState& s, const std::uint8_t* p, int) {
  s.safety_mode = static_cast<std::int32_t>(rtde::get_u32(p));
}
void a_safety_bits(RobotState& s, const std::uint8_t* p, int) {
  s.safety_status_bits = rtde::get_u32(p);
}
void a_robot_bits(RobotState& s, const std::uint8_t* p, int) {
  s.robot_status_bits = rtde::get_u32(p);
}
void a_runtime(RobotState& s, const std::uint8_t* p, int) { s.runtime_state = rtde::get_u32(p); }
void a_out_int(RobotState& s, const std::uint8_t* p, int i) {
  s.out_int[i] = static_cast<std::int32_t>(rtde::get_u32(p));
}
void a_out_double(RobotState& s, const std::uint8_t* p, int i) {
  s.out_double[i] = rtde::get_f64(p);
}
void a_in_token(RobotState& s, const std::uint8_t* p, int) {
  s.in_token = static_cast<std::int32_t>(rtde::get_u32(p));
}
void a_tcp_offset(RobotState& s, const std::uint8_t* p, int) {
  for (int i = 0; i < 6; ++i) s.tcp_offset[i] = rtde::get_f64(p + 8 * i);
}
void a_digital_in(RobotState& s, const std::uint8_t* p, int) { s.digital_in = rtde::get_u64(p); }

Apply lookup(const std::string& name, int& index) {
  index = 0;
  if (name == "timestamp") return a_timestamp;
  if (name == "actual_TCP_pose") return a_pose;
  if (name == "actual_TCP_speed") return a_speed;
  if (name == "actual_q") return a_q;
  if (name == "tcp_offset") return a_tcp_offset;
  if (name == "robot_mode") return a_robot_mode;
  if (name == "safety_mode") return a_safety_mode;
  if (name == "safety_status_bits") return a_safety_bits;
  if (name == "robot_status_bits") return a_robot_bits;
  if (name == "runtime_state") return a_runtime;
  if (name == "actual_digital_input_bits") return a_digital_in;
  if (name == "input_int_register_" + std::to_string(regs::kSessionToken)) return a_in_token;
  for (const auto& [prefix, fn] :
       {std::pair<std::string_view, Apply>{"output_int_register_", a_out_int},
        std::pair<std::string_view, Apply>{"output_double_register_", a_out_double}}) {
    if (name.rfind(prefix, 0) == 0) {
      const int reg = std::stoi(name.substr(prefix.size()));
      if (reg >= 24 && reg < 32) {
        index = reg - 24;
        return fn;
      }
    }
  }
  return nullptr;  // a field robocut does not keep: skipped
}

}  // namespace

StateDecoder::StateDecoder(const Recipe& r) : bytes_(r.bytes) {
  for (const auto& f : r.fields) {
    int idx = 0;
    if (Apply a = lookup(f.name, idx)) b_.push_back({f.offset, a, idx});
  }
}

bool StateDecoder::rt_decode(std::span<const std::uint8_t> data, RobotState& s) const noexcept {
  if (data.size() != bytes_) return false;
  for (const auto& b : b_) b.apply(s, data.data() + b.offset, b.index);
  return true;
}

CommandEncoder::CommandEncoder(const Recipe& r) : id_(r.id), buf_(4 + r.bytes) {
  if (r.fields.size() != command_input_fields().size())
    throw FormatError("command recipe has the wrong fields");
}

std::span<const std::uint8_t> CommandEncoder::rt_encode(std::int32_t cmd, std::int32_t seq,
                                                        std::int32_t token,
                                                        const double params[8]) noexcept {
  std::uint8_t data[4 + 4 + 4 + 8 * 8];
  rtde::put_u32(data, static_cast<std::uint32_t>(cmd));
  rtde::put_u32(data + 4, static_cast<std::uint32_t>(seq));
  rtde::put_u32(data + 8, static_cast<std::uint32_t>(token));
  for (int i = 0; i < 8; ++i) rtde::put_f64(data + 12 + 8 * i, params[i]);
  const std::size_t n = rtde::encode_data_package(id_, {data, sizeof data}, buf_);
  return {buf_.data(), n};
}

}  // namespace robocut::ur
