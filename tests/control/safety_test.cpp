// The safety supervisor: each of the controller's safety states latches its own fault.
#include <gtest/gtest.h>

#include "robocut/control/safety.hpp"

using namespace robocut;
using common::Fault;
using common::SafetyState;

TEST(Safety, EachSafetyStateLatchesItsOwnFaultAndReducedModeOnlyWhenNotAllowed) {
  struct Case {
    SafetyState s;
    Fault f;
  };
  for (const auto& k :
       {Case{SafetyState::kNormal, Fault::kNone}, Case{SafetyState::kReduced, Fault::kReducedMode},
        Case{SafetyState::kProtectiveStop, Fault::kProtectiveStop},
        Case{SafetyState::kSafeguardStop, Fault::kSafeguardStop},
        Case{SafetyState::kEmergencyStop, Fault::kEmergencyStop},
        Case{SafetyState::kFault, Fault::kSafetyFault}}) {
    control::SafetySupervisor sup{control::SafetyLimits{}};
    control::SafetyInput in;
    in.now_ns = in.sensor_stamp_ns = in.robot_stamp_ns = 1'000'000'000;
    in.safety = k.s;
    EXPECT_EQ(sup.rt_check(in), k.f) << static_cast<int>(k.s);
    EXPECT_EQ(sup.latched(), k.f);
  }
  control::SafetyLimits allow;
  allow.reduced_mode_allowed = true;
  control::SafetySupervisor sup{allow};
  control::SafetyInput in;
  in.safety = SafetyState::kReduced;
  EXPECT_EQ(sup.rt_check(in), Fault::kNone);
  EXPECT_EQ(control::safety_state_fault(SafetyState::kReduced, true), Fault::kNone);
}
