// What the control step reads from the robot each tick, independent of the robot's protocol
// (ur/command_map.hpp decodes UR's RTDE state into it).
#pragma once

#include <cstdint>

#include "robocut/common/clock.hpp"
#include "robocut/common/robot_status.hpp"

namespace robocut::common {

/// Trivially copyable.
struct RobotFeedback {
  TimeNs stamp_ns = 0;        ///< host time the state arrived
  double tcp_pose[6] = {};    ///< TCP position [m] and rotation vector [rad], base frame
  double tcp_speed[6] = {};   ///< [m/s], [rad/s]
  double tcp_offset[6] = {};  ///< the TCP in the flange frame (position, rotation vector)
  double q6_rad = 0;          ///< wrist 3 (which knife is down)
  bool motion_done = false;   ///< the last discrete command was taken and has finished
  SafetyState safety = SafetyState::kNormal;
  bool robot_running = false;    ///< powered, brakes released, running
  bool program_running = false;  ///< our program runs and obeys this session
  // For status and logs only (the step does not act on them).
  std::int32_t robot_mode = -1, safety_mode = 0, program_state = 0;
  std::uint64_t digital_in = 0;
};

}  // namespace robocut::common
