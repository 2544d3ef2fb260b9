// Between playback commands: a line over the motion-time gap for a command on a timeline, a step
// for anything else; the caller's clock only.
#include "tbt/robot_io/interpolator.hpp"

#include <gtest/gtest.h>

namespace {

using namespace tbt::robot_io;

ParsedCommand command(std::vector<std::pair<std::size_t, double>> joints, double motion_time,
                      double rate, JointMode mode = JointMode::kPosition) {
  ParsedCommand c;
  for (auto [motor, position] : joints) c.joints.push_back({motor, position, 0.0, mode});
  c.motion_time = motion_time;
  c.playback_rate = rate;
  return c;
}

TEST(CommandInterpolator, PlaybackCommandsAreJoinedByTheMotionsLineNotAStaircase) {
  CommandInterpolator in(3);
  in.accept(command({{0, 0.0}, {1, 1.0}}, 0.00, 1.0), 10.00);  // the first: a step
  EXPECT_DOUBLE_EQ(in.target(0, 10.00), 0.0);
  EXPECT_FALSE(in.moving(10.00));
  in.accept(command({{0, 0.2}, {1, 0.8}}, 0.02, 1.0), 10.02);
  EXPECT_TRUE(in.moving(10.025));
  EXPECT_NEAR(in.target(0, 10.02), 0.0, 1e-12);  // from where it stood
  EXPECT_NEAR(in.target(0, 10.03), 0.1, 1e-12);  // half way, half the gap later
  EXPECT_NEAR(in.target(1, 10.03), 0.9, 1e-12);
  EXPECT_NEAR(in.target(0, 10.04), 0.2, 1e-12);  // there one period on
  EXPECT_NEAR(in.target(0, 11.00), 0.2, 1e-12);  // and it stays
  EXPECT_FALSE(in.moving(10.04));
  EXPECT_FALSE(in.commanded(2));
  EXPECT_EQ(in.segments(), 1u);
  EXPECT_EQ(in.steps(), 1u);
}

TEST(CommandInterpolator, TheGapIsMotionTimeOverTheRate) {
  CommandInterpolator in(1);
  in.accept(command({{0, 0.0}}, 1.00, 0.5), 0.0);
  in.accept(command({{0, 1.0}}, 1.01, 0.5), 0.02);  // 10 ms of motion at half speed: 20 ms
  EXPECT_NEAR(in.target(0, 0.03), 0.5, 1e-12);
  EXPECT_NEAR(in.target(0, 0.04), 1.0, 1e-12);
}

TEST(CommandInterpolator, AnEarlyCommandContinuesFromWhereTheLineIs) {
  CommandInterpolator in(1);
  in.accept(command({{0, 0.0}}, 0.00, 1.0), 0.00);
  in.accept(command({{0, 1.0}}, 0.02, 1.0), 0.02);
  // The next arrives 10 ms early (jitter): it starts from 0.5, not from 1.0, and never jumps.
  in.accept(command({{0, 2.0}}, 0.04, 1.0), 0.03);
  EXPECT_NEAR(in.target(0, 0.03), 0.5, 1e-12);
  EXPECT_NEAR(in.target(0, 0.04), 1.25, 1e-12);
  EXPECT_NEAR(in.target(0, 0.05), 2.0, 1e-12);
}

TEST(CommandInterpolator, OffTheTimelineAGapABackwardTimeOrANewJointIsAStep) {
  CommandInterpolator in(2, 0.1);
  in.accept(command({{0, 0.0}}, 0.0, 1.0), 0.0);
  in.accept(command({{0, 1.0}}, 0.0, 0.0), 0.02);  // apply at once (a slider, a preview)
  EXPECT_DOUBLE_EQ(in.target(0, 0.02), 1.0);
  in.accept(command({{0, 1.0}}, 0.00, 1.0), 0.04);
  in.accept(command({{0, 2.0}}, 0.50, 1.0), 0.54);  // a 0.5 s gap: a seek or a stall
  EXPECT_DOUBLE_EQ(in.target(0, 0.54), 2.0);
  in.accept(command({{0, 3.0}}, 0.10, 1.0), 0.56);  // back in motion time: a loop's wrap
  EXPECT_DOUBLE_EQ(in.target(0, 0.56), 3.0);
  in.accept(command({{0, 3.5}, {1, 7.0}}, 0.12, 1.0), 0.58);  // joint 1 joins: its old target
  EXPECT_DOUBLE_EQ(in.target(1, 0.58), 7.0);                  // is no start for a line
  EXPECT_NEAR(in.target(0, 0.59), 3.25, 1e-12);               // joint 0 continues its line
  EXPECT_EQ(in.segments(), 1u);
  EXPECT_EQ(in.steps(), 5u);
}

TEST(CommandInterpolator, AJointLeavingPositionModeOrAResetForgetsItsTarget) {
  CommandInterpolator in(1);
  in.accept(command({{0, 0.0}}, 0.00, 1.0), 0.00);
  in.accept(command({{0, 1.0}}, 0.02, 1.0, JointMode::kCompliant), 0.02);
  EXPECT_FALSE(in.commanded(0));
  in.accept(command({{0, 1.0}}, 0.04, 1.0), 0.04);  // stiff again: from where it is told, a step
  EXPECT_DOUBLE_EQ(in.target(0, 0.04), 1.0);
  in.reset();
  EXPECT_FALSE(in.commanded(0));
  EXPECT_FALSE(in.moving(0.0));
}

}  // namespace
