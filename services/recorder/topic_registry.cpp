#include "topic_registry.hpp"

#include "ros2msg.hpp"

namespace tbt::recorder {

extern const char* const kIdlText;  // generated from idl/*.idl at configure time

const std::vector<TopicInfo>& all_topics() {
  using detail::make_info;
  static const std::vector<TopicInfo> topics = {
      make_info(topics::kJointStates),     make_info(topics::kImu),
      make_info(topics::kTactile),         make_info(topics::kPedal),
      make_info(topics::kJointCommand),    make_info(topics::kInterpretation),
      make_info(topics::kTeach),           make_info(topics::kExamples),
      make_info(topics::kExampleEdit),     make_info(topics::kMotion),
      make_info(topics::kEditorState),     make_info(topics::kSimTouch),
      make_info(topics::kSimControl),      make_info(topics::kDiagnostics),
      make_info(topics::kBridgeEstop),     make_info(topics::kRobotDescription),
      make_info(topics::kSkinDescription), make_info(topics::kCogState),
      make_info(topics::kSimCogTruth),
  };
  return topics;
}

const TopicInfo* find_topic(const std::string& name) {
  // A ROS 2 bag names its topics the ROS way ("/joint_states" for rt/joint_states).
  const std::string bus = dds_topic_name(name);
  for (const auto& t : all_topics()) {
    if (t.name == bus) return &t;
  }
  return nullptr;
}

const std::string& idl_text() {
  static const std::string text = kIdlText;
  return text;
}

}  // namespace tbt::recorder
