// RTDE protocol v2 (UR e-Series, TCP 30004): package codec as pure functions over byte spans,
// big-endian, with stream reassembly. Encoders write into caller buffers; the data path (U
// packages) never allocates.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace robocut::ur::rtde {

enum class Type : std::uint8_t {
  kRequestProtocolVersion = 'V',
  kGetUrcontrolVersion = 'v',
  kTextMessage = 'M',
  kDataPackage = 'U',
  kSetupOutputs = 'O',
  kSetupInputs = 'I',
  kStart = 'S',
  kPause = 'P',
};
bool known_type(std::uint8_t t) noexcept;

inline constexpr std::size_t kHeaderSize = 3;
inline constexpr std::size_t kMaxPackage =
    4096;  ///< larger than any package this client sends or expects
inline constexpr std::size_t kMaxNames = 2048;  ///< the guide's limit on a names list

/// A decoded package: a view into the reassembly buffer, valid until the next feed/consume.
struct Package {
  Type type{};
  std::span<const std::uint8_t> payload;
};

// ---- field types ----
enum class FieldType : std::uint8_t {
  kBool,
  kUint8,
  kUint32,
  kUint64,
  kInt32,
  kDouble,
  kVector3d,
  kVector6d,
  kVector6Int32,
  kVector6Uint32,
  kNotFound,
  kInUse
};
/// "DOUBLE" -> kDouble ...; false for an unknown type name.
bool parse_field_type(std::string_view s, FieldType& out) noexcept;
const char* field_type_name(FieldType t) noexcept;
std::size_t field_size(FieldType t) noexcept;  ///< bytes on the wire (0 for markers)

// ---- encoders (return bytes written, 0 if `out` is too small) ----
std::size_t encode_request_protocol_version(std::uint16_t version,
                                            std::span<std::uint8_t> out) noexcept;
std::size_t encode_get_urcontrol_version(std::span<std::uint8_t> out) noexcept;
std::size_t encode_setup_outputs(double frequency_hz, std::string_view names,
                                 std::span<std::uint8_t> out) noexcept;
std::size_t encode_setup_inputs(std::string_view names, std::span<std::uint8_t> out) noexcept;
std::size_t encode_start(std::span<std::uint8_t> out) noexcept;
std::size_t encode_pause(std::span<std::uint8_t> out) noexcept;
/// U package: recipe id, then `data` (already packed in recipe order).
std::size_t encode_data_package(std::uint8_t recipe_id, std::span<const std::uint8_t> data,
                                std::span<std::uint8_t> out) noexcept;
std::size_t encode_text_message(std::string_view msg, std::string_view source, std::uint8_t level,
                                std::span<std::uint8_t> out) noexcept;
// Replies (the controller's side, used by the simulator).
std::size_t encode_accepted(Type t, bool accepted, std::span<std::uint8_t> out) noexcept;
std::size_t encode_urcontrol_version(const std::uint32_t v[4],
                                     std::span<std::uint8_t> out) noexcept;
std::size_t encode_setup_reply(Type t, std::uint8_t recipe_id, std::string_view types,
                               std::span<std::uint8_t> out) noexcept;

// ---- decoders of payloads ----
bool decode_accepted(const Package& p, bool& accepted) noexcept;  ///< V, S, P replies
bool decode_urcontrol_version(const Package& p, std::uint32_t v[4]) noexcept;
/// O/I reply: recipe id and the type names (comma-separated).
bool decode_setup_reply(const Package& p, std::uint8_t& id, std::string_view& types) noexcept;
bool decode_text_message(const Package& p, std::string_view& msg, std::string_view& source,
                         std::uint8_t& level) noexcept;
/// O request (simulator side): frequency and names.
bool decode_setup_outputs_request(const Package& p, double& freq, std::string_view& names) noexcept;
bool decode_request_protocol_version(const Package& p, std::uint16_t& v) noexcept;

// ---- big-endian field access ----
void put_u32(std::uint8_t* p, std::uint32_t v) noexcept;
void put_u64(std::uint8_t* p, std::uint64_t v) noexcept;
void put_f64(std::uint8_t* p, double v) noexcept;
std::uint32_t get_u32(const std::uint8_t* p) noexcept;
std::uint64_t get_u64(const std::uint8_t* p) noexcept;
double get_f64(const std::uint8_t* p) noexcept;

/// Split a names list: commas, trimmed of spaces and CR/LF, empty names dropped (clients send a
/// trailing comma or CRLF).
std::vector<std::string> split_names(std::string_view names);

/// Reassembles packages from a byte stream: a package split over reads, several in one read.
/// Fixed buffer, no allocation after construction.
class Reassembler {
 public:
  enum class Error { kNone, kTooShort, kTooLarge, kUnknownType, kOverflow };
  /// Append bytes; kOverflow if they do not fit (the stream is then unusable: reconnect).
  Error feed(std::span<const std::uint8_t> bytes) noexcept;
  /// The next complete package, if any. A malformed header poisons the stream (error returned).
  bool next(Package& out, Error& err) noexcept;
  void reset() noexcept { begin_ = end_ = 0; }
  [[nodiscard]] std::size_t buffered() const noexcept { return end_ - begin_; }
  /// Where to read into, and how much room there is (for recv() straight into the buffer).
  std::span<std::uint8_t> write_area() noexcept;
  void commit(std::size_t n) noexcept { end_ += n; }

 private:
  void compact() noexcept;
  std::array<std::uint8_t, 64 * 1024> buf_{};
  std::size_t begin_ = 0, end_ = 0;
};

const char* to_string(Reassembler::Error e) noexcept;

}  // namespace robocut::ur::rtde
