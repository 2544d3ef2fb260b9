#include "tbt/robot_io/interpolator.hpp"

#include <algorithm>

namespace tbt::robot_io {

CommandInterpolator::CommandInterpolator(std::size_t motors, double max_gap)
    : motors_(motors), max_gap_(max_gap) {}

void CommandInterpolator::accept(const ParsedCommand& command, double now) {
  ++commands_;
  double duration = 0.0;
  if (command.on_timeline() && last_on_timeline_ && command.motion_time > last_motion_time_) {
    const double gap = (command.motion_time - last_motion_time_) / command.playback_rate;
    if (gap <= max_gap_) duration = gap;
  }
  last_on_timeline_ = command.on_timeline();
  last_motion_time_ = command.motion_time;
  bool any_segment = false;
  for (const auto& j : command.joints) {
    if (j.motor >= motors_.size()) continue;  // a table larger than this robot: not ours
    Motor& m = motors_[j.motor];
    if (j.mode != JointMode::kPosition) {
      m = Motor{};
      continue;
    }
    // Only a joint the previous command also named continues its line; one that joins later
    // has an old target, and goes straight to the new one.
    const bool continues = m.commanded && m.last_command + 1 == commands_ && duration > 0.0;
    m.from = continues ? target(j.motor, now) : j.position;
    m.to = j.position;
    m.start = now;
    m.duration = continues ? duration : 0.0;
    m.last_command = commands_;
    m.commanded = true;
    any_segment = any_segment || continues;
  }
  if (any_segment) {
    ++segments_;
    moving_until_ = std::max(moving_until_, now + duration);
  } else {
    ++steps_;
  }
}

double CommandInterpolator::target(std::size_t motor, double now) const {
  const Motor& m = motors_[motor];
  if (m.duration <= 0.0 || now >= m.start + m.duration) return m.to;
  if (now <= m.start) return m.from;
  return m.from + (m.to - m.from) * ((now - m.start) / m.duration);
}

void CommandInterpolator::reset() {
  std::fill(motors_.begin(), motors_.end(), Motor{});
  commands_ = 0;
  last_on_timeline_ = false;
  last_motion_time_ = 0.0;
  moving_until_ = 0.0;
}

}  // namespace tbt::robot_io
