#pragma once
// rt/tbt/joint_command checked against the robot's joints, whole or nothing: a pure function on
// values (no DDS, no clock), as hw/can's codec is, so it is unit-tested and fuzzed on its own.
// joint_command.hpp applies it to the topic's type and returns a tbt::Result.
//
// The rules (the same in tbt-sim and tbt-bridge, since both call this):
//   - position has one entry per name; max_velocity and mode are empty or have one per name;
//   - every name is a motor joint of the robot, and no joint is named twice;
//   - every position is finite (whatever the joint's mode: the arrays are whole); a position
//     beyond the joint's limits is accepted and clamped by the robot side (World::set_target,
//     the bridge's Safety, the board again), never refused;
//   - every max_velocity is finite and >= 0 (0: the servo's own speed; above it: the servo's);
//   - every mode is a JOINT_MODE_* code;
//   - playback_rate is 0 (apply at once) or in (0, kMaxPlaybackRate] (on a timeline); motion_time
//     is finite, and >= 0 on a timeline.
// An empty command (no names) is valid and changes nothing.
//
// No <expected> here: the fuzzer is built by clang++ 14, which cannot compile GCC 12's.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "tbt/robot_io/joint_mode.hpp"

namespace tbt::robot_io {

// A command's arrays as JointCommand_ carries them.
struct CommandView {
  std::span<const std::string> names;
  std::span<const double> positions;
  std::span<const double> max_velocities;  // empty: every joint at its servo's own speed
  std::span<const std::uint8_t> modes;     // empty: every joint JOINT_MODE_POSITION
  double motion_time = 0.0;                // s on the motion's timeline (playback_rate > 0 only)
  double playback_rate = 0.0;  // motion s per wall s; 0: not on a timeline, apply at once
};

// The fastest playback a command may claim (the editor's speed is bounded far below).
inline constexpr double kMaxPlaybackRate = 100.0;

// The robot's motor joints by name, in motor order (the order of rt/joint_states).
class JointTable {
 public:
  JointTable() = default;
  explicit JointTable(std::vector<std::string> names);
  std::size_t size() const { return names_.size(); }
  const std::string& name(std::size_t motor) const { return names_[motor]; }
  // The motor named `name`; no allocation. With duplicate names in the table, the first.
  std::optional<std::size_t> find(std::string_view name) const;

 private:
  std::vector<std::string> names_;
  std::vector<std::size_t> by_name_;  // motor indices sorted by name
};

struct JointTarget {
  std::size_t motor = 0;
  double position = 0.0;      // rad (m for a prismatic joint), as commanded: not clamped
  double max_velocity = 0.0;  // rad/s; 0 = the servo's own
  JointMode mode = JointMode::kPosition;
};

struct ParsedCommand {
  std::vector<JointTarget> joints;  // in the command's order
  double motion_time = 0.0;         // as CommandView's, checked
  double playback_rate = 0.0;
  bool on_timeline() const { return playback_rate > 0.0; }
  std::vector<int> slot;  // per motor: its index in `joints`, -1 when not named
  // The target for `motor`, or nullptr when the command does not name it.
  const JointTarget* find(std::size_t motor) const {
    return motor < slot.size() && slot[motor] >= 0 ? &joints[static_cast<std::size_t>(slot[motor])]
                                                   : nullptr;
  }
};

enum class Refusal : std::uint8_t {
  kNone,
  kLengthMismatch,      // position, max_velocity or mode does not match the names
  kUnknownJoint,        // a name that is no motor joint of the robot
  kNamedTwice,          // a joint named by two entries
  kPositionNotFinite,   // NaN or infinite position
  kMaxVelocityInvalid,  // negative, NaN or infinite max_velocity
  kUnknownMode,         // a mode byte that is no JOINT_MODE_*
  kTimelineInvalid,     // playback_rate or motion_time out of range or not finite
};
const char* to_string(Refusal refusal);

// What check_command found: nothing, or the first refused entry (0-based; `first` is the entry
// that named the joint before, for kNamedTwice).
struct Verdict {
  Refusal refusal = Refusal::kNone;
  std::size_t entry = 0;
  std::size_t first = 0;
  bool ok() const { return refusal == Refusal::kNone; }
};

// Checks `command` against `joints` and fills `out` (cleared first; left empty when refused).
// No allocation once `out` has grown to the robot's size; no exceptions.
Verdict check_command(const CommandView& command, const JointTable& joints, ParsedCommand& out);

// The refusal for a user: what and where, e.g. "joint_command: unknown joint 'm99.x' (entry 2
// of 2)". Allocates: call it only on a refusal.
std::string describe(const Verdict& verdict, const CommandView& command);

}  // namespace tbt::robot_io
