#pragma once
// ROS 2 names and `ros2msg` schemas for TbT's IDL types, so a recording made with
// `--profile ros2` is a ROS 2 bag to rosbag2 and to Foxglove's ROS-aware panels: the IDL follows
// the ROS 2 wire convention (pkg::msg::dds_::Name_), so the CDR bytes are the same and only the
// names and the schema text change. Pure: text in, text out.
#include <string>

#include "tbt/core/error.hpp"

namespace tbt::recorder {

// "sensor_msgs::msg::dds_::JointState_" -> "sensor_msgs/msg/JointState"; "" when not of that form.
std::string ros2_type_name(const std::string& idl_name);
// "rt/joint_states" -> "/joint_states" (what rosbag2 records and ROS 2 tools show); a name
// without the "rt/" prefix is returned as it is.
std::string ros2_topic_name(const std::string& dds_topic);
// "/joint_states" -> "rt/joint_states": the bus name of a topic of a ROS 2 bag.
std::string dds_topic_name(const std::string& ros2_topic);

// The ros2msg schema of `idl_name` as rosbag2 writes it: the type's fields ("float64[] position",
// "std_msgs/Header header", ...), then each type it uses, once, after a line of 80 '=' and
// "MSG: pkg/Name". Parsed from `idl_text` (the concatenated IDL without preprocessor lines); an
// error names what it could not read or the type it could not find.
Result<std::string> ros2msg_schema(const std::string& idl_text, const std::string& idl_name);

}  // namespace tbt::recorder
