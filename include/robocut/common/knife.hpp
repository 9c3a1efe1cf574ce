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

/// The knife switch: wrist 3 turns by pi. The target wrist-3 angle from `q6` is q6 + pi or
/// q6 - pi, whichever stays inside the joint range (UR5e: +-2 pi, possibly narrowed by the safety
/// configuration); the one nearer zero keeps repeated switches from walking toward a limit.
/// nullopt if neither direction fits.
inline std::optional<double> knife_switch_target(double q6, double q_min = -2 * M_PI,
                                                 double q_max = 2 * M_PI) noexcept {
  const double up = q6 + M_PI, down = q6 - M_PI;
  const bool up_ok = up <= q_max, down_ok = down >= q_min;
  if (up_ok && down_ok) return std::abs(up) <= std::abs(down) ? up : down;
  if (up_ok) return up;
  if (down_ok) return down;
  return std::nullopt;
}

}  // namespace robocut::common
