// The knife switch: wrist 3 turns by pi. From q6 the target is q6 + pi or q6 - pi, whichever
// stays inside the joint range (UR5e: +-2 pi, possibly narrowed by the safety configuration);
// preferring the one nearer zero keeps repeated switches from walking toward a limit.
#pragma once

#include <cmath>
#include <optional>

namespace robocut::ur {

/// Target wrist-3 angle for a knife switch from `q6`, or nullopt if neither direction fits.
inline std::optional<double> knife_switch_target(double q6, double q_min = -2 * M_PI,
                                                 double q_max = 2 * M_PI) {
  const double up = q6 + M_PI, down = q6 - M_PI;
  const bool up_ok = up <= q_max, down_ok = down >= q_min;
  if (up_ok && down_ok) return std::abs(up) <= std::abs(down) ? up : down;
  if (up_ok) return up;
  if (down_ok) return down;
  return std::nullopt;
}

}  // namespace robocut::ur
