#pragma once
// One robot description — a URDF (links, joints, limits, masses, box geometry) plus a skin map
// (tactile sensor patches) — read by the simulator, the bridge, the interpreter and the editor
// alike. A second robot is a second description directory, not new code: nothing here knows how
// many motors or sensors there are.
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "tbt/core/error.hpp"

namespace tbt::robot {

// An axis-aligned box in its link's frame (after `origin`), as the URDF <collision><box> gives it.
struct Box {
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // link frame -> box centre frame
  Eigen::Vector3d size = Eigen::Vector3d::Zero();            // full edge lengths, m
};

struct Inertial {
  double mass = 0.0;                                  // kg, > 0
  Eigen::Vector3d com = Eigen::Vector3d::Zero();      // centre of mass in the link frame, m
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about the COM, link axes, kg m^2
};

struct Link {
  std::string name;
  int parent_joint = -1;          // index into Description::joints(); -1 for the root link
  std::vector<int> child_joints;  // indices into Description::joints()
  Inertial inertial;
  std::vector<Box> collision;  // may be empty (no contact)
};

enum class JointType { kRevolute, kContinuous, kPrismatic, kFixed };

struct Joint {
  std::string name;  // e.g. "m12.rHipP"
  JointType type = JointType::kFixed;
  int parent_link = -1;  // index into Description::links()
  int child_link = -1;
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // parent link frame -> joint frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();           // unit, joint frame
  double lower = 0.0;         // rad (or m); for continuous joints -inf
  double upper = 0.0;         // rad (or m); for continuous joints +inf
  double max_effort = 0.0;    // servo torque limit, N m (> 0 for actuated joints)
  double max_velocity = 0.0;  // servo speed limit, rad/s (> 0 for actuated joints)
  double damping = 0.0;       // N m s / rad
  double friction = 0.0;      // N m
  int motor = -1;             // index into Description::motors(); -1 when not actuated
};

struct Sensor {
  int id = -1;                                       // == its index in Description::sensors()
  std::string name;                                  // e.g. "s00.lHipB"
  int link = -1;                                     // index into Description::links()
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // patch centre, link frame, m (on the surface)
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit outward normal, link frame
  Eigen::Vector2d size = Eigen::Vector2d::Zero();     // patch extent in its plane, m (u, v)
  Eigen::Vector3d u_axis = Eigen::Vector3d::UnitX();  // unit, in the patch plane; v = normal x u
  double full_scale = 0.0;                            // N that reads 1.0
  double noise = 0.0;  // standard deviation of the reading, fraction of full scale
};

struct Imu {
  int link = -1;                                             // index into Description::links()
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // link frame -> sensor frame
};

// The pose of a joint's child link frame in its parent link frame at joint position `position`
// (rad or m): origin * rotation about (or translation along) the axis. Fixed joints ignore it.
Eigen::Isometry3d joint_transform(const Joint& joint, double position);

class Description {
 public:
  // The skin.csv format version this build reads (see common/robot/README.md).
  static constexpr int kSkinFormatVersion = 1;

  // Loads `<dir>/robot.urdf` and `<dir>/skin.csv` (or, given a .urdf file, the skin.csv beside
  // it) and validates them. Every error names the file, the element (joint/link name, or the CSV
  // line and field) and what is wrong, e.g.
  //   "skin.csv:14: field 'link': link 'lHandX' is not in robot.urdf".
  static Result<Description> load(const std::filesystem::path& dir_or_urdf);
  // The robot shipped with this build (TBT_DEFAULT_ROBOT), loaded once: for tests and benchmarks.
  // A broken installation is a contract violation (std::runtime_error with the load's message).
  static const Description& shipped();

  const std::string& name() const { return name_; }  // URDF <robot name>
  const std::filesystem::path& directory() const { return directory_; }
  const std::filesystem::path& urdf_path() const { return urdf_path_; }
  const std::filesystem::path& skin_path() const { return skin_path_; }
  // Links in tree order: links_[0] is the root and every link comes after its parent.
  const std::vector<Link>& links() const { return links_; }
  const std::vector<Joint>& joints() const { return joints_; }  // every URDF joint, fixed included
  // Motors are the actuated (revolute, continuous, prismatic) joints, numbered in file order.
  const std::vector<int>& motors() const { return motors_; }  // joint index per motor, file order
  const std::vector<Sensor>& sensors() const { return sensors_; }
  const Imu& imu() const { return imu_; }

  std::size_t motor_count() const { return motors_.size(); }
  std::size_t sensor_count() const { return sensors_.size(); }
  const Joint& motor_joint(std::size_t motor) const { return joints_[motors_[motor]]; }

  std::optional<int> link_index(std::string_view name) const;
  std::optional<int> joint_index(std::string_view name) const;
  std::optional<int> motor_index(std::string_view name) const;  // by joint name
  std::optional<int> sensor_index(std::string_view name) const;

  double total_mass() const;

  // Link poses (indexed like links()) with the root at `root` and motor i at motor_positions[i];
  // an empty span means every joint at 0. A span of another size than motor_count() is a
  // programming error (std::invalid_argument).
  std::vector<Eigen::Isometry3d> forward_kinematics(
      std::span<const double> motor_positions = {},
      const Eigen::Isometry3d& root = Eigen::Isometry3d::Identity()) const;
  // The same into `poses` (resized to links().size(); no allocation once it has that capacity):
  // for a loop at the sensor rate.
  void forward_kinematics(std::span<const double> motor_positions, const Eigen::Isometry3d& root,
                          std::vector<Eigen::Isometry3d>& poses) const;

  // The height of the root link origin above the floor that puts the lowest point of any
  // collision box at z = 0 with every joint at 0 and the root axes aligned with the world.
  double standing_height() const;

  // The sensors (indices into sensors()) on `link`, in id order; empty for a bad index.
  const std::vector<int>& link_sensors(int link) const;

  // The sensors of `link` whose patch contains `point` (link frame): within the patch rectangle
  // and within `depth` of its plane. Used by the skin model for each contact point.
  std::vector<int> patches_at(int link, const Eigen::Vector3d& point, double depth = 0.005) const;

  // A hash of what makes data from this robot comparable (motor names in order, sensor names in
  // order): stored with examples and recordings so data of another robot is refused, not misread.
  // FNV-1a 64 over: each motor joint name followed by a 0 byte, one 1 byte, then each sensor
  // name followed by a 0 byte (the separators keep {"ab"},{} apart from {"a"},{"b"}).
  std::uint64_t fingerprint() const;

 private:
  std::string name_;
  std::filesystem::path directory_;
  std::filesystem::path urdf_path_;
  std::filesystem::path skin_path_;
  std::vector<Link> links_;
  std::vector<Joint> joints_;
  std::vector<int> motors_;
  std::vector<Sensor> sensors_;
  std::vector<std::vector<int>> sensors_by_link_;
  Imu imu_;
};

// Per sensor, the other sensors whose patch centres lie within `reach` m of its own in the zero
// posture, nearest first (ties by index): the patches a finger that misses one may land on.
std::vector<std::vector<int>> sensors_within(const Description& description, double reach);

}  // namespace tbt::robot
