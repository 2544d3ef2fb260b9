// ROS 2 names and ros2msg schemas from the build's own IDL: what makes a `--profile ros2`
// recording a ROS 2 bag. The expected texts are ROS 2's own definitions (sensor_msgs/JointState,
// Imu), in rosbag2's concatenated form.
#include "ros2msg.hpp"

#include <gtest/gtest.h>

#include "recording.hpp"
#include "topic_registry.hpp"

namespace {

using namespace tbt::recorder;

const std::string kRule = std::string(80, '=') + "\n";

TEST(Ros2Msg, JointStateIsRos2sOwnDefinitionWithItsDependencies) {
  auto s = ros2msg_schema(idl_text(), "sensor_msgs::msg::dds_::JointState_");
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(*s,
            "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
            "float64[] effort\n" +
                kRule + "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" +
                kRule + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n");
}

TEST(Ros2Msg, FixedArraysAndNestedTypesOfTheSamePackage) {
  auto imu = ros2msg_schema(idl_text(), "sensor_msgs::msg::dds_::Imu_");
  ASSERT_TRUE(imu) << imu.error().message;
  EXPECT_NE(imu->find("float64[9] orientation_covariance\n"), std::string::npos) << *imu;
  EXPECT_NE(imu->find("geometry_msgs/Quaternion orientation\n"), std::string::npos) << *imu;
  EXPECT_NE(imu->find("MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"),
            std::string::npos)
      << *imu;
  // sequence<SkinPatch_> inside tbt_msgs: resolved in its own module, listed once.
  auto skin = ros2msg_schema(idl_text(), "tbt_msgs::msg::dds_::SkinDescription_");
  ASSERT_TRUE(skin) << skin.error().message;
  EXPECT_NE(skin->find("tbt_msgs/SkinPatch[] patches\n"), std::string::npos) << *skin;
  EXPECT_NE(skin->find("MSG: tbt_msgs/SkinPatch\nint32 id\nstring name\n"), std::string::npos);
  EXPECT_EQ(skin->find("MSG: geometry_msgs/Vector3"), skin->rfind("MSG: geometry_msgs/Vector3"));
}

TEST(Ros2Msg, EveryTopicOfTheTableHasASchemaAndRosNames) {
  for (const auto& t : all_topics()) {
    auto s = ros2msg_schema(idl_text(), t.type_name);
    EXPECT_TRUE(s) << t.name << ": " << (s ? "" : s.error().message);
    EXPECT_FALSE(ros2_type_name(t.type_name).empty()) << t.type_name;
    const std::string ros = ros2_topic_name(t.name);
    EXPECT_EQ(ros.front(), '/') << ros;
    EXPECT_EQ(dds_topic_name(ros), t.name);
    EXPECT_EQ(find_topic(ros), &t) << "a ROS 2 bag's topic name finds the bus topic";
  }
  EXPECT_EQ(ros2_type_name("tbt_msgs::msg::dds_::TactileFrame_"), "tbt_msgs/msg/TactileFrame");
  EXPECT_EQ(ros2_type_name("NoScope"), "");
}

TEST(Ros2Msg, WhatItCannotReadIsAnErrorNamingIt) {
  auto missing = ros2msg_schema(idl_text(), "nope::msg::dds_::Nothing_");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("no struct nope::msg::dds_::Nothing_"), std::string::npos);
  auto unknown = ros2msg_schema(
      "module a { module msg { module dds_ { struct B_ { Mystery m; }; "
      "}; }; };",
      "a::msg::dds_::B_");
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().message.find("unknown type Mystery"), std::string::npos);
  auto broken = ros2msg_schema("module a { struct", "a::B");
  ASSERT_FALSE(broken);
  EXPECT_NE(broken.error().message.find("ros2msg: the IDL at token"), std::string::npos);
}

TEST(Ros2Msg, QosMetadataIsRosbag2sForEachProfile) {
  const std::string sensor = ros2_qos_yaml("sensor");
  EXPECT_NE(sensor.find("reliability: 2\n"), std::string::npos) << "best effort";
  EXPECT_NE(sensor.find("durability: 2\n"), std::string::npos) << "volatile";
  const std::string history = ros2_qos_yaml("history");
  EXPECT_NE(history.find("- history: 2\n"), std::string::npos) << "keep all";
  EXPECT_NE(history.find("durability: 1\n"), std::string::npos) << "transient local";
  EXPECT_NE(ros2_qos_yaml("command").find("deadline:\n    sec: 1\n    nsec: 0\n"),
            std::string::npos);
}

}  // namespace
