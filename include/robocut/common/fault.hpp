// Faults and limits. A fault stops the knife and latches until `reset`; a limit means a value was
// clamped at a configured bound and the system keeps running. The two are never confused.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace robocut::common {

/// Latching faults. Values are stable (they appear in logs); add new ones at the end.
enum class Fault : std::uint8_t {
  kNone = 0,
  kForceLimit = 1,         ///< measured force beyond the configured limit
  kSensorStale = 2,        ///< no fresh F/T sample within the configured age
  kRobotStale = 3,         ///< no fresh robot state within the configured age
  kWorkspace = 4,          ///< TCP outside the configured workspace box
  kSliceTimeout = 5,       ///< a slice did not finish within the time-out
  kProtectiveStop = 6,     ///< the robot reports a protective stop (safety mode 3)
  kRobotMode = 7,          ///< the robot left RUNNING mode
  kProgramNotRunning = 8,  ///< the control program on the robot is not running
  kNonFinite = 9,          ///< NaN or infinity in a measurement or a command
  kSensorStatus = 10,      ///< the F/T sensor reports an error or saturation status
  kConnectionLost = 11,    ///< the RTDE or sensor connection dropped
  kOperatorStop = 12,      ///< `stop` requested by an operator
  kInternal = 13,          ///< an unexpected condition in robocut itself
  kSafeguardStop = 14,     ///< safeguard stop (safety modes 5, 12, 13): a safeguard input opened
  kReducedMode = 15,       ///< reduced mode (2) while the configuration does not allow it
  kEmergencyStop = 16,     ///< emergency stop (safety modes 6, 7)
  kSafetyFault = 17,       ///< safety violation or fault, recovery mode (4, 8, 9, 10, 11)
  kSensorBusOff = 18,      ///< the CAN controller of the F/T sensor's bus went bus-off
};

inline constexpr int kFaultCount = 19;

/// Stable snake_case name, e.g. "force_limit".
std::string_view fault_name(Fault f);
/// One-line description for operators.
std::string_view fault_description(Fault f);
/// Inverse of fault_name().
std::optional<Fault> fault_from_name(std::string_view name);

/// Limit flags: a value was clamped at a bound, still running; and the slice time-out, the
/// bound on a slice's duration, which ends the cut without a fault. Bit mask.
enum LimitFlag : std::uint32_t {
  kLimitNone = 0,
  kLimitTargetForce = 1U << 0,  ///< target force Fz~ clamped to its range
  kLimitSawSpeed = 1U << 1,     ///< sawing speed Vs~ clamped to its range
  kLimitVelocityZ = 1U << 2,    ///< commanded vertical velocity at its limit
  kLimitAccelZ = 1U << 3,       ///< commanded vertical acceleration at its limit
  kLimitIntegrator = 1U << 4,   ///< PID integrator at its anti-windup bound
  kLimitVelocityX = 1U << 5,    ///< commanded sawing velocity at its limit
  kLimitAccelX = 1U << 6,       ///< commanded sawing acceleration at its limit
  /// The slice time-out (safety.slice_timeout_s) ended the cut on this tick ("stuck"): set by the
  /// sequencer on that one tick, so a session log says which slices timed out, on the clock the
  /// sequencer ran on (a live session's tick times jitter; the reward's penalty must not).
  kLimitSliceTimeout = 1U << 7,
};

/// Comma-separated names of the set bits, e.g. "target_force,velocity_z"; "none" when empty.
/// Not RT-safe (builds a string); for tools and logs.
std::string limit_names(std::uint32_t flags);

}  // namespace robocut::common
