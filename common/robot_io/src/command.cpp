#include "tbt/robot_io/command.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace tbt::robot_io {

JointTable::JointTable(std::vector<std::string> names) : names_(std::move(names)) {
  by_name_.resize(names_.size());
  for (std::size_t i = 0; i < by_name_.size(); ++i) by_name_[i] = i;
  // Stable: of equal names the first motor comes first, and find() returns it.
  std::stable_sort(by_name_.begin(), by_name_.end(),
                   [this](std::size_t a, std::size_t b) { return names_[a] < names_[b]; });
}

std::optional<std::size_t> JointTable::find(std::string_view name) const {
  const auto it = std::lower_bound(by_name_.begin(), by_name_.end(), name,
                                   [this](std::size_t motor, std::string_view n) {
                                     return std::string_view(names_[motor]) < n;
                                   });
  if (it == by_name_.end() || names_[*it] != name) return std::nullopt;
  return *it;
}

const char* to_string(Refusal refusal) {
  switch (refusal) {
    case Refusal::kNone:
      return "none";
    case Refusal::kLengthMismatch:
      return "length mismatch";
    case Refusal::kUnknownJoint:
      return "unknown joint";
    case Refusal::kNamedTwice:
      return "joint named twice";
    case Refusal::kPositionNotFinite:
      return "position not finite";
    case Refusal::kMaxVelocityInvalid:
      return "max_velocity invalid";
    case Refusal::kUnknownMode:
      return "unknown mode";
    case Refusal::kTimelineInvalid:
      return "timeline invalid";
  }
  return "?";
}

Verdict check_command(const CommandView& c, const JointTable& joints, ParsedCommand& out) {
  out.joints.clear();
  out.motion_time = 0.0;
  out.playback_rate = 0.0;
  out.slot.assign(joints.size(), -1);
  const std::size_t n = c.names.size();
  if (c.positions.size() != n || (!c.max_velocities.empty() && c.max_velocities.size() != n) ||
      (!c.modes.empty() && c.modes.size() != n)) {
    return {Refusal::kLengthMismatch, 0, 0};
  }
  const bool rate_ok = std::isfinite(c.playback_rate) && c.playback_rate >= 0.0 &&
                       c.playback_rate <= kMaxPlaybackRate;
  if (!rate_ok || !std::isfinite(c.motion_time) || (c.playback_rate > 0.0 && c.motion_time < 0.0)) {
    return {Refusal::kTimelineInvalid, n, 0};
  }
  auto refuse = [&](Refusal r, std::size_t entry, std::size_t first = 0) {
    out.joints.clear();
    std::fill(out.slot.begin(), out.slot.end(), -1);
    return Verdict{r, entry, first};
  };
  for (std::size_t i = 0; i < n; ++i) {
    const auto motor = joints.find(c.names[i]);
    if (!motor) return refuse(Refusal::kUnknownJoint, i);
    if (out.slot[*motor] >= 0) {
      return refuse(Refusal::kNamedTwice, i, static_cast<std::size_t>(out.slot[*motor]));
    }
    if (!std::isfinite(c.positions[i])) return refuse(Refusal::kPositionNotFinite, i);
    const double speed = c.max_velocities.empty() ? 0.0 : c.max_velocities[i];
    if (!std::isfinite(speed) || speed < 0.0) return refuse(Refusal::kMaxVelocityInvalid, i);
    const auto mode = c.modes.empty() ? std::optional<JointMode>(JointMode::kPosition)
                                      : joint_mode_from_code(c.modes[i]);
    if (!mode) return refuse(Refusal::kUnknownMode, i);
    out.slot[*motor] = static_cast<int>(out.joints.size());
    out.joints.push_back({*motor, c.positions[i], speed, *mode});
  }
  out.motion_time = c.playback_rate > 0.0 ? c.motion_time : 0.0;
  out.playback_rate = c.playback_rate;
  return {};
}

namespace {

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

}  // namespace

std::string describe(const Verdict& v, const CommandView& c) {
  if (v.refusal == Refusal::kTimelineInvalid) {
    return "joint_command: playback_rate " + number(c.playback_rate) + " with motion_time " +
           number(c.motion_time) + " (playback_rate: 0 to apply at once, or in (0, " +
           number(kMaxPlaybackRate) + "] with a motion_time >= 0; motion_time always finite)";
  }
  if (v.refusal != Refusal::kNone && v.refusal != Refusal::kLengthMismatch &&
      v.entry >= c.names.size()) {
    return std::string("joint_command: ") + to_string(v.refusal);  // not this command's verdict
  }
  const std::string n = std::to_string(c.names.size());
  const std::string where = v.entry < c.names.size()
                                ? "joint '" + c.names[v.entry] + "' (entry " +
                                      std::to_string(v.entry + 1) + " of " + n + ")"
                                : std::string();
  std::string what;
  switch (v.refusal) {
    case Refusal::kNone:
      return "joint_command: accepted";
    case Refusal::kTimelineInvalid:  // described above, with the command's whole timeline
      break;
    case Refusal::kLengthMismatch:
      what = n + " names but " + std::to_string(c.positions.size()) + " positions, " +
             std::to_string(c.max_velocities.size()) + " max_velocity, " +
             std::to_string(c.modes.size()) +
             " modes (max_velocity and mode: empty or one per name)";
      break;
    case Refusal::kUnknownJoint:
      what = "unknown joint '" + c.names[v.entry] + "' (entry " + std::to_string(v.entry + 1) +
             " of " + n + ")";
      break;
    case Refusal::kNamedTwice:
      what = "joint '" + c.names[v.entry] + "' named twice (entries " +
             std::to_string(v.first + 1) + " and " + std::to_string(v.entry + 1) + " of " + n + ")";
      break;
    case Refusal::kPositionNotFinite:
      what = where + ": position " + number(c.positions[v.entry]) + " is not finite";
      break;
    case Refusal::kMaxVelocityInvalid: {
      const double s = c.max_velocities[v.entry];
      what = where + ": max_velocity " + number(s) +
             (std::isfinite(s) ? " is negative (0 means the servo's own speed)" : " is not finite");
      break;
    }
    case Refusal::kUnknownMode:
      what = where + ": unknown mode " + std::to_string(c.modes[v.entry]) +
             " (0 position, 1 compliant, 2 torque off)";
      break;
  }
  return "joint_command: " + what;
}

}  // namespace tbt::robot_io
