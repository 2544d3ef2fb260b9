#pragma once
// The robot on the bus: rt/robot_description (the URDF text, std_msgs/String, as ROS 2's
// robot_state_publisher does) and rt/tbt/skin_description (every patch: name, link, pose, size,
// full scale), both with the state profile (reliable, transient local), published once by the
// robot side so a subscriber that joins at any time knows the robot and which sensor each
// pressure is, without TbT's files.
#include <memory>
#include <string>

#include "tbt/core/error.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/dds/topics.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::robot_io {

// The skin map as the topic carries it (pure: no DDS).
tbt_msgs::msg::dds_::SkinDescription_ skin_description(const robot::Description& robot,
                                                       double stamp);

class DescriptionWriters {
 public:
  // Reads the URDF file the description was loaded from and publishes both topics once; the
  // writers stay for late joiners while this object lives.
  static Result<std::unique_ptr<DescriptionWriters>> create(dds::Participant& participant,
                                                            const robot::Description& robot,
                                                            double stamp);
  DescriptionWriters(const DescriptionWriters&) = delete;
  DescriptionWriters& operator=(const DescriptionWriters&) = delete;

 private:
  DescriptionWriters() = default;
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kRobotDescription)>>> urdf_;
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kSkinDescription)>>> skin_;
};

}  // namespace tbt::robot_io
