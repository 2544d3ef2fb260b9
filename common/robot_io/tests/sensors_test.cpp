// The sensor samples the robot side publishes, filled from plain values (no DDS).
#include <gtest/gtest.h>

#include <vector>

#include "tbt/dds/time.hpp"
#include "tbt/robot_io/sensors.hpp"

namespace {

using namespace tbt::robot_io;

class SensorSamples : public ::testing::Test {
 protected:
  void SetUp() override {
    auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
    ASSERT_TRUE(d) << d.error().message;
    robot_ = std::make_unique<tbt::robot::Description>(std::move(*d));
  }
  std::unique_ptr<tbt::robot::Description> robot_;
};

TEST_F(SensorSamples, JointStatesCarryTheMotorNamesInMotorOrderAndTheValuesGiven) {
  smsg::JointState_ msg;
  shape(msg, *robot_);
  ASSERT_EQ(msg.name().size(), robot_->motor_count());
  for (std::size_t m = 0; m < robot_->motor_count(); ++m)
    EXPECT_EQ(msg.name()[m], robot_->motor_joint(m).name);
  EXPECT_EQ(msg.header().frame_id(), robot_->name());
  std::vector<JointSample> joints(robot_->motor_count());
  for (std::size_t m = 0; m < joints.size(); ++m) joints[m] = {0.1 * m, -0.2 * m, 0.3 * m};
  ASSERT_TRUE(fill(msg, 1234.5, joints));
  EXPECT_EQ(msg.header().stamp().sec(), 1234);
  EXPECT_EQ(msg.header().stamp().nanosec(), 500000000u);
  for (std::size_t m = 0; m < joints.size(); ++m) {
    EXPECT_DOUBLE_EQ(msg.position()[m], 0.1 * m);
    EXPECT_DOUBLE_EQ(msg.velocity()[m], -0.2 * m);
    EXPECT_DOUBLE_EQ(msg.effort()[m], 0.3 * m);
  }
  // A span of another size is refused and leaves the sample as it was.
  joints.pop_back();
  EXPECT_FALSE(fill(msg, 99.0, joints));
  EXPECT_EQ(msg.header().stamp().sec(), 1234);
}

TEST_F(SensorSamples, TactileFramesCarryOnePressurePerSensorAndTheSequenceGiven) {
  tmsg::TactileFrame_ msg;
  shape(msg, *robot_);
  ASSERT_EQ(msg.pressure().size(), robot_->sensor_count());
  std::vector<float> p(robot_->sensor_count(), 0.25f);
  p.front() = 1.0f;
  ASSERT_TRUE(fill(msg, 2.0, 41, p));
  EXPECT_EQ(msg.seq(), 41u);
  EXPECT_EQ(msg.pressure().front(), 1.0f);
  EXPECT_EQ(msg.pressure().back(), 0.25f);
  p.push_back(0.0f);
  EXPECT_FALSE(fill(msg, 3.0, 42, p));
  EXPECT_EQ(msg.seq(), 41u);
}

TEST_F(SensorSamples, ImuOnItsFrameWithTheQuaternionInXyzwOrder) {
  smsg::Imu_ msg;
  shape(msg);
  EXPECT_EQ(msg.header().frame_id(), kImuFrame);
  ImuSample s;
  s.orientation = {0.1, 0.2, 0.3, 0.9};
  s.angular_velocity = {1, 2, 3};
  s.linear_acceleration = {0, 0, 9.81};
  fill(msg, 5.25, s);
  EXPECT_DOUBLE_EQ(msg.orientation().x(), 0.1);
  EXPECT_DOUBLE_EQ(msg.orientation().w(), 0.9);
  EXPECT_DOUBLE_EQ(msg.angular_velocity().z(), 3.0);
  EXPECT_DOUBLE_EQ(msg.linear_acceleration().z(), 9.81);
  EXPECT_DOUBLE_EQ(tbt::dds::to_seconds(msg.header().stamp()), 5.25);
}

}  // namespace
