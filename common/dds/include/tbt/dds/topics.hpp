#pragma once
// Every TbT topic: its ROS 2 wire name, its generated type and its QoS profile name. The one
// place a topic name or a profile choice is written.
#include "sensor_msgs.h"
#include "sensor_msgsPubSubTypes.h"
#include "std_msgs.h"
#include "std_msgsPubSubTypes.h"
#include "tbt_msgs.h"
#include "tbt_msgsPubSubTypes.h"

namespace tbt::topics {

template <class T, class PubSub>
struct TopicSpec {
  using Type = T;
  using PubSubType = PubSub;
  const char* name;
  const char* profile;
};

namespace smsg = sensor_msgs::msg::dds_;
namespace tmsg = tbt_msgs::msg::dds_;

inline constexpr TopicSpec<smsg::JointState_, smsg::JointState_PubSubType> kJointStates{
    "rt/joint_states", "sensor"};
inline constexpr TopicSpec<smsg::Imu_, smsg::Imu_PubSubType> kImu{"rt/imu", "sensor"};
inline constexpr TopicSpec<tmsg::TactileFrame_, tmsg::TactileFrame_PubSubType> kTactile{
    "rt/tbt/tactile", "sensor"};
inline constexpr TopicSpec<tmsg::Pedal_, tmsg::Pedal_PubSubType> kPedal{"rt/tbt/pedal", "state"};
inline constexpr TopicSpec<tmsg::JointCommand_, tmsg::JointCommand_PubSubType> kJointCommand{
    "rt/tbt/joint_command", "command"};
inline constexpr TopicSpec<tmsg::Interpretation_, tmsg::Interpretation_PubSubType> kInterpretation{
    "rt/tbt/interpretation", "event"};
// Interpretation_.end_reason of a live (not final) sample: every sensor of the touch is released;
// the final interpretation a hold later is this one unless the touch resumes.
inline constexpr const char* kReleasedReason = "released";
inline constexpr TopicSpec<tmsg::TeachRequest_, tmsg::TeachRequest_PubSubType> kTeach{
    "rt/tbt/teach", "event"};
inline constexpr TopicSpec<tmsg::TeachingExample_, tmsg::TeachingExample_PubSubType> kExamples{
    "rt/tbt/examples", "history"};
// The editor's request to enable, disable or delete an example (acknowledged on kExamples).
inline constexpr TopicSpec<tmsg::ExampleEdit_, tmsg::ExampleEdit_PubSubType> kExampleEdit{
    "rt/tbt/example_edit", "event"};
inline constexpr TopicSpec<tmsg::Motion_, tmsg::Motion_PubSubType> kMotion{"rt/tbt/motion",
                                                                           "state"};
inline constexpr TopicSpec<tmsg::EditorState_, tmsg::EditorState_PubSubType> kEditorState{
    "rt/tbt/editor_state", "state"};
inline constexpr TopicSpec<tmsg::TouchStimulus_, tmsg::TouchStimulus_PubSubType> kSimTouch{
    "rt/tbt/sim/touch", "touch"};
inline constexpr TopicSpec<tmsg::SimControl_, tmsg::SimControl_PubSubType> kSimControl{
    "rt/tbt/sim/control", "event"};
// The bridge's emergency stop: Pedal_ on a name of its own (pressed = stop, latched; released =
// re-enable); transient local, so a bridge that starts while a stop is held starts stopped.
inline constexpr TopicSpec<tmsg::Pedal_, tmsg::Pedal_PubSubType> kBridgeEstop{"rt/tbt/bridge/estop",
                                                                              "state"};
// The robot's description, as ROS 2's robot_state_publisher publishes it (the URDF text in a
// std_msgs/String, transient local), and its skin map beside it; published once by the robot side.
inline constexpr TopicSpec<std_msgs::msg::dds_::String_, std_msgs::msg::dds_::String_PubSubType>
    kRobotDescription{"rt/robot_description", "state"};
inline constexpr TopicSpec<tmsg::SkinDescription_, tmsg::SkinDescription_PubSubType>
    kSkinDescription{"rt/tbt/skin_description", "state"};
// The centre of mass estimated from the robot's own sensors (tbt-interpreter, at the joint_states
// rate), and the simulator's ground truth beside it (tbt-sim only: what a test checks it against).
inline constexpr TopicSpec<tmsg::CogState_, tmsg::CogState_PubSubType> kCogState{"rt/tbt/cog_state",
                                                                             "sensor"};
inline constexpr TopicSpec<tmsg::CogState_, tmsg::CogState_PubSubType> kSimCogTruth{
    "rt/tbt/sim/cog_truth", "sensor"};
inline constexpr TopicSpec<tmsg::Diagnostics_, tmsg::Diagnostics_PubSubType> kDiagnostics{
    "rt/tbt/diagnostics", "event"};

// The QoS profile names the topics above use; the profiles file must define each one for both
// writers and readers.
inline constexpr const char* kProfileNames[] = {"sensor",  "state", "history",
                                                "command", "event", "touch"};

}  // namespace tbt::topics
