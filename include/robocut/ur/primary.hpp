// The UR primary interface (TCP 30001) as a codec: pure functions over bytes.
//
// The controller streams packages to every client: a big-endian int32 length (the whole package,
// header included), a uint8 type, then the body. robocut reads two kinds and skips the rest by
// their length:
//  - robot state (type 16, 10 Hz): sub-packages, skipped;
//  - robot messages (type 20): uint64 timestamp [us], int8 source, uint8 message type, then
//      text (0):              text to the end;
//      version (3):           uint8 name length, name, uint8 major, uint8 minor, int32 bugfix,
//                             int32 build, build date to the end;
//      error code (6):        int32 code, int32 argument, int32 report level, uint8 data type,
//                             uint32 data, text to the end (C210: the interface is read-only, the
//                             robot is in local control);
//      key (7):               int32 code, int32 argument, uint8 title length, title, text to the
//                             end (PROGRAM_XXX_STARTED / _STOPPED with the program's name);
//      runtime exception (10): int32 line, int32 column, text to the end (a syntax or runtime
//                             error of the program, e.g. "syntax_error_on_line:4:");
// Sources: UR's client library (primary_parser.h, robot_message/*.cpp) as read for
// docs/protocols.md. The simulator's primary server encodes with the same functions.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace robocut::ur::primary {

inline constexpr std::uint8_t kRobotState = 16;
inline constexpr std::uint8_t kRobotMessage = 20;

enum class MessageType : std::uint8_t {
  kText = 0,
  kVersion = 3,
  kErrorCode = 6,
  kKey = 7,
  kRuntimeException = 10,
};

/// Report levels of error-code messages (UR's client library, ReportLevel).
inline constexpr std::int32_t kLevelWarning = 2;
inline constexpr std::int32_t kLevelViolation = 3;
inline constexpr std::int32_t kLevelFault = 4;
inline constexpr std::int32_t kLevelDevelBase = 128;  ///< >= this: developer levels (ignored)
/// The error code a script sent to a read-only primary interface gets (local control).
inline constexpr std::int32_t kCodeLocalControl = 210;

/// One decoded robot message (the fields its type has; the rest stay empty).
struct Message {
  MessageType type = MessageType::kText;
  std::uint64_t timestamp_us = 0;
  std::int8_t source = 0;
  std::int32_t code = 0, argument = 0, level = 0;  ///< error code, key
  std::int32_t line = 0, column = 0;               ///< runtime exception
  std::string title;                               ///< key: PROGRAM_XXX_STARTED, ...
  std::string text;
  std::string project;                 ///< version
  std::uint8_t major = 0, minor = 0;   ///< version
  std::int32_t bugfix = 0, build = 0;  ///< version
};

/// Reassembles the stream into packages. A length below 5 or above kMaxPackage cannot be
/// resynchronised: error() turns true and the connection must be closed.
class Reassembler {
 public:
  static constexpr std::size_t kMaxPackage = 1 << 20;
  void feed(const std::uint8_t* p, std::size_t n);
  /// Next whole package (length and type included); false if none is complete.
  bool next(std::vector<std::uint8_t>& pkg);
  [[nodiscard]] bool error() const noexcept { return error_; }
  void reset() {
    buf_.clear();
    error_ = false;
  }

 private:
  std::vector<std::uint8_t> buf_;
  bool error_ = false;
};

/// Decode one whole package. True with `out` filled for a robot message of a type above; false
/// for other packages (state, other message types: skip them) or a malformed one (`malformed`
/// set then: a length that disagrees with the bytes, a string running past the end).
bool decode(std::span<const std::uint8_t> pkg, Message& out, bool& malformed);

// ---- encoders (the simulator's primary server, tests)
std::vector<std::uint8_t> encode_text(std::uint64_t t_us, const std::string& text);
std::vector<std::uint8_t> encode_version(std::uint64_t t_us, const std::string& project,
                                         std::uint8_t major, std::uint8_t minor,
                                         std::int32_t bugfix, std::int32_t build);
std::vector<std::uint8_t> encode_error_code(std::uint64_t t_us, std::int32_t code,
                                            std::int32_t argument, std::int32_t level,
                                            const std::string& text);
std::vector<std::uint8_t> encode_key(std::uint64_t t_us, const std::string& title,
                                     const std::string& text);
std::vector<std::uint8_t> encode_runtime_exception(std::uint64_t t_us, std::int32_t line,
                                                   std::int32_t column, const std::string& text);
/// A robot-state package with one robot-mode sub-package (mode, flags), as the 10 Hz stream.
std::vector<std::uint8_t> encode_robot_state(std::uint64_t t_us, std::uint8_t robot_mode,
                                             bool protective_stopped, bool program_running);

/// One line for logs and fault texts, e.g. "runtime exception at line 4, column 5:
/// syntax_error_on_line:4:".
std::string describe(const Message& m);

}  // namespace robocut::ur::primary
