// The robot's own condition as the control step sees it, independent of the robot's protocol
// (ur/ translates UR's safety and robot modes into these).
#pragma once

#include <cstdint>

namespace robocut::common {

/// The controller's safety state. Each one but kNormal is its own fault with its own recovery
/// rule (docs/operations.md, "faults and recovery").
enum class SafetyState : std::uint8_t {
  kNormal = 0,
  kReduced = 1,         ///< reduced limits: motion allowed, slower
  kProtectiveStop = 2,  ///< stopped by the controller (force, collision): unlocked after 5 s
  kSafeguardStop = 3,   ///< a safeguard input opened (light curtain, door)
  kEmergencyStop = 4,   ///< an emergency stop button
  kFault = 5,           ///< safety violation or fault, recovery mode: restart safety
};

}  // namespace robocut::common
