// Robot state decoded from RTDE data packages, and the recipe machinery behind it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "robocut/ur/rtde_codec.hpp"

namespace robocut::ur {

/// Trivially copyable: crosses threads through a LatestSlot.
struct RobotState {
  double timestamp = 0;       ///< controller time [s]
  double tcp_pose[6] = {};    ///< actual_TCP_pose (x y z [m], rotation vector [rad])
  double tcp_speed[6] = {};   ///< actual_TCP_speed
  double q[6] = {};           ///< actual_q [rad]
  double tcp_offset[6] = {};  ///< tcp_offset: the TCP in the flange frame (x y z, rotation vector)
  std::int32_t robot_mode = -1;  ///< -1 NO_CONTROLLER ... 7 RUNNING
  std::int32_t safety_mode = 0;  ///< 1 NORMAL, 3 PROTECTIVE_STOP, ...
  std::uint32_t safety_status_bits = 0;
  std::uint32_t robot_status_bits = 0;  ///< bit 1: program running
  std::uint32_t runtime_state = 0;      ///< 2 PLAYING
  std::int32_t out_int[8] = {};         ///< output_int_register_24..31
  std::int32_t in_token = 0;            ///< input_int_register_26 as the controller holds it
  std::uint64_t digital_in = 0;         ///< actual_digital_input_bits
  double out_double[8] = {};            ///< output_double_register_24..31
  std::int64_t received_ns = 0;         ///< host monotonic time of arrival
  std::uint64_t packages = 0;           ///< data packages received on this connection
};

inline constexpr std::int32_t kRobotModeRunning = 7;
inline constexpr std::int32_t kSafetyNormal = 1;
inline constexpr std::int32_t kSafetyProtectiveStop = 3;

/// The output fields robocutd subscribes to, in recipe order.
const std::vector<std::string>& default_output_fields();
/// The types a controller answers for default_output_fields(), comma-separated in order (what a
/// UR controller's RTDE setup reply says; for tests, fuzzers and benchmarks).
std::string default_output_types();
/// The input fields of robocutd's command recipe (register map).
const std::vector<std::string>& command_input_fields();

/// One field of a recipe: where it sits in a data package.
struct RecipeField {
  std::string name;
  rtde::FieldType type;
  std::size_t offset;  ///< within the payload after the recipe id
};

class Recipe {
 public:
  std::uint8_t id = 0;
  std::vector<RecipeField> fields;
  std::size_t bytes = 0;  ///< payload size after the recipe id
  /// Build from the requested names and the controller's types reply. Throws ProtocolError...
  /// (robocut::FormatError) naming a NOT_FOUND or IN_USE field and the likely cause.
  static Recipe from_reply(const std::vector<std::string>& names, std::string_view types,
                           std::uint8_t id, bool inputs);
};

/// Precomputed decoder of a data package into RobotState for one output recipe.
class StateDecoder {
 public:
  explicit StateDecoder(const Recipe& r);
  /// Decode the payload after the recipe id. False if the size does not match. RT-safe.
  bool rt_decode(std::span<const std::uint8_t> data, RobotState& s) const noexcept;
  [[nodiscard]] std::size_t bytes() const noexcept { return bytes_; }

 private:
  struct Binding {
    std::size_t offset;
    void (*apply)(RobotState&, const std::uint8_t*, int);
    int index;
  };
  std::vector<Binding> b_;
  std::size_t bytes_;
};

/// Packs command inputs (register map) into a preallocated data package. RT-safe.
class CommandEncoder {
 public:
  explicit CommandEncoder(const Recipe& r);
  /// Fill the package for command `cmd`, sequence `seq`, session `token`, params; returns its
  /// bytes.
  std::span<const std::uint8_t> rt_encode(std::int32_t cmd, std::int32_t seq, std::int32_t token,
                                          const double params[8]) noexcept;

 private:
  std::uint8_t id_;
  std::vector<std::uint8_t> buf_;
};

}  // namespace robocut::ur
