// The joint_command contract on its own: one rule per refusal, whole or nothing, the message saying
// what and where; and the one mapping between JOINT_MODE_* and JointMode.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tbt/robot_io/joint_command.hpp"

namespace {

using namespace tbt::robot_io;
namespace tmsg = tbt_msgs::msg::dds_;

class JointCommandParse : public ::testing::Test {
 protected:
  void SetUp() override {
    auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
    ASSERT_TRUE(d) << d.error().message;
    robot_ = std::make_unique<tbt::robot::Description>(std::move(*d));
    joints_ = joint_table(*robot_);
  }
  static tmsg::JointCommand_ command(std::vector<std::string> names, std::vector<double> positions,
                                     std::vector<double> speeds = {},
                                     std::vector<std::uint8_t> modes = {}) {
    tmsg::JointCommand_ c;
    c.name(std::move(names));
    c.position(std::move(positions));
    c.max_velocity(std::move(speeds));
    c.mode(std::move(modes));
    return c;
  }
  // The refusal's message, failing the test when the command was accepted.
  std::string refused(const tmsg::JointCommand_& c,
                      tbt::ErrorCode code = tbt::ErrorCode::kInvalidArgument) {
    auto r = parse_command(c, joints_);
    EXPECT_FALSE(r) << "accepted";
    if (r) return {};
    EXPECT_EQ(r.error().code, code) << r.error().message;
    EXPECT_EQ(r.error().message.rfind("joint_command: ", 0), 0u) << r.error().message;
    return r.error().message;
  }
  std::size_t motor(const std::string& name) const { return *robot_->motor_index(name); }

  std::unique_ptr<tbt::robot::Description> robot_;
  JointTable joints_;
};

TEST_F(JointCommandParse, AValidCommandComesBackInItsOrderWithTheMotorOfEachName) {
  auto r = parse_command(
      command({"m21.rElbow", "m00.neckY"}, {0.4, 9.0}, {0.5, 0.0},
              {tbt_msgs::msg::JOINT_MODE_COMPLIANT, tbt_msgs::msg::JOINT_MODE_POSITION}),
      joints_);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r->joints.size(), 2u);
  EXPECT_EQ(r->joints[0].motor, motor("m21.rElbow"));
  EXPECT_EQ(r->joints[0].mode, JointMode::kCompliant);
  EXPECT_DOUBLE_EQ(r->joints[0].max_velocity, 0.5);
  EXPECT_EQ(r->joints[1].motor, motor("m00.neckY"));
  EXPECT_EQ(r->joints[1].mode, JointMode::kPosition);
  // Beyond the neck's limit: accepted as commanded; the robot side clamps.
  EXPECT_DOUBLE_EQ(r->joints[1].position, 9.0);
  ASSERT_EQ(r->slot.size(), robot_->motor_count());
  EXPECT_EQ(r->find(motor("m00.neckY")), &r->joints[1]);
  EXPECT_EQ(r->find(motor("m16.lShP")), nullptr);
}

TEST_F(JointCommandParse, EmptySpeedsAndModesMeanTheServosOwnSpeedInPositionMode) {
  auto r = parse_command(command({"m16.lShP"}, {0.7}), joints_);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->joints[0].mode, JointMode::kPosition);
  EXPECT_EQ(r->joints[0].max_velocity, 0.0);
  auto empty = parse_command(command({}, {}), joints_);
  ASSERT_TRUE(empty) << empty.error().message;
  EXPECT_TRUE(empty->joints.empty());
}

TEST_F(JointCommandParse, MismatchedLengthsAreRefusedWithEveryLength) {
  EXPECT_EQ(refused(command({"m00.neckY", "m16.lShP"}, {0.1})),
            "joint_command: 2 names but 1 positions, 0 max_velocity, 0 modes (max_velocity and "
            "mode: empty or one per name)");
  EXPECT_NE(refused(command({"m00.neckY"}, {0.1}, {1.0, 1.0})).find("2 max_velocity"),
            std::string::npos);
  EXPECT_NE(refused(command({"m00.neckY"}, {0.1}, {}, {0, 0})).find("2 modes"), std::string::npos);
}

TEST_F(JointCommandParse, AnUnknownJointIsRefusedByNameAndEntry) {
  EXPECT_EQ(
      refused(command({"m00.neckY", "m99.noSuchJoint"}, {0.5, 0.0}), tbt::ErrorCode::kOutOfRange),
      "joint_command: unknown joint 'm99.noSuchJoint' (entry 2 of 2)");
  // Nor is an empty name.
  EXPECT_FALSE(parse_command(command({""}, {0.0}), joints_));
}

TEST_F(JointCommandParse, AJointNamedTwiceIsRefusedWithBothEntries) {
  EXPECT_EQ(refused(command({"m00.neckY", "m16.lShP", "m00.neckY"}, {0.1, 0.2, 0.3})),
            "joint_command: joint 'm00.neckY' named twice (entries 1 and 3 of 3)");
}

TEST_F(JointCommandParse, NonFinitePositionsAreRefused) {
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity()}) {
    const std::string m = refused(command({"m16.lShP", "m00.neckY"}, {0.0, bad}));
    EXPECT_NE(m.find("joint 'm00.neckY' (entry 2 of 2): position"), std::string::npos) << m;
    EXPECT_NE(m.find("is not finite"), std::string::npos) << m;
  }
}

TEST_F(JointCommandParse, NegativeOrNonFiniteSpeedsAreRefusedAndZeroIsTheServosOwn) {
  EXPECT_EQ(refused(command({"m00.neckY"}, {0.1}, {-1.0})),
            "joint_command: joint 'm00.neckY' (entry 1 of 1): max_velocity -1 is negative (0 means "
            "the servo's own speed)");
  EXPECT_NE(refused(command({"m00.neckY"}, {0.1}, {std::nan("")})).find("is not finite"),
            std::string::npos);
  EXPECT_NE(refused(command({"m00.neckY"}, {0.1}, {std::numeric_limits<double>::infinity()}))
                .find("is not finite"),
            std::string::npos);
  // Faster than the servo is accepted as asked (the robot side caps it at the servo's).
  auto fast = parse_command(command({"m00.neckY"}, {0.1}, {50.0}), joints_);
  ASSERT_TRUE(fast) << fast.error().message;
  EXPECT_DOUBLE_EQ(fast->joints[0].max_velocity, 50.0);
}

TEST_F(JointCommandParse, AnUnknownModeIsRefused) {
  EXPECT_EQ(refused(command({"m00.neckY"}, {0.8}, {}, {7})),
            "joint_command: joint 'm00.neckY' (entry 1 of 1): unknown mode 7 (0 position, 1 "
            "compliant, 2 torque off)");
}

TEST_F(JointCommandParse, ATimelineStampIsCheckedAndZeroMeansApplyAtOnce) {
  auto c = command({"m00.neckY"}, {0.1});
  auto r = parse_command(c, joints_);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_FALSE(r->on_timeline());  // the default: no stamp, apply at once
  c.motion_time(2.5);
  c.playback_rate(0.5);
  r = parse_command(c, joints_);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->on_timeline());
  EXPECT_DOUBLE_EQ(r->motion_time, 2.5);
  EXPECT_DOUBLE_EQ(r->playback_rate, 0.5);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (auto [time, rate] : {std::pair{1.0, -1.0},
                            {1.0, nan},
                            {1.0, 101.0},
                            {-0.1, 1.0},
                            {nan, 1.0},
                            {std::numeric_limits<double>::infinity(), 1.0}}) {
    c.motion_time(time);
    c.playback_rate(rate);
    const std::string m = refused(c);
    EXPECT_NE(m.find("playback_rate"), std::string::npos) << m;
    EXPECT_NE(m.find("motion_time"), std::string::npos) << m;
  }
  c.playback_rate(0.0);  // not on a timeline, and still a time must be a number
  c.motion_time(nan);
  refused(c);
  c.motion_time(-1.0);
  EXPECT_TRUE(parse_command(c, joints_));
}

TEST_F(JointCommandParse, ARefusalLeavesNothingInTheCallersBuffer) {
  ParsedCommand out;
  ASSERT_TRUE(parse_command_into(command({"m00.neckY"}, {0.1}), joints_, out));
  ASSERT_EQ(out.joints.size(), 1u);
  EXPECT_FALSE(parse_command_into(command({"m16.lShP", "m99.x"}, {0.1, 0.2}), joints_, out));
  EXPECT_TRUE(out.joints.empty());
  EXPECT_EQ(out.find(motor("m16.lShP")), nullptr);
  // And once grown, parsing again reuses it.
  ASSERT_TRUE(parse_command_into(command({"m00.neckY", "m16.lShP"}, {0.1, 0.2}), joints_, out));
  const auto* data = out.joints.data();
  ASSERT_TRUE(parse_command_into(command({"m16.lShP", "m00.neckY"}, {0.3, 0.4}), joints_, out));
  EXPECT_EQ(out.joints.data(), data);
}

TEST(JointTable, FindsEveryNameAndNothingElse) {
  const JointTable t({"b", "a", "c"});
  EXPECT_EQ(t.find("a"), 1u);
  EXPECT_EQ(t.find("b"), 0u);
  EXPECT_EQ(t.find("c"), 2u);
  EXPECT_FALSE(t.find("d"));
  EXPECT_FALSE(t.find(""));
  EXPECT_FALSE(JointTable().find("a"));
}

TEST(JointModeCodes, MatchTheIdlConstantsBothWays) {
  for (auto [mode, code] :
       {std::pair{JointMode::kPosition, tbt_msgs::msg::JOINT_MODE_POSITION},
        std::pair{JointMode::kCompliant, tbt_msgs::msg::JOINT_MODE_COMPLIANT},
        std::pair{JointMode::kTorqueOff, tbt_msgs::msg::JOINT_MODE_TORQUE_OFF}}) {
    EXPECT_EQ(to_code(mode), code);
    EXPECT_EQ(joint_mode_from_code(code), mode);
  }
  for (int code = 3; code < 256; ++code) {
    EXPECT_FALSE(joint_mode_from_code(static_cast<std::uint8_t>(code))) << code;
  }
  EXPECT_EQ(to_letter(JointMode::kCompliant), 'C');
  EXPECT_STREQ(to_string(JointMode::kTorqueOff), "torque off");
}

}  // namespace
