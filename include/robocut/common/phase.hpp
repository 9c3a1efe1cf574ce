// Phases of the cut sequencer; they appear in logs, status replies and events.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace robocut::common {

enum class Phase : std::uint8_t {
  kIdle = 0,
  kHome = 1,
  kApproach = 2,
  kTrialCut = 3,
  kCutting = 4,
  kRetract = 5,
  kAdvance = 6,
  kKnifeSwitch = 7,
  kDone = 8,
  kFault = 9,
};

inline constexpr int kPhaseCount = 10;

/// Stable snake_case name, e.g. "trial_cut".
std::string_view phase_name(Phase p);
std::optional<Phase> phase_from_name(std::string_view name);

}  // namespace robocut::common
