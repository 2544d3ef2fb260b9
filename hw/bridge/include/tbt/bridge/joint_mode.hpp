#pragma once
// The board's per-servo mode (COMPLIANCE, hw/PROTOCOL.md) and the bus's (robot_io::JointMode,
// JointCommand_.mode): the same codes by design. The one place the two enums meet, for tbt-bridge
// and for tbt-sim as the board.
#include "tbt/can/messages.hpp"
#include "tbt/robot_io/joint_mode.hpp"

namespace tbt::bridge {

static_assert(static_cast<std::uint8_t>(can::JointMode::kPosition) ==
              robot_io::to_code(robot_io::JointMode::kPosition));
static_assert(static_cast<std::uint8_t>(can::JointMode::kCompliant) ==
              robot_io::to_code(robot_io::JointMode::kCompliant));
static_assert(static_cast<std::uint8_t>(can::JointMode::kTorqueOff) ==
              robot_io::to_code(robot_io::JointMode::kTorqueOff));

constexpr can::JointMode to_can(robot_io::JointMode mode) {
  switch (mode) {
    case robot_io::JointMode::kPosition:
      return can::JointMode::kPosition;
    case robot_io::JointMode::kCompliant:
      return can::JointMode::kCompliant;
    case robot_io::JointMode::kTorqueOff:
      return can::JointMode::kTorqueOff;
  }
  return can::JointMode::kTorqueOff;
}

// The decoder refuses any other code (out_of_range); were one to slip through, torque off is
// the reading that cannot move the robot.
constexpr robot_io::JointMode from_can(can::JointMode mode) {
  switch (mode) {
    case can::JointMode::kPosition:
      return robot_io::JointMode::kPosition;
    case can::JointMode::kCompliant:
      return robot_io::JointMode::kCompliant;
    case can::JointMode::kTorqueOff:
      return robot_io::JointMode::kTorqueOff;
  }
  return robot_io::JointMode::kTorqueOff;
}

}  // namespace tbt::bridge
