#include "tbt/robot_io/sensors.hpp"

#include <algorithm>

#include "tbt/dds/time.hpp"

namespace tbt::robot_io {

void shape(smsg::JointState_& msg, const robot::Description& robot) {
  const std::size_t n = robot.motor_count();
  msg.header().frame_id(robot.name());
  msg.name().clear();
  for (std::size_t m = 0; m < n; ++m) msg.name().push_back(robot.motor_joint(m).name);
  msg.position().assign(n, 0.0);
  msg.velocity().assign(n, 0.0);
  msg.effort().assign(n, 0.0);
}

void shape(smsg::Imu_& msg) {
  msg.header().frame_id(kImuFrame);
}

void shape(tmsg::TactileFrame_& msg, const robot::Description& robot) {
  msg.header().frame_id(robot.name());
  msg.pressure().assign(robot.sensor_count(), 0.0f);
}

bool fill(smsg::JointState_& msg, double stamp, std::span<const JointSample> joints) {
  if (joints.size() != msg.position().size() || joints.size() != msg.velocity().size() ||
      joints.size() != msg.effort().size()) {
    return false;
  }
  msg.header().stamp(dds::to_stamp(stamp));
  for (std::size_t k = 0; k < joints.size(); ++k) {
    msg.position()[k] = joints[k].position;
    msg.velocity()[k] = joints[k].velocity;
    msg.effort()[k] = joints[k].effort;
  }
  return true;
}

void fill(smsg::Imu_& msg, double stamp, const ImuSample& imu) {
  msg.header().stamp(dds::to_stamp(stamp));
  msg.orientation().x(imu.orientation[0]);
  msg.orientation().y(imu.orientation[1]);
  msg.orientation().z(imu.orientation[2]);
  msg.orientation().w(imu.orientation[3]);
  msg.angular_velocity().x(imu.angular_velocity[0]);
  msg.angular_velocity().y(imu.angular_velocity[1]);
  msg.angular_velocity().z(imu.angular_velocity[2]);
  msg.linear_acceleration().x(imu.linear_acceleration[0]);
  msg.linear_acceleration().y(imu.linear_acceleration[1]);
  msg.linear_acceleration().z(imu.linear_acceleration[2]);
}

bool fill(tmsg::TactileFrame_& msg, double stamp, std::uint64_t seq,
          std::span<const float> pressure) {
  if (pressure.size() != msg.pressure().size()) return false;
  msg.header().stamp(dds::to_stamp(stamp));
  msg.seq(seq);
  std::copy(pressure.begin(), pressure.end(), msg.pressure().begin());
  return true;
}

Result<std::unique_ptr<SensorWriters>> SensorWriters::create(dds::Participant& participant,
                                                             const robot::Description& robot) {
  std::unique_ptr<SensorWriters> s(new SensorWriters());
  auto js = participant.make_writer(topics::kJointStates);
  if (!js) return std::unexpected(js.error());
  auto imu = participant.make_writer(topics::kImu);
  if (!imu) return std::unexpected(imu.error());
  auto tac = participant.make_writer(topics::kTactile);
  if (!tac) return std::unexpected(tac.error());
  s->joint_writer_ = std::move(*js);
  s->imu_writer_ = std::move(*imu);
  s->tactile_writer_ = std::move(*tac);
  shape(s->joints_, robot);
  shape(s->imu_);
  shape(s->tactile_, robot);
  return s;
}

bool SensorWriters::write_joints(double stamp, std::span<const JointSample> joints) {
  return fill(joints_, stamp, joints) && joint_writer_->write(joints_);
}

bool SensorWriters::write_imu(double stamp, const ImuSample& imu) {
  fill(imu_, stamp, imu);
  return imu_writer_->write(imu_);
}

bool SensorWriters::write_tactile(double stamp, std::uint64_t seq,
                                  std::span<const float> pressure) {
  return fill(tactile_, stamp, seq, pressure) && tactile_writer_->write(tactile_);
}

}  // namespace tbt::robot_io
