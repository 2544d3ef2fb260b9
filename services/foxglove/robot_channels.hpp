#pragma once
// What the server derives from the robot description for Foxglove's 3D panel and for a client
// that needs sensor names: the URDF as std_msgs/msg/String (CDR, as ROS 2's
// robot_state_publisher publishes robot_description), the skin map, the links' transforms from
// rt/joint_states (foxglove.FrameTransforms) and the skin's patches coloured by pressure from
// rt/tbt/tactile (foxglove.SceneUpdate), the last three as JSON.
#include <cstdint>
#include <span>
#include <string>

#include "tbt/robot/description.hpp"

namespace tbt::foxglove {

// The ros2msg schema of std_msgs/msg/String.
inline constexpr const char* kStringSchema = "string data\n";
// The root frame the transforms hang the robot from.
inline constexpr const char* kWorldFrame = "world";

// `text` as a serialized std_msgs/msg/String: CDR little endian, encapsulation header first.
std::string string_cdr(const std::string& text);

// Sensor id, name, link, patch centre, normal, u axis and size (link frame, m), full scale (N).
std::string skin_map_json(const robot::Description& robot);
std::string skin_map_schema();

// One transform per joint (parent link -> child link at the joint's position; joints not named
// in `names` at 0) and world -> root link at the standing height; `stamp_ns` on each.
std::string frame_transforms_json(const robot::Description& robot,
                                  std::span<const std::string> names,
                                  std::span<const double> positions, std::uint64_t stamp_ns);
std::string frame_transforms_schema();

// One entity per link with sensors: a thin box per patch on the link's surface, grey-blue at 0
// to red at full scale. `pressures` indexed like robot.sensors(); missing entries read 0.
std::string skin_scene_json(const robot::Description& robot, std::span<const float> pressures,
                            std::uint64_t stamp_ns);
std::string skin_scene_schema();

}  // namespace tbt::foxglove
