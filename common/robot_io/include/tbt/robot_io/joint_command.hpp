#pragma once
// rt/tbt/joint_command as the robot side reads it: command.hpp's check on the topic's type, against
// the robot description, with the refusal as a tbt::Result.
#include "tbt/core/error.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/robot_io/command.hpp"
#include "tbt_msgs.h"

namespace tbt::robot_io {

// The description's motor joints by name (build it once: it sorts).
JointTable joint_table(const robot::Description& robot);

// The sample's arrays, without copying; valid while the sample lives.
CommandView view(const tbt_msgs::msg::dds_::JointCommand_& command);

// The command, checked whole; a refusal is ErrorCode::kOutOfRange for a joint the robot lacks and
// kInvalidArgument otherwise, its message saying what and where ("joint_command: ...").
Result<ParsedCommand> parse_command(const tbt_msgs::msg::dds_::JointCommand_& command,
                                    const JointTable& joints);
// The same into the caller's `out`, for a loop that parses every command: no allocation once `out`
// has grown to the robot's size, except for the message of a refusal.
Result<void> parse_command_into(const tbt_msgs::msg::dds_::JointCommand_& command,
                                const JointTable& joints, ParsedCommand& out);

}  // namespace tbt::robot_io
