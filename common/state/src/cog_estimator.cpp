#include "tbt/state/cog_estimator.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace tbt::state {

const char* to_string(CogStatus status) {
  switch (status) {
    case CogStatus::kUnknown:
      return "unknown";
    case CogStatus::kBalanced:
      return "balanced";
    case CogStatus::kOffBalance:
      return "off balance";
    case CogStatus::kFalling:
      return "falling";
  }
  return "?";
}

void assess_support(const CogEstimatorOptions& options, CogEstimate& e) {
  const Point2 projection = e.position.head<2>();
  const double height = std::max(e.position.z(), options.min_height);
  e.capture_point = projection + e.velocity.head<2>() / std::sqrt(kGravity / height);
  if (e.support.empty()) {
    e.support_margin = e.capture_margin = 0.0;
    e.status = CogStatus::kFalling;
    return;
  }
  e.support_margin = depth_in(e.support, projection);
  e.capture_margin = depth_in(e.support, e.capture_point);
  const double over_footprint =
      e.footprint.empty() ? e.support_margin : depth_in(e.footprint, projection);
  if (!e.contact || over_footprint < -options.falling_margin ||
      e.velocity.z() < -options.falling_speed) {
    e.status = CogStatus::kFalling;
  } else if (e.capture_margin < 0.0) {
    e.status = CogStatus::kOffBalance;
  } else {
    e.status = CogStatus::kBalanced;
  }
}

CogEstimator::CogEstimator(const robot::Description& robot, CogEstimatorOptions options)
    : robot_(robot), options_(options) {
  if (!(options_.time_constant > 0.0) || !(options_.support_band >= 0.0) ||
      !(options_.max_gap > 0.0) || !(options_.min_height > 0.0)) {
    throw std::invalid_argument("CogEstimator: time constant, gap and height must be > 0");
  }
  poses_.reserve(robot.links().size());
  std::size_t boxes = 0;
  for (const auto& link : robot.links()) boxes += link.collision.size();
  corners_.reserve(8 * boxes);
  previous_corners_.reserve(8 * boxes);
  hull_.reserve(3 * 8 * boxes);
  footprint_.reserve(3 * 8 * boxes);
  estimate_.support.reserve(8 * boxes);
  estimate_.footprint.reserve(8 * boxes);
}

const CogEstimate& CogEstimator::update(double t, std::span<const double> q, const ImuSample& imu) {
  if (q.size() != robot_.motor_count()) {
    throw std::invalid_argument("CogEstimator::update: " + std::to_string(q.size()) +
                                " positions for " + std::to_string(robot_.motor_count()) +
                                " motors");
  }
  // The root's orientation in the world: the IMU's, less where the IMU sits on the robot.
  robot_.forward_kinematics(q, Eigen::Isometry3d::Identity(), poses_);
  const auto& mount = robot_.imu();
  const Eigen::Isometry3d sensor_in_root = poses_[mount.link] * mount.origin;
  const Eigen::Matrix3d world_from_root =
      imu.orientation.normalized().toRotationMatrix() * sensor_in_root.linear().transpose();
  // Every point below: root at the origin, world axes.
  const Eigen::Vector3d com = world_from_root * centre_of_mass(robot_, poses_);
  const Eigen::Vector3d sensor = world_from_root * sensor_in_root.translation();
  previous_corners_.swap(corners_);
  box_corners(robot_, poses_, corners_);
  for (Eigen::Vector3d& c : corners_) c = world_from_root * c;
  std::size_t lowest = 0;
  const double floor = support_polygon(corners_, options_.support_band, hull_, &lowest);
  const bool has_floor = !corners_.empty();

  const Eigen::Vector3d specific = imu.orientation.normalized() * imu.specific_force;
  const Eigen::Vector3d acceleration = specific - Eigen::Vector3d(0.0, 0.0, kGravity);
  const bool contact = specific.norm() >= options_.free_fall && has_floor;
  const Eigen::Vector3d arm = com - sensor;

  footprint(corners_, floor, options_.support_band, footprint_);

  CogEstimate& e = estimate_;
  const double dt = t - e.t;
  bool restart = !started_ || !(dt > 0.0) || dt > options_.max_gap ||
                 previous_corners_.size() != corners_.size();
  // The kinematic velocity: the CoM relative to the body point lowest now, that point taken to
  // stay on the floor, over the last sample.
  const Eigen::Vector3d kinematic =
      restart ? Eigen::Vector3d::Zero()
              : Eigen::Vector3d(((com - corners_[lowest]) - (com_ - previous_corners_[lowest])) / dt);
  if (kinematic.norm() > options_.max_speed) restart = true;  // a jump, not a motion
  if (restart) {
    // A first sample: at rest, x-y 0 under the CoM.
    started_ = true;
    fresh_ = true;
    e.position = Eigen::Vector3d(0.0, 0.0, has_floor ? com.z() - floor : 0.0);
    e.velocity.setZero();
    arm_rate_.setZero();
  } else {
    const Eigen::Vector3d arm_rate = (arm - imu_arm_) / dt;
    // The IMU's path: its point's velocity change over the sample (its reading is the mean over
    // the sample period), plus how the CoM moved relative to it.
    Eigen::Vector3d predicted = e.velocity + acceleration * dt + (arm_rate - arm_rate_);
    if (contact) {
      // The kinematic velocity is the mean over the sample, the velocity at its middle: it
      // corrects the prediction's middle, so the estimate does not lag by half a sample. The
      // sample after a start has no velocity of its own to carry: the kinematics give it.
      const Eigen::Vector3d step = predicted - e.velocity;
      if (fresh_) {
        predicted = kinematic + 0.5 * step;
      } else {
        const Eigen::Vector3d innovation = kinematic - (e.velocity + 0.5 * step);
        const double gain = dt / (options_.time_constant + dt);
        predicted += gain * innovation;
      }
    }
    fresh_ = false;
    const Eigen::Vector3d before = e.velocity;
    e.velocity = predicted;
    arm_rate_ = arm_rate;
    e.position.head<2>() += 0.5 * (before + e.velocity).head<2>() * dt;
    e.position.z() =
        contact ? com.z() - floor : e.position.z() + 0.5 * (before + e.velocity).z() * dt;
  }
  e.t = t;
  e.contact = contact;
  com_ = com;
  imu_arm_ = arm;

  // The support in the odometry frame, then the margins and the status there.
  const Point2 shift = e.position.head<2>() - com.head<2>();
  e.support.clear();
  for (const Point2& p : hull_) e.support.push_back(p + shift);
  e.footprint.clear();
  for (const Point2& p : footprint_) e.footprint.push_back(p + shift);
  assess_support(options_, e);
  return e;
}

}  // namespace tbt::state
