#pragma once
// Between playback commands: a command on a timeline (JointCommand_.playback_rate > 0) is reached
// along a straight line from where the robot side's target stood when it arrived, over the motion
// time since the previous command divided by the rate. At 50 commands a second that turns the
// 20 ms staircase of targets into the motion's own ramp, at the cost of one command period of lag.
// A command off the timeline, the first of a playback, one after a gap longer than `max_gap`
// (a pause, a stall, a seek) or going back in motion time (a loop's wrap) is a step, as before.
//
// Pure: no clock of its own (the caller passes its `now`: simulated time in tbt-sim, the steady
// clock in tbt-bridge), no DDS; no allocation after construction.
#include <cstddef>
#include <vector>

#include "tbt/robot_io/command.hpp"

namespace tbt::robot_io {

class CommandInterpolator {
 public:
  // `motors`: the robot's motor count; `max_gap`: the longest segment, in the caller's seconds.
  explicit CommandInterpolator(std::size_t motors, double max_gap = 0.1);

  // A command checked by check_command, arrived at `now`. Joints not in position mode leave the
  // interpolation (their target is no longer this class's business).
  void accept(const ParsedCommand& command, double now);

  // Motor `motor`'s target at `now` (its last commanded position once its segment is over);
  // meaningless for a motor never commanded in position mode (see commanded()).
  double target(std::size_t motor, double now) const;
  bool commanded(std::size_t motor) const { return motors_[motor].commanded; }
  // Whether any motor's segment still runs at `now` (the caller re-reads targets while it does).
  bool moving(double now) const { return now < moving_until_; }
  // Commands accepted as segments (interpolated) and as steps.
  std::size_t segments() const { return segments_; }
  std::size_t steps() const { return steps_; }

  // Forget every target and the timeline (a reset robot, an emergency stop).
  void reset();

 private:
  struct Motor {
    double from = 0.0;
    double to = 0.0;
    double start = 0.0;
    double duration = 0.0;         // 0: a step
    std::size_t last_command = 0;  // the command count when last named; 0 never
    bool commanded = false;
  };
  std::vector<Motor> motors_;
  double max_gap_;
  std::size_t commands_ = 0;
  bool last_on_timeline_ = false;
  double last_motion_time_ = 0.0;
  double moving_until_ = 0.0;
  std::size_t segments_ = 0;
  std::size_t steps_ = 0;
};

}  // namespace tbt::robot_io
