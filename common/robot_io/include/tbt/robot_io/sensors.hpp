#pragma once
// The sensor topics the robot side publishes (rt/joint_states, rt/imu, rt/tbt/tactile), filled
// from plain values: the simulator's world and the bridge's decoded board state go through the
// same code, so a subscriber cannot tell them apart.
//
// The fill functions are pure (unit-tested without DDS); SensorWriters owns the writers and one
// sample of each, shaped once for the robot, so publishing allocates nothing.
#include <array>
#include <cstdint>
#include <memory>
#include <span>

#include "tbt/core/error.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::robot_io {

namespace smsg = sensor_msgs::msg::dds_;
namespace tmsg = tbt_msgs::msg::dds_;

// One motor joint, as joint_states carries it.
struct JointSample {
  double position = 0.0;  // rad (m)
  double velocity = 0.0;  // rad/s (m/s)
  double effort = 0.0;    // N m (N): the servo's torque or load
};

// The IMU on the imu_link frame.
struct ImuSample {
  std::array<double, 4> orientation{0.0, 0.0, 0.0, 1.0};  // x, y, z, w: sensor frame -> world
  std::array<double, 3> angular_velocity{};               // rad/s, sensor frame
  std::array<double, 3> linear_acceleration{};            // specific force, m/s^2, sensor frame
};

inline constexpr const char* kImuFrame = "imu_link";

// Samples shaped for `robot`: frame ids, the motor names in motor order, one slot per motor or
// sensor. Done once; fill_* then only write values.
void shape(smsg::JointState_& msg, const robot::Description& robot);
void shape(smsg::Imu_& msg);
void shape(tmsg::TactileFrame_& msg, const robot::Description& robot);

// `stamp` in seconds since the epoch. False (and `msg` untouched) when the span's size is not the
// shaped one: a caller's bug, reported rather than thrown on a sensor path.
bool fill(smsg::JointState_& msg, double stamp, std::span<const JointSample> joints);
void fill(smsg::Imu_& msg, double stamp, const ImuSample& imu);
// `seq`: +1 per frame from one source; a source that knows it lost frames skips their numbers.
bool fill(tmsg::TactileFrame_& msg, double stamp, std::uint64_t seq,
          std::span<const float> pressure);

class SensorWriters {
 public:
  static Result<std::unique_ptr<SensorWriters>> create(dds::Participant& participant,
                                                       const robot::Description& robot);
  SensorWriters(const SensorWriters&) = delete;
  SensorWriters& operator=(const SensorWriters&) = delete;

  std::size_t motor_count() const { return joints_.position().size(); }
  std::size_t sensor_count() const { return tactile_.pressure().size(); }

  // Each fills its sample and writes it; false when the size is wrong or the write failed.
  // One thread at a time.
  bool write_joints(double stamp, std::span<const JointSample> joints);
  bool write_imu(double stamp, const ImuSample& imu);
  bool write_tactile(double stamp, std::uint64_t seq, std::span<const float> pressure);

 private:
  SensorWriters() = default;
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kJointStates)>>> joint_writer_;
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kImu)>>> imu_writer_;
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kTactile)>>> tactile_writer_;
  smsg::JointState_ joints_;
  smsg::Imu_ imu_;
  tmsg::TactileFrame_ tactile_;
};

}  // namespace tbt::robot_io
