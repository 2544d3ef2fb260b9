#include "tbt/robot_io/joint_command.hpp"

namespace tbt::robot_io {

// The one place the enum meets the generated constants.
static_assert(to_code(JointMode::kPosition) == tbt_msgs::msg::JOINT_MODE_POSITION);
static_assert(to_code(JointMode::kCompliant) == tbt_msgs::msg::JOINT_MODE_COMPLIANT);
static_assert(to_code(JointMode::kTorqueOff) == tbt_msgs::msg::JOINT_MODE_TORQUE_OFF);
static_assert(!joint_mode_from_code(tbt_msgs::msg::JOINT_MODE_TORQUE_OFF + 1));

JointTable joint_table(const robot::Description& robot) {
  std::vector<std::string> names;
  names.reserve(robot.motor_count());
  for (std::size_t m = 0; m < robot.motor_count(); ++m) names.push_back(robot.motor_joint(m).name);
  return JointTable(std::move(names));
}

CommandView view(const tbt_msgs::msg::dds_::JointCommand_& c) {
  return {c.name(), c.position(), c.max_velocity(), c.mode(), c.motion_time(), c.playback_rate()};
}

Result<void> parse_command_into(const tbt_msgs::msg::dds_::JointCommand_& command,
                                const JointTable& joints, ParsedCommand& out) {
  const CommandView v = view(command);
  const Verdict verdict = check_command(v, joints, out);
  if (verdict.ok()) return {};
  return make_error(verdict.refusal == Refusal::kUnknownJoint ? ErrorCode::kOutOfRange
                                                              : ErrorCode::kInvalidArgument,
                    describe(verdict, v));
}

Result<ParsedCommand> parse_command(const tbt_msgs::msg::dds_::JointCommand_& command,
                                    const JointTable& joints) {
  ParsedCommand out;
  if (auto r = parse_command_into(command, joints, out); !r) return std::unexpected(r.error());
  return out;
}

}  // namespace tbt::robot_io
