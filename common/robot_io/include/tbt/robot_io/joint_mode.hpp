#pragma once
// A joint's mode on the robot side, and its code on the wire: the one mapping between
// JointCommand_.mode's JOINT_MODE_* (tbt_msgs.idl) and the enum the simulator and the bridge use.
// The board protocol's COMPLIANCE codes are the same numbers (hw/PROTOCOL.md); hw/bridge's
// joint_mode.hpp checks that where the two meet.
//
// No dependencies: the simulator's world and the fuzzer (clang++ 14) include it. joint_mode.cpp
// checks the codes against the generated IDL constants.
#include <cstdint>
#include <optional>

namespace tbt::robot_io {

enum class JointMode : std::uint8_t {
  kPosition = 0,   // stiff position servo
  kCompliant = 1,  // back-drivable: moves when pushed (teaching by hand)
  kTorqueOff = 2,  // no torque at all
};

// The wire code (JOINT_MODE_*) of a mode, and the mode of a code; nullopt for an unknown code.
constexpr std::uint8_t to_code(JointMode mode) {
  return static_cast<std::uint8_t>(mode);
}
constexpr std::optional<JointMode> joint_mode_from_code(std::uint8_t code) {
  switch (code) {
    case 0:
      return JointMode::kPosition;
    case 1:
      return JointMode::kCompliant;
    case 2:
      return JointMode::kTorqueOff;
    default:
      return std::nullopt;
  }
}

// "position", "compliant", "torque off"; and one letter, P / C / T, for a compact per-joint line.
constexpr const char* to_string(JointMode mode) {
  switch (mode) {
    case JointMode::kPosition:
      return "position";
    case JointMode::kCompliant:
      return "compliant";
    case JointMode::kTorqueOff:
      return "torque off";
  }
  return "?";
}
constexpr char to_letter(JointMode mode) {
  return mode == JointMode::kPosition ? 'P' : (mode == JointMode::kCompliant ? 'C' : 'T');
}

}  // namespace tbt::robot_io
