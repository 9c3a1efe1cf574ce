// The two-knife mount: which knife is down follows from wrist 3, and each knife has the paper's
// fixed policy. One definition for the daemon, the simulator and the tools.
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <string_view>

namespace robocut::common {

enum class Knife : std::uint8_t { kFruit = 0, kSerrated = 1 };

/// The knife whose edge points down at wrist 3 angle `q6_rad`: the fruit knife at 0 (mod 2 pi),
/// the serrated knife at pi; nullopt in between (turning), with a margin of about 45 degrees.
inline std::optional<Knife> knife_down(double q6_rad) noexcept {
  const double c = std::cos(q6_rad);
  if (c > 0.7) return Knife::kFruit;
  if (c < -0.7) return Knife::kSerrated;
  return std::nullopt;
}

/// "fruit" / "serrated".
inline std::string_view knife_name(Knife k) noexcept {
  return k == Knife::kFruit ? "fruit" : "serrated";
}
inline std::optional<Knife> knife_from_name(std::string_view s) noexcept {
  if (s == "fruit") return Knife::kFruit;
  if (s == "serrated") return Knife::kSerrated;
  return std::nullopt;
}

/// The paper's fixed policy (FP): chop with the fruit knife, saw with the serrated knife.
struct FixedPolicy {
  double fz_n;     ///< target force Fz~ [N]
  double vs_cm_s;  ///< sawing speed Vs~ [cm/s]
};
inline constexpr FixedPolicy paper_fixed_policy(Knife k) noexcept {
  return k == Knife::kFruit ? FixedPolicy{-30.0, 0.0} : FixedPolicy{-30.0, 2.0};
}

}  // namespace robocut::common
