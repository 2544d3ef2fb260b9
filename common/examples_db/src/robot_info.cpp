// RobotInfo from the robot description (robot_info.hpp).
#include "tbt/examples/robot_info.hpp"

#include <algorithm>

#include "tbt/robot/description.hpp"

namespace tbt::examples {

RobotInfo robot_info(const robot::Description& robot, const RobotInfoOptions& options) {
  RobotInfo info{
      robot.name(), robot.fingerprint(), robot.motor_count(), robot.sensor_count(),
      options.cog_velocity ? cog_context(robot.motor_count()) : base_context(robot.motor_count())};
  Limits l;
  for (std::size_t m = 0; m < robot.motor_count(); ++m) {
    const auto& j = robot.motor_joint(m);
    l.motors.push_back(j.name);
    l.lower.push_back(j.lower);
    l.upper.push_back(j.upper);
  }
  for (const auto& s : robot.sensors()) l.sensors.push_back(s.name);
  // A reading is a fraction of the sensor's full scale, [0, 1]; integrated, at most 1 per second
  // of the longest episode (plus the release hold, which is short against a second).
  l.touch_max = options.integral ? std::max(1.0, options.max_episode + 1.0) : 1.0;
  info.limits = std::move(l);
  return info;
}

}  // namespace tbt::examples
