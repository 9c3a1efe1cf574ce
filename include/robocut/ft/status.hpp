// F/T status words. The Net F/T and the Axia use different bit maps: decoding one with the other's
// map is a classic bug, so the family is always explicit.
#pragma once

#include <cstdint>
#include <string>

namespace robocut::ft {

enum class DeviceFamily { kNetFt, kAxia };
/// "netft" / "axia"; throws UsageError otherwise.
DeviceFamily parse_family(const std::string& s);

struct StatusInfo {
  bool healthy = true;        ///< no bit set (or only the Net F/T monitor-latched warning)
  bool warning_only = false;  ///< only a warning bit (monitor condition latched)
  bool saturated = false;     ///< transducer saturation / out of range: the values are not usable
  bool error = false;         ///< any error: the sample must not be used
};

/// RT-safe decode.
StatusInfo decode_status(std::uint32_t status, DeviceFamily family) noexcept;
/// Names of the set bits, for logs and CLI (not RT-safe).
std::string describe_status(std::uint32_t status, DeviceFamily family);

/// ATI Net CAN OEM 16-bit status.
StatusInfo decode_can_oem_status(std::uint16_t status) noexcept;

}  // namespace robocut::ft
