#include "robocut/common/phase.hpp"

#include <array>

namespace robocut::common {
namespace {
constexpr std::array<std::string_view, kPhaseCount> kNames{
    "idle",    "home",    "approach",     "trial_cut", "cutting",
    "retract", "advance", "knife_switch", "done",      "fault"};
}

std::string_view phase_name(Phase p) {
  const auto i = static_cast<std::size_t>(p);
  return i < kNames.size() ? kNames[i] : std::string_view{"unknown"};
}

std::optional<Phase> phase_from_name(std::string_view name) {
  for (std::size_t i = 0; i < kNames.size(); ++i) {
    if (kNames[i] == name) return static_cast<Phase>(i);
  }
  return std::nullopt;
}

}  // namespace robocut::common
