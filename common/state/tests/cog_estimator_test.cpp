// The CoG estimator against a known motion: the robot's root pose and joint angles over time
// (standing, squatting, swaying, tipping over the toes, falling freely), its IMU samples made
// from that motion (orientation, and the specific force by differentiating the IMU's position),
// and the true CoM and its velocity from the same motion.
#include "tbt/state/cog_estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

namespace tbt::state {
namespace {

const robot::Description& robot() {
  return robot::Description::shipped();
}

int motor(const char* name) {
  return *robot().motor_index(name);
}

// A motion: the joint angles and the root's world pose at time t.
struct Motion {
  std::function<std::vector<double>(double)> q;
  std::function<Eigen::Isometry3d(double, const std::vector<double>&)> root;
};

struct Truth {
  Eigen::Vector3d com, velocity;
};

Eigen::Vector3d world_com(const Motion& m, double t) {
  const auto q = m.q(t);
  return centre_of_mass(robot(), robot().forward_kinematics(q, m.root(t, q)));
}

Eigen::Isometry3d sensor_pose(const Motion& m, double t) {
  const auto q = m.q(t);
  const auto poses = robot().forward_kinematics(q, m.root(t, q));
  return poses[robot().imu().link] * robot().imu().origin;
}

Truth truth(const Motion& m, double t) {
  constexpr double h = 1e-4;
  return {world_com(m, t), (world_com(m, t + h) - world_com(m, t - h)) / (2 * h)};
}

// The IMU's sample at t: the orientation then, the specific force the mean over the sample
// period `period` before it (the velocity change over it).
ImuSample imu_at(const Motion& m, double t, double period) {
  constexpr double h = 1e-4;
  const auto sensor_velocity = [&](double at) {
    return (sensor_pose(m, at + h).translation() - sensor_pose(m, at - h).translation()) / (2 * h);
  };
  const Eigen::Isometry3d s = sensor_pose(m, t);
  const Eigen::Vector3d a = (sensor_velocity(t) - sensor_velocity(t - period)) / period;
  ImuSample imu;
  imu.orientation = Eigen::Quaterniond(s.linear());
  imu.specific_force = s.linear().transpose() * (a + Eigen::Vector3d(0, 0, kGravity));
  return imu;
}

// The root pose that keeps the left sole where it stands at the zero posture (both feet stay
// flat for a left-right symmetric posture).
Eigen::Isometry3d feet_fixed(const std::vector<double>& q) {
  static const int foot = *robot().link_index("l_foot");
  static const Eigen::Isometry3d standing = robot().forward_kinematics(
      {}, Eigen::Isometry3d(Eigen::Translation3d(0, 0, robot().standing_height())))[foot];
  return standing * robot().forward_kinematics(q)[foot].inverse();
}

struct Tracked {
  double worst_velocity = 0.0;  // m/s
  double rms_velocity = 0.0;
  double worst_height = 0.0;  // m
  double worst_xy = 0.0;      // m: the x-y odometry against the true displacement
  CogStatus last = CogStatus::kUnknown;
  std::vector<CogStatus> statuses;
};

// Samples the motion at `rate` Hz for `duration` s; errors after the first `settle` s.
Tracked track(const Motion& m, double duration, double rate = 100.0, double settle = 0.05,
              std::function<void(ImuSample&)> disturb = {}) {
  CogEstimator estimator(robot());
  Tracked r;
  const Eigen::Vector3d start = world_com(m, 0.0);
  double sum = 0.0;
  int n = 0;
  for (int k = 0; k * (1.0 / rate) <= duration + 1e-9; ++k) {
    const double t = k / rate;
    ImuSample imu = imu_at(m, t, 1.0 / rate);
    if (disturb) disturb(imu);
    const CogEstimate& e = estimator.update(t, m.q(t), imu);
    r.statuses.push_back(e.status);
    r.last = e.status;
    if (t < settle) continue;
    const Truth tr = truth(m, t);
    const double dv = (e.velocity - tr.velocity).norm();
    r.worst_velocity = std::max(r.worst_velocity, dv);
    sum += dv * dv;
    ++n;
    r.worst_height = std::max(r.worst_height, std::abs(e.position.z() - tr.com.z()));
    r.worst_xy = std::max(r.worst_xy, (e.position.head<2>() - (tr.com - start).head<2>()).norm());
  }
  r.rms_velocity = std::sqrt(sum / std::max(n, 1));
  std::printf("[cog] %s: velocity off by %.4f m/s rms, %.4f at worst; height %.2g m, x-y %.2g m\n",
              ::testing::UnitTest::GetInstance()->current_test_info()->name(), r.rms_velocity,
              r.worst_velocity, r.worst_height, r.worst_xy);
  return r;
}

std::vector<double> zero() {
  return std::vector<double>(robot().motor_count(), 0.0);
}

TEST(CogEstimator, StandingStillIsAtRestAndBalancedAtItsHeight) {
  const Motion still{[](double) { return zero(); },
                     [](double, const std::vector<double>& q) { return feet_fixed(q); }};
  const Tracked r = track(still, 1.0);
  EXPECT_LT(r.worst_velocity, 1e-6);
  EXPECT_LT(r.worst_height, 1e-6);
  EXPECT_LT(r.worst_xy, 1e-6);
  EXPECT_EQ(r.last, CogStatus::kBalanced);
}

TEST(CogEstimator, AnImuBiasAndNoiseMoveTheVelocityLittleWhileStanding) {
  const Motion still{[](double) { return zero(); },
                     [](double, const std::vector<double>& q) { return feet_fixed(q); }};
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);  // m/s^2
  const Tracked r = track(still, 2.0, 100.0, 0.05, [&](ImuSample& imu) {
    imu.specific_force += Eigen::Vector3d(0.2 + noise(rng), noise(rng), noise(rng));
  });
  // A 0.2 m/s^2 bias integrates to 0.2 x time_constant = 0.01 m/s at most, not without bound.
  EXPECT_LT(r.worst_velocity, 0.015);
  EXPECT_EQ(r.last, CogStatus::kBalanced);
}

// A squat of 0.5 rad at the hips in 0.4 s, the feet flat, and back up.
Motion squat() {
  return {[](double t) {
            auto q = zero();
            const double s = 0.5 * (1 - std::cos(2 * M_PI * t / 0.8));  // 0 -> 1 -> 0 in 0.8 s
            for (const char* side : {"l", "r"}) {
              q[motor((std::string("m") + (side[0] == 'l' ? "06.lHipP" : "12.rHipP")).c_str())] =
                  -0.5 * s;
              q[motor((std::string("m") + (side[0] == 'l' ? "07.lKnee" : "13.rKnee")).c_str())] =
                  1.0 * s;
              q[motor((std::string("m") + (side[0] == 'l' ? "08.lAnkP" : "14.rAnkP")).c_str())] =
                  -0.5 * s;
            }
            return q;
          },
          [](double, const std::vector<double>& q) { return feet_fixed(q); }};
}

TEST(CogEstimator, AFastSquatIsFollowed) {
  const Tracked r = track(squat(), 0.8);
  EXPECT_LT(r.rms_velocity, 0.005) << "worst " << r.worst_velocity;
  EXPECT_LT(r.worst_velocity, 0.02);
  EXPECT_LT(r.worst_height, 1e-6);
  EXPECT_LT(r.worst_xy, 0.002);
}

// Swaying forward and back on the ankles at 1 Hz while the arms swing and the waist turns: the
// CoM moves relative to the IMU too.
TEST(CogEstimator, SwayingOnTheAnklesIsFollowed) {
  const Motion sway{[](double t) {
                      auto q = zero();
                      q[motor("m08.lAnkP")] = q[motor("m14.rAnkP")] =
                          0.15 * std::sin(2 * M_PI * 1.0 * t);
                      q[motor("m16.lShP")] = 0.8 * std::sin(2 * M_PI * 1.3 * t);
                      q[motor("m19.rShP")] = -0.8 * std::sin(2 * M_PI * 1.3 * t);
                      q[motor("m02.waistY")] = 0.3 * std::sin(2 * M_PI * 0.6 * t);
                      return q;
                    },
                    [](double, const std::vector<double>& q) { return feet_fixed(q); }};
  const Tracked r = track(sway, 3.0);
  EXPECT_LT(r.rms_velocity, 0.005) << "worst " << r.worst_velocity;
  EXPECT_LT(r.worst_height, 1e-6);
  EXPECT_LT(r.worst_xy, 0.005);
}

// Stiff, tipping forward over the toes' edge with an angular acceleration of 6 rad/s^2.
TEST(CogEstimator, TippingOverTheToesIsFollowedAndFlaggedAsAFall) {
  // The front edge of the soles at the standing posture.
  const auto poses = robot().forward_kinematics(
      {}, Eigen::Isometry3d(Eigen::Translation3d(0, 0, robot().standing_height())));
  std::vector<Eigen::Vector3d> corners;
  box_corners(robot(), poses, corners);
  double toe = -1e9;
  for (const auto& c : corners) {
    if (c.z() < 1e-6) toe = std::max(toe, c.x());
  }
  const Eigen::Isometry3d standing(Eigen::Translation3d(0, 0, robot().standing_height()));
  const Motion tip{[](double) { return zero(); },
                   [=](double t, const std::vector<double>&) {
                     const double angle = 0.5 * 6.0 * t * t;  // rad, about +y: forward
                     return Eigen::Translation3d(toe, 0, 0) *
                            Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()) *
                            Eigen::Translation3d(-toe, 0, 0) * standing;
                   }};
  const Tracked r = track(tip, 0.5, 100.0, 0.1);
  EXPECT_LT(r.rms_velocity, 0.02) << "worst " << r.worst_velocity;
  EXPECT_LT(r.worst_height, 1e-6);
  EXPECT_EQ(r.last, CogStatus::kFalling);
}

TEST(CogEstimator, FreeFallFollowsTheImuAlone) {
  CogEstimator estimator(robot());
  const auto q = zero();
  ImuSample imu;
  estimator.update(0.0, q, imu);
  imu.specific_force.setZero();  // falling freely: the accelerometer reads nothing
  for (int k = 1; k <= 10; ++k) estimator.update(k * 0.01, q, imu);
  EXPECT_NEAR(estimator.estimate().velocity.z(), -kGravity * 0.1, 0.05);
  EXPECT_FALSE(estimator.estimate().contact);
  EXPECT_EQ(estimator.estimate().status, CogStatus::kFalling);
}

TEST(CogEstimator, ACapturePointAheadOfTheFeetIsOffBalance) {
  // A shove forward the IMU feels at once and the kinematics not yet: the velocity follows the
  // IMU within a time constant, and the capture point runs ahead of the toes.
  CogEstimator estimator(robot());
  const auto q = zero();
  ImuSample imu;
  estimator.update(0.0, q, imu);
  imu.specific_force.x() = 40.0;  // 4 g forward for 20 ms
  estimator.update(0.01, q, imu);
  const CogEstimate& e = estimator.update(0.02, q, imu);
  EXPECT_GT(e.velocity.x(), 0.2);
  const double omega = std::sqrt(kGravity / e.position.z());
  EXPECT_NEAR(e.capture_point.x(), e.position.x() + e.velocity.x() / omega, 1e-9);
  EXPECT_GT(e.support_margin, 0.0);
  EXPECT_LT(e.capture_margin, 0.0);
  EXPECT_EQ(e.status, CogStatus::kOffBalance);
}

TEST(CogEstimator, AGapOrAClockGoingBackRestartsAtRest) {
  CogEstimator estimator(robot());
  const auto q = zero();
  ImuSample imu;
  estimator.update(0.0, q, imu);
  imu.specific_force.setZero();
  estimator.update(0.01, q, imu);
  estimator.update(0.02, q, imu);
  ASSERT_LT(estimator.estimate().velocity.z(), -0.1);
  estimator.update(0.5, q, imu);  // 0.49 s later
  EXPECT_EQ(estimator.estimate().velocity.norm(), 0.0);
  estimator.update(0.51, q, imu);
  estimator.update(0.40, q, imu);  // back in time
  EXPECT_EQ(estimator.estimate().velocity.norm(), 0.0);
}

TEST(CogEstimator, APostureOfTheWrongSizeIsAContractViolation) {
  CogEstimator estimator(robot());
  const std::vector<double> q(3, 0.0);
  EXPECT_THROW(estimator.update(0.0, q, ImuSample{}), std::invalid_argument);
}

}  // namespace
}  // namespace tbt::state
