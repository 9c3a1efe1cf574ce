#include "robocut/common/fault.hpp"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "robocut/common/phase.hpp"

using namespace robocut::common;

TEST(Fault, EveryCodeHasAUniqueNameThatRoundTrips) {
  std::set<std::string> names;
  for (int i = 0; i < kFaultCount; ++i) {
    const auto f = static_cast<Fault>(i);
    const std::string n(fault_name(f));
    EXPECT_NE(n, "unknown") << i;
    EXPECT_FALSE(fault_description(f).empty());
    EXPECT_TRUE(names.insert(n).second) << "duplicate " << n;
    ASSERT_TRUE(fault_from_name(n).has_value());
    EXPECT_EQ(*fault_from_name(n), f);
  }
  EXPECT_FALSE(fault_from_name("no_such_fault").has_value());
}

TEST(Fault, LimitsAreNamedApartFromFaults) {
  EXPECT_EQ(limit_names(kLimitNone), "none");
  EXPECT_EQ(limit_names(kLimitTargetForce | kLimitVelocityZ), "target_force,velocity_z");
  // No single limit shares a name with a fault: a log reader can never confuse the two.
  for (std::uint32_t bit = 1; bit <= kLimitAccelX; bit <<= 1) {
    const std::string lim = limit_names(bit);
    EXPECT_NE(lim, "none");
    EXPECT_FALSE(fault_from_name(lim).has_value()) << lim;
  }
}

TEST(Phase, NamesRoundTrip) {
  for (int i = 0; i < kPhaseCount; ++i) {
    const auto p = static_cast<Phase>(i);
    ASSERT_TRUE(phase_from_name(phase_name(p)).has_value());
    EXPECT_EQ(*phase_from_name(phase_name(p)), p);
  }
  EXPECT_FALSE(phase_from_name("cuttin").has_value());
}
