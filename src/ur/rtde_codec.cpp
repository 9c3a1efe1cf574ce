#include "robocut/ur/rtde_codec.hpp"

#include <cstring>

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
              "the RTDE codec assumes a little-endian host");

namespace robocut::ur::rtde {

namespace {
inline void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v >> 8);
  p[1] = static_cast<std::uint8_t>(v);
}
inline std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}

std::size_t header(Type t, std::size_t size, std::span<std::uint8_t> out) noexcept {
  if (size > out.size() || size > 0xFFFF) return 0;
  put_u16(out.data(), static_cast<std::uint16_t>(size));
  out[2] = static_cast<std::uint8_t>(t);
  return size;
}

struct TypeName {
  FieldType t;
  const char* name;
  std::size_t size;
};
constexpr TypeName kTypes[] = {
    {FieldType::kBool, "BOOL", 1},
    {FieldType::kUint8, "UINT8", 1},
    {FieldType::kUint32, "UINT32", 4},
    {FieldType::kUint64, "UINT64", 8},
    {FieldType::kInt32, "INT32", 4},
    {FieldType::kDouble, "DOUBLE", 8},
    {FieldType::kVector3d, "VECTOR3D", 24},
    {FieldType::kVector6d, "VECTOR6D", 48},
    {FieldType::kVector6Int32, "VECTOR6INT32", 24},
    {FieldType::kVector6Uint32, "VECTOR6UINT32", 24},
    {FieldType::kNotFound, "NOT_FOUND", 0},
    {FieldType::kInUse, "IN_USE", 0},
};
}  // namespace

bool known_type(std::uint8_t t) noexcept {
  switch (t) {
    case 'V':
    case 'v':
    case 'M':
    case 'U':
    case 'O':
    case 'I':
    case 'S':
    case 'P':
      return true;
    default:
      return false;
  }
}

bool parse_field_type(std::string_view s, FieldType& out) noexcept {
  for (const auto& t : kTypes) {
    if (s == t.name) {
      out = t.t;
      return true;
    }
  }
  return false;
}
const char* field_type_name(FieldType t) noexcept { return kTypes[static_cast<int>(t)].name; }
std::size_t field_size(FieldType t) noexcept { return kTypes[static_cast<int>(t)].size; }

void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (24 - 8 * i));
}
void put_u64(std::uint8_t* p, std::uint64_t v) noexcept {
  v = __builtin_bswap64(v);
  std::memcpy(p, &v, 8);
}
void put_f64(std::uint8_t* p, double v) noexcept {
  std::uint64_t u;
  std::memcpy(&u, &v, 8);
  put_u64(p, u);
}
std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return __builtin_bswap32(v);  // big-endian on the wire, little-endian host (x86-64, arm64)
}
std::uint64_t get_u64(const std::uint8_t* p) noexcept {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  return __builtin_bswap64(v);
}
double get_f64(const std::uint8_t* p) noexcept {
  const std::uint64_t u = get_u64(p);
  double d;
  std::memcpy(&d, &u, 8);
  return d;
}

std::size_t encode_request_protocol_version(std::uint16_t v, std::span<std::uint8_t> out) noexcept {
  if (header(Type::kRequestProtocolVersion, 5, out) == 0) return 0;
  put_u16(out.data() + 3, v);
  return 5;
}
std::size_t encode_get_urcontrol_version(std::span<std::uint8_t> out) noexcept {
  return header(Type::kGetUrcontrolVersion, 3, out);
}
std::size_t encode_start(std::span<std::uint8_t> out) noexcept {
  return header(Type::kStart, 3, out);
}
std::size_t encode_pause(std::span<std::uint8_t> out) noexcept {
  return header(Type::kPause, 3, out);
}

std::size_t encode_setup_outputs(double f, std::string_view names,
                                 std::span<std::uint8_t> out) noexcept {
  if (names.size() > kMaxNames) return 0;
  const std::size_t n = 3 + 8 + names.size();
  if (header(Type::kSetupOutputs, n, out) == 0) return 0;
  put_f64(out.data() + 3, f);
  std::memcpy(out.data() + 11, names.data(), names.size());
  return n;
}

std::size_t encode_setup_inputs(std::string_view names, std::span<std::uint8_t> out) noexcept {
  if (names.size() > kMaxNames) return 0;
  const std::size_t n = 3 + names.size();
  if (header(Type::kSetupInputs, n, out) == 0) return 0;
  std::memcpy(out.data() + 3, names.data(), names.size());
  return n;
}

std::size_t encode_data_package(std::uint8_t id, std::span<const std::uint8_t> data,
                                std::span<std::uint8_t> out) noexcept {
  const std::size_t n = 4 + data.size();
  if (header(Type::kDataPackage, n, out) == 0) return 0;
  out[3] = id;
  if (!data.empty()) std::memcpy(out.data() + 4, data.data(), data.size());
  return n;
}

std::size_t encode_text_message(std::string_view msg, std::string_view src, std::uint8_t level,
                                std::span<std::uint8_t> out) noexcept {
  if (msg.size() > 255 || src.size() > 255) return 0;
  const std::size_t n = 3 + 1 + msg.size() + 1 + src.size() + 1;
  if (header(Type::kTextMessage, n, out) == 0) return 0;
  std::size_t o = 3;
  out[o++] = static_cast<std::uint8_t>(msg.size());
  std::memcpy(out.data() + o, msg.data(), msg.size());
  o += msg.size();
  out[o++] = static_cast<std::uint8_t>(src.size());
  std::memcpy(out.data() + o, src.data(), src.size());
  o += src.size();
  out[o] = level;
  return n;
}

std::size_t encode_accepted(Type t, bool accepted, std::span<std::uint8_t> out) noexcept {
  if (header(t, 4, out) == 0) return 0;
  out[3] = accepted ? 1 : 0;
  return 4;
}

std::size_t encode_urcontrol_version(const std::uint32_t v[4],
                                     std::span<std::uint8_t> out) noexcept {
  if (header(Type::kGetUrcontrolVersion, 19, out) == 0) return 0;
  for (int i = 0; i < 4; ++i) put_u32(out.data() + 3 + 4 * i, v[i]);
  return 19;
}

std::size_t encode_setup_reply(Type t, std::uint8_t id, std::string_view types,
                               std::span<std::uint8_t> out) noexcept {
  const std::size_t n = 4 + types.size();
  if (header(t, n, out) == 0) return 0;
  out[3] = id;
  std::memcpy(out.data() + 4, types.data(), types.size());
  return n;
}

bool decode_accepted(const Package& p, bool& a) noexcept {
  if (p.payload.size() != 1) return false;
  a = p.payload[0] != 0;
  return true;
}
bool decode_urcontrol_version(const Package& p, std::uint32_t v[4]) noexcept {
  if (p.type != Type::kGetUrcontrolVersion || p.payload.size() != 16) return false;
  for (int i = 0; i < 4; ++i) v[i] = get_u32(p.payload.data() + 4 * i);
  return true;
}
bool decode_setup_reply(const Package& p, std::uint8_t& id, std::string_view& types) noexcept {
  if (p.payload.empty()) return false;
  id = p.payload[0];
  types =
      std::string_view(reinterpret_cast<const char*>(p.payload.data() + 1), p.payload.size() - 1);
  return true;
}
bool decode_text_message(const Package& p, std::string_view& msg, std::string_view& src,
                         std::uint8_t& level) noexcept {
  const auto& b = p.payload;
  if (b.size() < 3) return false;
  const std::size_t ml = b[0];
  if (1 + ml + 1 > b.size()) return false;
  const std::size_t sl = b[1 + ml];
  if (1 + ml + 1 + sl + 1 != b.size()) return false;
  msg = std::string_view(reinterpret_cast<const char*>(b.data() + 1), ml);
  src = std::string_view(reinterpret_cast<const char*>(b.data() + 2 + ml), sl);
  level = b[2 + ml + sl];
  return true;
}
bool decode_setup_outputs_request(const Package& p, double& f, std::string_view& names) noexcept {
  if (p.payload.size() < 8) return false;
  f = get_f64(p.payload.data());
  names =
      std::string_view(reinterpret_cast<const char*>(p.payload.data() + 8), p.payload.size() - 8);
  return true;
}
bool decode_request_protocol_version(const Package& p, std::uint16_t& v) noexcept {
  if (p.payload.size() != 2) return false;
  v = get_u16(p.payload.data());
  return true;
}

std::vector<std::string> split_names(std::string_view names) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i <= names.size()) {
    const std::size_t j = names.find(',', i);
    std::string_view item =
        names.substr(i, j == std::string_view::npos ? std::string_view::npos : j - i);
    while (!item.empty() && (item.front() == ' ' || item.front() == '\r' || item.front() == '\n' ||
                             item.front() == '\t'))
      item.remove_prefix(1);
    while (!item.empty() && (item.back() == ' ' || item.back() == '\r' || item.back() == '\n' ||
                             item.back() == '\t'))
      item.remove_suffix(1);
    if (!item.empty()) out.emplace_back(item);
    if (j == std::string_view::npos) break;
    i = j + 1;
  }
  return out;
}

// ---- reassembly ----

void Reassembler::compact() noexcept {
  if (begin_ == 0) return;
  const std::size_t n = end_ - begin_;
  if (n > 0) std::memmove(buf_.data(), buf_.data() + begin_, n);
  begin_ = 0;
  end_ = n;
}

std::span<std::uint8_t> Reassembler::write_area() noexcept {
  if (buf_.size() - end_ < kMaxPackage) compact();
  return {buf_.data() + end_, buf_.size() - end_};
}

Reassembler::Error Reassembler::feed(std::span<const std::uint8_t> bytes) noexcept {
  auto area = write_area();
  if (bytes.size() > area.size()) return Error::kOverflow;
  std::memcpy(area.data(), bytes.data(), bytes.size());
  end_ += bytes.size();
  return Error::kNone;
}

bool Reassembler::next(Package& out, Error& err) noexcept {
  err = Error::kNone;
  const std::size_t avail = end_ - begin_;
  if (avail < kHeaderSize) return false;
  const std::uint8_t* h = buf_.data() + begin_;
  const std::uint16_t size = get_u16(h);
  if (size < kHeaderSize) {
    err = Error::kTooShort;
    return false;
  }
  if (size > kMaxPackage) {
    err = Error::kTooLarge;
    return false;
  }
  if (!known_type(h[2])) {
    err = Error::kUnknownType;
    return false;
  }
  if (avail < size) return false;  // wait for the rest
  out.type = static_cast<Type>(h[2]);
  out.payload = {h + kHeaderSize, static_cast<std::size_t>(size - kHeaderSize)};
  begin_ += size;
  if (begin_ == end_) begin_ = end_ = 0;
  return true;
}

const char* to_string(Reassembler::Error e) noexcept {
  switch (e) {
    case Reassembler::Error::kNone:
      return "none";
    case Reassembler::Error::kTooShort:
      return "package size below the 3-byte header";
    case Reassembler::Error::kTooLarge:
      return "package larger than 4096 bytes";
    case Reassembler::Error::kUnknownType:
      return "unknown package type";
    case Reassembler::Error::kOverflow:
      return "receive buffer overflow";
  }
  return "?";
}

}  // namespace robocut::ur::rtde
