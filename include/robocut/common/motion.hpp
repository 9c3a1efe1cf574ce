// The motion the control step asks of the robot each tick, independent of how the robot is told
// (ur/command_map.hpp packs it into UR's registers).
#pragma once

#include <cstdint>

namespace robocut::common {

/// What the robot should do this tick.
struct MotionCommand {
  enum Kind : std::int32_t {
    kNone = 0,
    kSpeedL = 1,
    kStop = 2,
    kMoveL = 3,
    kMoveWrist = 4
  } kind = kNone;
  double v_mps[3] = {};     ///< speedl
  double accel = 0;         ///< speedl acceleration / stop deceleration / move acceleration
  double target_m[3] = {};  ///< movel
  double speed = 0;         ///< movel [m/s] / wrist [rad/s]
  double q6_rad = 0;        ///< wrist 3 target
  std::int32_t seq = 0;     ///< increments with every new discrete command (not speedl)
};

}  // namespace robocut::common
