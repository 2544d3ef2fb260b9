#pragma once
// The simulated robot: a Bullet btMultiBody built from the robot description, standing on a floor,
// with position servos (torque and speed limited), per-joint compliance, a tactile skin that reads
// contact normal forces on its patches, an IMU on its trunk, and a virtual finger.
//
// No DDS here: tbt-sim wraps it in topics, the benchmark drives it bare. Not thread-safe: one
// thread owns a World.
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <string_view>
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
  double imu_window = 0.01;        // s
  std::uint64_t seed = 1;          // sensor noise; same seed, same run
  double servo_gain = 0.3;         // position error closed per step by the servo's velocity loop
  double compliant_torque = 0.02;  // N m of resistance left in a compliant joint (back-drivable)
  double floor_friction = 0.9;
  // The sole pads' contact: N/m per pad and N s/m (critically damped for a sixteenth of the
  // robot's mass at about 50 Hz). Soft enough for a determinate split of the weight, stiff
  // enough that the robot sinks a tenth of a millimetre.
  double pad_stiffness = 2.0e4;
  double pad_damping = 60.0;

  // The model's cost options (sim/README.md, Benchmark: what each buys, what it changes, what
  // the physics checks say). The defaults are the fastest that pass every check; "classic"
  // (parse_model) is the model before them.
  //
  // The solver's work, the same physics: each of these, off, is Bullet's own way to the same
  // rows (to the bit, or to float rounding), kept for the benchmark's comparison.
  // - Servo and joint-limit rows as Bullet's classes make them, naming the multibody as both of a
  //   row's bodies (body B's Jacobian part all zeros): twice the solver's work per row (a pass
  //   over the tree per body). Off: the rows name one body; the physics to the bit.
  bool two_body_joint_rows = false;
  // - The contact rows of a link with more than six (a foot on its eight pads: 24) from the
  //   link's six unit responses, computed once a step, instead of a pass over the tree per row;
  //   the same rows to float rounding.
  bool link_contact_responses = true;
  // - The friction cone's clip as Bullet computes it (the angle of the two friction impulses by
  //   an atan2, then its sine and cosine, per contact per iteration) instead of the same point by
  //   one square root.
  bool bullet_friction_cone = false;
  //
  // The model:
  // - Links fixed to a parent with mass of their own (a hand, a pad) become part of the parent's
  //   Bullet body (combined mass, centre of mass and inertia; their boxes and pads in its compound
  //   shape): 22 links instead of 28 for every pass over the tree. The skin and self-contact
  //   still tell them apart (each contact's child shape names its link). The same rigid body;
  //   the products of inertia the merge adds (about 1 % of the parent's) are dropped, as the
  //   description's own are.
  bool merge_fixed_links = true;
  // - A sphere (a sole pad) against a box (the floor, a link) by Bullet's sphere-box algorithm:
  //   the box's closest point to the sphere's centre, in closed form, instead of GJK's iterative
  //   search for the same point. (Bullet leaves it out of its default configuration as "buggy":
  //   it once mishandled a sphere whose centre is inside the box, 5.5 mm into the floor for a
  //   pad; 3.24 handles that case.)
  bool sphere_box_contacts = true;
  // - Friction rows per contact: 2 (Bullet's two directions, clipped to a cone) or 1: a pad's one
  //   direction alternates between its patch's u and v axes over the sole (a checkerboard, so
  //   each foot holds in both directions and in yaw, with half its pads' friction each way), any
  //   other contact's follows its sliding velocity.
  int friction_directions = 2;
  // - How a position servo acts on its joint:
  enum class ServoModel {
    // A motor row in the solver (implicit: it reaches its loop's speed within the step, against
    // whatever holds the joint, up to its torque): one solver row per motor.
    kConstraint,
    // Joints on the path from the root to a sole pad (the legs) keep their rows; the others are
    // driven by an explicit joint torque (kTorque).
    kTorqueOffLegs,
    // Every servo an explicit joint torque from the same velocity loop, clamped to the joint's
    // effort, its gain set from the joint's own inertia: no solver row. Its joint limits then
    // make their rows before the joint reaches them (nothing else holds it within the step).
    kTorque,
  };
  ServoModel servo_model = ServoModel::kConstraint;
  // kTorque*: the fraction of the speed error an explicit servo closes per step at the joint's
  // free inertia (1 = dead-beat for the joint alone); more inertia behind the joint (a foot on the
  // floor) closes less.
  double torque_servo_gain = 0.5;
};

// A model variant as the benchmark, the tests (TBT_SIM_MODEL) and tbt-sim (--model) spell it:
// comma-separated, applied in order to `options`: default (nothing), classic (the model before
// the cost options: rows=bullet, responses=bullet, cone=bullet, merge=0, pads=gjk),
// rows=bullet|one-body (two_body_joint_rows), responses=bullet|link (link_contact_responses),
// cone=bullet|sqrt (bullet_friction_cone), merge or merge=0|1 (merge_fixed_links),
// pads=gjk|sphere-box (sphere_box_contacts), friction=1|2 (friction_directions),
// servo=row|legs|torque (ServoModel kConstraint, kTorqueOffLegs, kTorque), gain=X
// (torque_servo_gain), rate=HZ (step = 1 / HZ), iterations=N, loop=X (servo_gain).
// Empty when it is understood; otherwise what is wrong (and `options` may be half changed).
std::string parse_model(std::string_view spec, WorldOptions& options);
// The same spelling of `options`' model (what differs from WorldOptions{}); "default" if nothing.
std::string describe_model(const WorldOptions& options);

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

// World::hold: a steady hand on the trunk, a spring and damper pulling the base back to where it
// was held (N/m, N s/m; N m/rad, N m s/rad). A 10 N push then moves the trunk about 3 mm, where
// free it throws the 2.8 kg robot over; the weight stays on the feet while they stand.
inline constexpr double kHoldStiffness = 3000.0;
inline constexpr double kHoldDamping = 120.0;
inline constexpr double kHoldAngularStiffness = 60.0;
inline constexpr double kHoldAngularDamping = 3.0;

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
  // Applies it; false (and nothing applied) when check_touch refuses it. A finger still pressing
  // at the same place of the link (within 1 mm) is renewed instead: its force and normal become
  // `touch`'s and it presses `touch.duration` from now (a press held by repeated stimuli).
  bool add_touch(const Touch& touch);
  // Lifts the finger pressing at `point` of `link` (over the 50 ms ramp); false when none does
  // (it ended already, or never pressed there).
  bool lift_touch(int link, const Eigen::Vector3d& point);
  // The touch at the centre of sensor `id`'s patch.
  bool touch_sensor(int id, double force, double duration);

  // A steady hand on the trunk, as a person's other hand holds the robot while a finger presses:
  // from now on the base is pulled back to the pose it has now (kHold*), until hold(false). A
  // reset keeps the hand, on the pose reset to.
  void hold(bool on);
  bool held() const { return held_; }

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
  // How near the floor the body comes, feet aside: the link, other than those the robot stands
  // on (the links of its support pads), whose collision boxes reach lowest, and the height of its
  // lowest box corner (m; the floor is z = 0). A robot lying on the floor rests on such a link; one
  // on its feet, however far it bends, does not. No such link: -1 and +infinity.
  struct Clearance {
    int link = -1;
    double height = std::numeric_limits<double>::infinity();
  };
  Clearance body_clearance() const;
  // Its velocity, world frame (m/s): Bullet's link velocities weighted by the links' masses.
  Eigen::Vector3d centre_of_mass_velocity() const;

 private:
  World(const robot::Description& d, WorldOptions o);
  Result<void> build();
  void apply_servos();
  void apply_torque_servo(std::size_t motor, double position, double velocity);
  void update_servo_inertia();
  void update_limits();
  void apply_touches();
  void apply_hold();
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
  std::vector<bool> foot_links_;  // per description link: it carries a support pad
  std::vector<std::pair<int, int>> self_pairs_;
  std::vector<float> skin_;
  std::vector<double> skin_force_;  // N per sensor, accumulated over the steps since update_skin
  int skin_samples_ = 0;
  ImuReading imu_;
  double time_ = 0.0;
  std::uint64_t steps_ = 0;
  bool held_ = false;
  std::string diverged_;
  std::mt19937_64 rng_;
};

}  // namespace tbt::sim
