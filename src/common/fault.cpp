#include "robocut/common/fault.hpp"

#include <array>
#include <string>

namespace robocut::common {
namespace {

struct FaultInfo {
  Fault fault;
  std::string_view name;
  std::string_view description;
};

constexpr std::array<FaultInfo, kFaultCount> kFaults{{
    {Fault::kNone, "none", "no fault"},
    {Fault::kForceLimit, "force_limit", "measured force exceeded the configured safety limit"},
    {Fault::kSensorStale, "sensor_stale", "no fresh force/torque sample within the allowed age"},
    {Fault::kRobotStale, "robot_stale", "no fresh robot state within the allowed age"},
    {Fault::kWorkspace, "workspace", "knife left the configured workspace box"},
    {Fault::kSliceTimeout, "slice_timeout", "slice did not finish within the time-out"},
    {Fault::kProtectiveStop, "protective_stop", "robot reports a protective stop"},
    {Fault::kRobotMode, "robot_mode", "robot left RUNNING mode"},
    {Fault::kProgramNotRunning, "program_not_running",
     "control program on the robot is not running"},
    {Fault::kNonFinite, "non_finite", "NaN or infinity in a measurement or command"},
    {Fault::kSensorStatus, "sensor_status", "force/torque sensor reports an error or saturation"},
    {Fault::kConnectionLost, "connection_lost", "connection to the robot or sensor dropped"},
    {Fault::kOperatorStop, "operator_stop", "stop requested by an operator"},
    {Fault::kInternal, "internal", "unexpected internal condition"},
    {Fault::kSafeguardStop, "safeguard_stop",
     "robot reports a safeguard stop (a safeguard input such as a light curtain or door opened)"},
    {Fault::kReducedMode, "reduced_mode",
     "robot entered reduced mode, which the configuration does not allow for cutting"},
    {Fault::kEmergencyStop, "emergency_stop", "an emergency stop was pressed"},
    {Fault::kSafetyFault, "safety_fault",
     "robot reports a safety violation, fault or recovery mode"},
    {Fault::kSensorBusOff, "sensor_bus_off",
     "the F/T sensor's CAN bus went bus-off (wiring, termination, bit rate); the interface must "
     "restart (restart-ms, or ip link set ... type can restart)"},
}};

struct LimitInfo {
  std::uint32_t bit;
  std::string_view name;
};
constexpr std::array<LimitInfo, 8> kLimits{{
    {kLimitTargetForce, "target_force"},
    {kLimitSawSpeed, "saw_speed"},
    {kLimitVelocityZ, "velocity_z"},
    {kLimitAccelZ, "accel_z"},
    {kLimitIntegrator, "integrator"},
    {kLimitVelocityX, "velocity_x"},
    {kLimitAccelX, "accel_x"},
    {kLimitSliceTimeout, "slice_timeout"},
}};

}  // namespace

std::string_view fault_name(Fault f) {
  const auto i = static_cast<std::size_t>(f);
  return i < kFaults.size() ? kFaults[i].name : std::string_view{"unknown"};
}

std::string_view fault_description(Fault f) {
  const auto i = static_cast<std::size_t>(f);
  return i < kFaults.size() ? kFaults[i].description : std::string_view{"unknown fault code"};
}

std::optional<Fault> fault_from_name(std::string_view name) {
  for (const auto& info : kFaults) {
    if (info.name == name) return info.fault;
  }
  return std::nullopt;
}

std::string limit_names(std::uint32_t flags) {
  std::string out;
  for (const auto& l : kLimits) {
    if ((flags & l.bit) != 0U) {
      if (!out.empty()) out += ',';
      out += l.name;
    }
  }
  return out.empty() ? "none" : out;
}

}  // namespace robocut::common
