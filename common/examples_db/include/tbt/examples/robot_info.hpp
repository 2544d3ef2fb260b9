#pragma once
// The RobotInfo of a robot description, limits included: the one place the plausibility bounds
// of an example (check_example, record.hpp) come from.
#include "tbt/examples/record.hpp"

namespace tbt::robot {
class Description;
}

namespace tbt::examples {

struct RobotInfoOptions {
  // Touch intensity is integrated over the episode (pressure x s, --intensity integral): a
  // touch may then reach the longest episode, `max_episode` s, instead of 1.
  bool integral = false;
  double max_episode = 10.0;  // s
  bool cog_velocity = false;  // the context carries the CoG velocity (3 more values)
};

// Name, fingerprint, counts and the limits: each motor's joint limits from the URDF, each
// sensor's range.
RobotInfo robot_info(const robot::Description& robot, const RobotInfoOptions& options = {});

}  // namespace tbt::examples
