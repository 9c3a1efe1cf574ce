#include "robocut/ft/status.hpp"

#include "robocut/common/error.hpp"

namespace robocut::ft {
namespace {

struct Bit {
  int bit;
  const char* name;
};

constexpr Bit kNetFtBits[] = {{31, "error summary"},
                              {30, "CPU or RAM error"},
                              {29, "digital board error"},
                              {28, "analog board error"},
                              {27, "serial link communication error"},
                              {26, "program memory verification error"},
                              {25, "halted due to configuration errors"},
                              {24, "settings validation error"},
                              {23, "configuration incompatible with calibration"},
                              {22, "network communication failure"},
                              {21, "CAN communication error"},
                              {20, "RDT communication error"},
                              {19, "EtherNet/IP protocol failure"},
                              {18, "DeviceNet protocol failure"},
                              {17, "transducer saturation or A/D error"},
                              {16, "monitor condition latched"},
                              {14, "watchdog timeout"},
                              {13, "stack check"},
                              {12, "serial EEPROM I2C failure"},
                              {11, "serial flash SPI failure"},
                              {10, "analog board watchdog timeout"},
                              {9, "excessive strain-gauge excitation current"},
                              {8, "insufficient strain-gauge excitation current"},
                              {7, "artificial analog ground out of range"},
                              {6, "analog board supply too high"},
                              {5, "analog board supply too low"},
                              {4, "serial link data unavailable"},
                              {3, "reference voltage / power monitoring error"},
                              {2, "internal temperature error"},
                              {1, "HTTP protocol failure"}};

constexpr Bit kAxiaBits[] = {{0, "temperature outside -5..70 C"},
                             {1, "supply voltage outside 12..32 V"},
                             {2, "broken gauge"},
                             {3, "busy"},
                             {5, "other error"},
                             {7, "calibration not accessible"},
                             {16, "monitor condition latched"},
                             {27, "gauge out of range"},
                             {28, "simulated error"},
                             {29, "calibration checksum error"},
                             {30, "F/T out of range (>105 % of range)"},
                             {31, "any error"}};

constexpr std::uint32_t kNetFtMonitorOnly = 0x80010000U;

}  // namespace

DeviceFamily parse_family(const std::string& s) {
  if (s == "netft") return DeviceFamily::kNetFt;
  if (s == "axia") return DeviceFamily::kAxia;
  throw UsageError("unknown F/T device family '" + s + "': use netft or axia");
}

StatusInfo decode_status(std::uint32_t st, DeviceFamily family) noexcept {
  StatusInfo s;
  if (st == 0) return s;
  if (family == DeviceFamily::kNetFt) {
    if (st == kNetFtMonitorOnly || st == (1U << 16)) {
      s.warning_only = true;
      return s;  // still healthy: a latched monitor condition is a warning
    }
    s.healthy = false;
    s.error = true;
    s.saturated = (st & (1U << 17)) != 0;
    return s;
  }
  // Axia: busy (bit 3) and monitor (bit 16) are not errors.
  const std::uint32_t errors = st & ~((1U << 3) | (1U << 16));
  if (errors == 0) {
    s.warning_only = (st & (1U << 16)) != 0;
    return s;
  }
  s.healthy = false;
  s.error = true;
  s.saturated = (st & ((1U << 30) | (1U << 27))) != 0;
  return s;
}

std::string describe_status(std::uint32_t st, DeviceFamily family) {
  if (st == 0) return "healthy";
  std::string out;
  if (family == DeviceFamily::kNetFt) {
    for (const auto& b : kNetFtBits) {
      if ((st & (1U << b.bit)) != 0) out += (out.empty() ? "" : ", ") + std::string(b.name);
    }
  } else {
    for (const auto& b : kAxiaBits) {
      if ((st & (1U << b.bit)) != 0) out += (out.empty() ? "" : ", ") + std::string(b.name);
    }
  }
  return out.empty() ? "unknown bits" : out;
}

StatusInfo decode_can_oem_status(std::uint16_t st) noexcept {
  StatusInfo s;
  if (st == 0) return s;
  s.healthy = false;
  s.error = true;
  return s;
}

}  // namespace robocut::ft
