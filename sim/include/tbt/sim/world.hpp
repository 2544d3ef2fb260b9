#pragma once
// The simulated robot: a Bullet btMultiBody built from the robot description, standing on a floor,
// with position servos (torque and speed limited), per-joint compliance, a tactile skin that reads
// contact normal forces on its patches, an IMU on its trunk, and a virtual finger.
//
// No DDS here: tbt-sim wraps it in topics, the benchmark drives it bare. Not thread-safe: one
// thread owns a World.
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "tbt/robot/description.hpp"
#include "tbt/robot_io/joint_mode.hpp"

namespace tbt::sim {

// The robot side's one mode enum (its wire codes are JointCommand_'s JOINT_MODE_*).
using JointMode = robot_io::JointMode;

struct WorldOptions {
  double step = 0.001;  // physics step, s
  // Enough for the legs on the floor to be still, with the servo rows warm-started (sim/README.md,
  // Model).
  int solver_iterations = 10;
  bool skin = true;  // compute the tactile skin (off: the bare-physics baseline)
  bool imu = true;
  // The IMU's readings are the mean over this window (its decimation filter, as an IMU sampled at
  // 1 / imu_window gives them): the acceleration is the velocity change over the window divided
  // by it, so integrating the samples gives the velocity exactly, impacts included. tbt-sim sets
  // it to its IMU's publish period.
  double imu_window = 0.01;  // s
  std::uint64_t seed = 1;          // sensor noise; same seed, same run
  double servo_gain = 0.3;         // position error closed per step by the servo's velocity loop
  double compliant_torque = 0.02;  // N m of resistance left in a compliant joint (back-drivable)
  double floor_friction = 0.9;
  // The sole pads' contact: N/m per pad and N s/m (critically damped for a sixteenth of the
  // robot's mass at about 50 Hz). Soft enough for a determinate split of the weight, stiff
  // enough that the robot sinks a tenth of a millimetre.
  double pad_stiffness = 2.0e4;
  double pad_damping = 60.0;
};

// Pads under the sole sensors: radius (capped by the patch) and how far they stand out below the
// sole, m.
inline constexpr double kPadRadius = 0.006;
inline constexpr double kPadProtrusion = 0.0005;

struct ImuReading {
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // sensor frame -> world
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();       // rad/s, sensor frame
  Eigen::Vector3d linear_acceleration = Eigen::Vector3d::Zero();    // specific force, m/s^2
};

// A virtual finger: presses `force` N along the inward normal at a point of a link for `duration`.
// What a virtual finger may do: a hand's push, not a stimulus that would wreck the simulation
// (1e30 N throws the robot over; a NaN point turns every joint state into NaN).
inline constexpr double kMaxTouchForce = 100.0;    // N: several times the robot's weight
inline constexpr double kMaxTouchDuration = 60.0;  // s
inline constexpr double kMaxTouchReach = 0.5;      // m: from the link's origin
inline constexpr double kMaxBaseReach = 100.0;     // m: a reset's base from the world's origin

struct Touch {
  int link = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();    // link frame
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // outward surface normal, link frame
  double force = 0.0;
  double duration = 0.0;
};

class World {
 public:
  static Result<std::unique_ptr<World>> create(const robot::Description& description,
                                               WorldOptions options = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  const robot::Description& description() const { return description_; }
  const WorldOptions& options() const { return options_; }

  // Robot back to `posture` (one angle per motor; empty = all zero) with its base at `base` (the
  // default: upright, feet on the floor), at rest, servos holding that posture, touches cleared.
  // The caller checks its arguments with check_reset() (a contract, like set_target's motor).
  void reset(const std::vector<double>& posture = {},
             const std::optional<Eigen::Isometry3d>& base = std::nullopt);
  // Why reset() cannot take these (empty: it can): a posture angle that is not finite or a
  // posture longer than the motors; a base whose rotation is not finite and orthonormal or whose
  // origin is not finite or farther than kMaxBaseReach from the world's origin.
  std::string check_reset(const std::vector<double>& posture,
                          const std::optional<Eigen::Isometry3d>& base) const;
  Eigen::Isometry3d standing_base() const;

  // Servo targets, clamped here to the joint limits (the one place the simulator enforces them).
  void set_target(std::size_t motor, double position, double max_velocity = 0.0);
  void set_mode(std::size_t motor, JointMode mode);
  JointMode mode(std::size_t motor) const { return modes_[motor]; }
  // Why `touch` cannot be applied (empty: it can): no link of this robot, a force outside
  // (0, kMaxTouchForce], a duration outside (0, kMaxTouchDuration], a point that is not finite or
  // farther than kMaxTouchReach from the link's origin, a zero or non-finite normal.
  std::string check_touch(const Touch& touch) const;
  // Applies it; false (and nothing applied) when check_touch refuses it.
  bool add_touch(const Touch& touch);
  // The touch at the centre of sensor `id`'s patch.
  bool touch_sensor(int id, double force, double duration);

  // One physics step. If the state comes out of it not finite (the physics diverged), the world
  // stops there: diverged() says where and step() does nothing until a reset (what the world
  // reports meanwhile may be NaN: it must not be published).
  void step();
  const std::string& diverged() const { return diverged_; }
  double time() const { return time_; }
  std::uint64_t steps() const { return steps_; }

  double joint_position(std::size_t motor) const;
  double joint_velocity(std::size_t motor) const;
  double joint_effort(std::size_t motor) const;  // servo torque applied in the last step, N m
  // Per-sensor pressure in [0,1] of full scale, noise included; refreshed by update_skin().
  const std::vector<float>& skin() const { return skin_; }
  void update_skin();
  const ImuReading& imu() const { return imu_; }
  // The sole sensors it stands on (robot::support_sensors), each with a pad under it.
  const std::vector<int>& support_pads() const { return support_pads_; }
  // Pairs of description links that may touch each other (self-contact).
  const std::vector<std::pair<int, int>>& self_contact_pairs() const { return self_pairs_; }
  // World pose of a link's URDF frame.
  Eigen::Isometry3d link_pose(int link) const;
  // Centre of mass of the whole robot, world frame.
  Eigen::Vector3d centre_of_mass() const;
  // Its velocity, world frame (m/s): Bullet's link velocities weighted by the links' masses.
  Eigen::Vector3d centre_of_mass_velocity() const;

 private:
  World(const robot::Description& d, WorldOptions o);
  Result<void> build();
  void apply_servos();
  void update_limits();
  void apply_touches();
  void update_imu();
  void check_finite();
  void accumulate_contacts();
  void find_self_collision_pairs();

  struct Impl;
  const robot::Description& description_;
  WorldOptions options_;
  std::unique_ptr<Impl> impl_;
  std::vector<JointMode> modes_;
  std::vector<int> support_pads_;
  std::vector<std::pair<int, int>> self_pairs_;
  std::vector<float> skin_;
  std::vector<double> skin_force_;  // N per sensor, accumulated over the steps since update_skin
  int skin_samples_ = 0;
  ImuReading imu_;
  double time_ = 0.0;
  std::uint64_t steps_ = 0;
  std::string diverged_;
  std::mt19937_64 rng_;
};

}  // namespace tbt::sim
