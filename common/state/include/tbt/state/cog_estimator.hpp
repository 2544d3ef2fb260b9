#pragma once
// The centre of mass (CoG) and its velocity, estimated from what a real robot measures: its joint
// angles and its IMU. Nothing from a simulator's ground truth.
//
// - Position: forward kinematics of the URDF at the measured angles, the root turned by the IMU's
//   orientation (the frame's z is up along gravity, its heading the IMU's). The height is over
//   the lowest point of the robot (the floor it stands on); x-y is leg odometry: the lowest body
//   point is taken to stay put on the floor, so the CoM moves by what it moves relative to it,
//   0 under the CoM where the estimate started.
// - Velocity: a complementary filter. The kinematic velocity (the CoM relative to that floor
//   point, differenced over one sample with the same body point at both ends, so a change of the
//   lowest point does not jump) is right on average but lags and is only true while the robot
//   touches the floor; the IMU's acceleration (specific force turned to the world, gravity taken
//   off; each sample the mean over its period), carried from the IMU to the CoM by the
//   kinematics, has no lag but drifts. The velocity
//   follows the IMU and is pulled toward the kinematics with the time constant `time_constant`;
//   in free fall (specific force near 0) it follows the IMU alone.
// - Support: the x-y hull of the collision-box corners within `support_band` of the lowest; the
//   margins of the CoM's projection and of the capture point (Pratt's instantaneous capture
//   point, position + velocity / sqrt(g / height)) inside it; the state (CogStatus): falling
//   when the CoM's projection has left the footprint of what touches the floor (the whole foot
//   even when only its toes do), or it drops fast, or falls freely.
//
// Pure: the caller's clock (each sample's stamp), no DDS; no allocation per update once the first
// has sized the buffers.
#include <Eigen/Geometry>
#include <span>
#include <vector>

#include "tbt/robot/description.hpp"
#include "tbt/state/support.hpp"

namespace tbt::state {

inline constexpr double kGravity = 9.80665;  // m/s^2

// The CogState_.state codes (tbt_msgs COG_*), as an enum of this library's own.
enum class CogStatus {
  kUnknown = 0,     // nothing estimated yet
  kBalanced = 1,    // the capture point inside the support
  kOffBalance = 2,  // the capture point outside it, the CoM's projection inside
  kFalling = 3,     // the projection outside the footprint, the CoM dropping, or free fall
};
const char* to_string(CogStatus status);  // "unknown", "balanced", "off balance", "falling"

struct ImuSample {
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // sensor frame -> world, unit
  // m/s^2, sensor frame: the mean over the sample period that ends at the sample's stamp (an
  // IMU's decimation filter; tbt-sim's IMU gives it so), so that integrating the samples gives
  // the velocity change, impacts included.
  Eigen::Vector3d specific_force = Eigen::Vector3d(0.0, 0.0, kGravity);
};

struct CogEstimate {
  double t = 0.0;                                      // s: the stamp of the sample it is at
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m, odometry frame (z: over the floor)
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // m/s
  Point2 capture_point = Point2::Zero();                         // m, odometry frame, on the floor
  std::vector<Point2> support;  // the support polygon, odometry frame, counter-clockwise
  // The footprint of the boxes that touch the floor (support.hpp, footprint()), same frame: the
  // CoM over it is not falling even when the contact is an edge (rocking onto the toes).
  std::vector<Point2> footprint;
  double support_margin = 0.0;  // m (< 0 outside)
  double capture_margin = 0.0;  // m
  bool contact = false;         // touching the floor (not in free fall)
  CogStatus status = CogStatus::kUnknown;
};

struct CogEstimatorOptions {
  double time_constant = 0.05;   // s: the IMU's integration trusted over the kinematics for this
  double support_band = 0.005;   // m: corners this close to the lowest carry the robot
  double free_fall = 3.0;        // m/s^2: |specific force| below this is free fall (no contact)
  double falling_margin = 0.01;  // m: the projection this far outside the footprint is a fall
  double falling_speed = 0.8;    // m/s: the CoM dropping faster than this is a fall
  // m/s: a kinematic velocity faster than this is no motion but a jump of the posture (the
  // simulator reset, a glitch of the encoders): the estimate restarts there.
  double max_speed = 5.0;
  double max_gap = 0.1;  // s: samples further apart (or a clock going back) restart the estimate
  double min_height = 0.05;  // m: the height the capture point's pendulum uses at least
};

// From e.position (x-y over the floor, z the height), e.velocity, e.contact, e.support and
// e.footprint (the same frame; an empty footprint: the support's): e.capture_point, both margins
// and e.status. No support at all (nothing near the floor): margins 0 and falling. The estimator's last step, and what tbt-sim's ground truth uses
// to be judged by the same rules.
void assess_support(const CogEstimatorOptions& options, CogEstimate& e);

class CogEstimator {
 public:
  explicit CogEstimator(const robot::Description& robot, CogEstimatorOptions options = {});

  // The estimate at the joint_states sample of stamp `t` (s), motor positions `q` (motor order,
  // motor_count() of them: a contract), with the IMU's sample of that time.
  const CogEstimate& update(double t, std::span<const double> q, const ImuSample& imu);
  const CogEstimate& estimate() const { return estimate_; }
  // Forgets the history: the next update starts afresh (velocity 0, x-y 0 under the CoM; the
  // one after takes the kinematic velocity as it is).
  void reset() { started_ = false; }

 private:
  const robot::Description& robot_;
  CogEstimatorOptions options_;
  std::vector<Eigen::Isometry3d> poses_;
  std::vector<Eigen::Vector3d> corners_, previous_corners_;
  std::vector<Point2> hull_, footprint_;
  CogEstimate estimate_;
  bool started_ = false;
  bool fresh_ = false;                                  // the last sample started the estimate
  Eigen::Vector3d com_ = Eigen::Vector3d::Zero();       // the last CoM, root at 0, world axes
  Eigen::Vector3d imu_arm_ = Eigen::Vector3d::Zero();   // CoM minus IMU position, same frame
  Eigen::Vector3d arm_rate_ = Eigen::Vector3d::Zero();  // its rate of change
};

}  // namespace tbt::state
