// Description::load: scan the URDF's raw XML (file order, precise structural errors), parse it
// with urdfdom (the values), convert to our structs in tree order, validate, read the skin.
#include "tbt/robot/description.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "loader.hpp"

namespace tbt::robot {
namespace {

namespace fs = std::filesystem;
using detail::where;

// urdfdom reports why it refused a file only through console_bridge: collect those lines (and
// keep warnings off the console) while it parses. console_bridge's handler is process-global,
// hence the mutex.
class CaptureLog : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) errors.push_back(text);
  }
  std::vector<std::string> errors;
};

Result<urdf::ModelInterfaceSharedPtr> parse_with_urdfdom(const fs::path& file,
                                                         const std::string& text) {
  static std::mutex mutex;
  std::lock_guard lock(mutex);
  CaptureLog capture;
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr model;
  std::string thrown;
  try {
    model = urdf::parseURDF(text);
  } catch (const std::exception& e) {
    thrown = e.what();
  }
  console_bridge::restorePreviousOutputHandler();
  // urdfdom keeps going past some malformed values (a box size of two numbers drops the
  // collision, an unreadable mass reads as 0) and only logs them: any logged error refuses.
  if (model && capture.errors.empty()) return model;
  std::string why = thrown;
  for (const std::string& line : capture.errors) why += (why.empty() ? "" : "; ") + line;
  return make_error(where(file) + "urdfdom refused the file: " +
                    (why.empty() ? std::string("no reason given") : why));
}

Eigen::Isometry3d to_isometry(const urdf::Pose& pose) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  out.linear() =
      Eigen::Quaterniond(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z)
          .normalized()
          .toRotationMatrix();
  return out;
}

std::string num(double value) {
  std::ostringstream out;
  out.precision(6);
  out << value;
  return out.str();
}

bool is_actuated(JointType type) {
  return type != JointType::kFixed;
}

}  // namespace

Eigen::Isometry3d joint_transform(const Joint& joint, double position) {
  switch (joint.type) {
    case JointType::kRevolute:
    case JointType::kContinuous:
      return joint.origin * Eigen::AngleAxisd(position, joint.axis);
    case JointType::kPrismatic:
      return joint.origin * Eigen::Translation3d(position * joint.axis);
    case JointType::kFixed:
      break;
  }
  return joint.origin;
}

Result<Description> Description::load(const fs::path& dir_or_urdf) {
  Description d;
  std::error_code ec;
  if (dir_or_urdf.extension() == ".urdf" || fs::is_regular_file(dir_or_urdf, ec)) {
    d.urdf_path_ = dir_or_urdf;
    d.directory_ = dir_or_urdf.parent_path();
  } else {
    d.directory_ = dir_or_urdf;
    d.urdf_path_ = dir_or_urdf / "robot.urdf";
  }
  d.skin_path_ = d.directory_ / "skin.csv";
  const fs::path& urdf_file = d.urdf_path_;

  auto text = detail::read_text(urdf_file);
  if (!text) return std::unexpected(text.error());
  auto index = detail::scan_urdf(urdf_file, *text);
  if (!index) return std::unexpected(index.error());
  auto model = parse_with_urdfdom(urdf_file, *text);
  if (!model) return std::unexpected(model.error());
  d.name_ = index->robot_name;

  std::map<std::string, int> link_line;
  std::map<std::string, bool> has_inertial;
  for (const auto& link : index->links) {
    link_line[link.name] = link.line;
    has_inertial[link.name] = link.has_inertial;
  }

  // Joints in file order; links in tree order (depth first from the root, children in joint
  // file order) so that forward kinematics is one pass over links_.
  std::map<std::string, std::vector<int>> child_joints_of;  // parent link name -> joints
  for (std::size_t j = 0; j < index->joints.size(); ++j) {
    child_joints_of[index->joints[j].parent].push_back(int(j));
  }
  std::vector<std::string> order;
  std::vector<std::string> stack{index->root};
  while (!stack.empty()) {
    const std::string name = stack.back();
    stack.pop_back();
    order.push_back(name);
    const auto& children = child_joints_of[name];
    for (auto it = children.rbegin(); it != children.rend(); ++it) {
      stack.push_back(index->joints[*it].child);
    }
  }
  std::map<std::string, int> link_of;
  for (std::size_t i = 0; i < order.size(); ++i) link_of[order[i]] = int(i);

  d.links_.resize(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    Link& link = d.links_[i];
    link.name = order[i];
    const std::string at = where(urdf_file, link_line[link.name]) + "link '" + link.name + "': ";
    urdf::LinkConstSharedPtr source = (*model)->getLink(link.name);
    if (!source) return make_error(at + "missing from urdfdom's model");
    if (source->inertial) {
      const urdf::Inertial& in = *source->inertial;
      if (!(in.mass > 0.0)) {
        return make_error(at + "<inertial><mass value> must be > 0 kg, got " + num(in.mass));
      }
      const Eigen::Isometry3d frame = to_isometry(in.origin);
      Eigen::Matrix3d inertia;
      inertia << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
      link.inertial.mass = in.mass;
      link.inertial.com = frame.translation();
      // URDF gives the tensor in the <inertial><origin> axes; ours is in the link axes.
      link.inertial.inertia = frame.linear() * inertia * frame.linear().transpose();
      const Eigen::Vector3d principal =
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(link.inertial.inertia).eigenvalues();
      if (!(principal.minCoeff() > 0.0)) {
        return make_error(at + "<inertial><inertia> must be positive definite");
      }
    }
    for (const urdf::CollisionSharedPtr& collision : source->collision_array) {
      if (!collision || !collision->geometry || collision->geometry->type != urdf::Geometry::BOX) {
        return make_error(at +
                          "<collision> geometry must be a <box> (contacts and skin are "
                          "modelled on boxes)");
      }
      const auto& dim = static_cast<const urdf::Box&>(*collision->geometry).dim;
      Box box;
      box.origin = to_isometry(collision->origin);
      box.size = Eigen::Vector3d(dim.x, dim.y, dim.z);
      if (!(box.size.minCoeff() > 0.0)) {
        return make_error(at + "<collision><box size> must be > 0 in x, y and z");
      }
      link.collision.push_back(box);
    }
  }

  d.joints_.resize(index->joints.size());
  for (std::size_t j = 0; j < index->joints.size(); ++j) {
    const detail::XmlJoint& xml = index->joints[j];
    Joint& joint = d.joints_[j];
    joint.name = xml.name;
    const std::string at = where(urdf_file, xml.line) + "joint '" + joint.name + "': ";
    urdf::JointConstSharedPtr source = (*model)->getJoint(joint.name);
    if (!source) return make_error(at + "missing from urdfdom's model");
    joint.parent_link = link_of.at(xml.parent);
    joint.child_link = link_of.at(xml.child);
    joint.origin = to_isometry(source->parent_to_joint_origin_transform);
    switch (source->type) {
      case urdf::Joint::REVOLUTE:
        joint.type = JointType::kRevolute;
        break;
      case urdf::Joint::CONTINUOUS:
        joint.type = JointType::kContinuous;
        break;
      case urdf::Joint::PRISMATIC:
        joint.type = JointType::kPrismatic;
        break;
      case urdf::Joint::FIXED:
        joint.type = JointType::kFixed;
        break;
      default:
        return make_error(at + "unsupported joint type");
    }
    if (joint.type == JointType::kFixed) {
      joint.axis = Eigen::Vector3d::UnitZ();
    } else {
      const Eigen::Vector3d axis(source->axis.x, source->axis.y, source->axis.z);
      if (!(axis.norm() > 1e-9)) return make_error(at + "<axis xyz> is zero");
      joint.axis = axis.normalized();
    }
    if (source->limits) {
      joint.lower = source->limits->lower;
      joint.upper = source->limits->upper;
      joint.max_effort = source->limits->effort;
      joint.max_velocity = source->limits->velocity;
    }
    if (joint.type == JointType::kContinuous) {
      joint.lower = -std::numeric_limits<double>::infinity();
      joint.upper = std::numeric_limits<double>::infinity();
    } else if (joint.type == JointType::kFixed) {
      joint.lower = joint.upper = 0.0;
    }
    if (source->dynamics) {
      joint.damping = source->dynamics->damping;
      joint.friction = source->dynamics->friction;
    }
    if (is_actuated(joint.type)) {
      if (!(joint.max_effort > 0.0)) {
        return make_error(at + "<limit effort> must be > 0 N m, got " + num(joint.max_effort));
      }
      if (!(joint.max_velocity > 0.0)) {
        return make_error(at + "<limit velocity> must be > 0 rad/s, got " +
                          num(joint.max_velocity));
      }
      if (joint.lower > joint.upper) {
        return make_error(at + "<limit> lower " + num(joint.lower) + " > upper " +
                          num(joint.upper));
      }
      if (joint.damping < 0.0 || joint.friction < 0.0) {
        return make_error(at + "<dynamics> damping and friction must be >= 0");
      }
      joint.motor = int(d.motors_.size());
      d.motors_.push_back(int(j));
    }
    Link& child = d.links_[joint.child_link];
    child.parent_joint = int(j);
    d.links_[joint.parent_link].child_joints.push_back(int(j));
    if (!has_inertial[child.name] && joint.type != JointType::kFixed) {
      return make_error(where(urdf_file, link_line[child.name]) + "link '" + child.name +
                        "': no <inertial>, but it moves on joint '" + joint.name +
                        "' (only links fixed to another may be massless)");
    }
  }
  if (!has_inertial[d.links_.front().name]) {
    return make_error(where(urdf_file, link_line[d.links_.front().name]) + "link '" +
                      d.links_.front().name + "': the root link needs an <inertial>");
  }

  const auto imu = d.link_index("imu_link");
  if (!imu) {
    return make_error(where(urdf_file) +
                      "no link 'imu_link': the IMU frame must be a link of "
                      "that name, fixed to the body by a fixed joint");
  }
  const Link& imu_link = d.links_[*imu];
  if (imu_link.parent_joint < 0 || d.joints_[imu_link.parent_joint].type != JointType::kFixed) {
    return make_error(where(urdf_file, link_line["imu_link"]) +
                      "link 'imu_link': must hang from its body link by a fixed joint");
  }
  d.imu_.link = d.joints_[imu_link.parent_joint].parent_link;
  d.imu_.origin = d.joints_[imu_link.parent_joint].origin;

  auto sensors = detail::read_skin(d.skin_path_, d.links_, d.urdf_path_.filename().string());
  if (!sensors) return std::unexpected(sensors.error());
  d.sensors_ = std::move(*sensors);
  d.sensors_by_link_.assign(d.links_.size(), {});
  for (const Sensor& s : d.sensors_) d.sensors_by_link_[s.link].push_back(s.id);
  return d;
}

namespace {

template <class T>
std::optional<int> find_by_name(const std::vector<T>& items, std::string_view name) {
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (items[i].name == name) return int(i);
  }
  return std::nullopt;
}

}  // namespace

std::optional<int> Description::link_index(std::string_view name) const {
  return find_by_name(links_, name);
}

std::optional<int> Description::joint_index(std::string_view name) const {
  return find_by_name(joints_, name);
}

std::optional<int> Description::motor_index(std::string_view name) const {
  const auto joint = joint_index(name);
  if (!joint || joints_[*joint].motor < 0) return std::nullopt;
  return joints_[*joint].motor;
}

std::optional<int> Description::sensor_index(std::string_view name) const {
  return find_by_name(sensors_, name);
}

double Description::total_mass() const {
  double mass = 0.0;
  for (const Link& link : links_) mass += link.inertial.mass;
  return mass;
}

std::vector<Eigen::Isometry3d> Description::forward_kinematics(
    std::span<const double> motor_positions, const Eigen::Isometry3d& root) const {
  std::vector<Eigen::Isometry3d> poses;
  forward_kinematics(motor_positions, root, poses);
  return poses;
}

void Description::forward_kinematics(std::span<const double> motor_positions,
                                     const Eigen::Isometry3d& root,
                                     std::vector<Eigen::Isometry3d>& poses) const {
  if (!motor_positions.empty() && motor_positions.size() != motors_.size()) {
    throw std::invalid_argument("forward_kinematics: " + std::to_string(motor_positions.size()) +
                                " positions for " + std::to_string(motors_.size()) + " motors");
  }
  poses.assign(links_.size(), root);
  for (std::size_t i = 1; i < links_.size(); ++i) {  // tree order: parents come first
    const Joint& joint = joints_[links_[i].parent_joint];
    const double q =
        joint.motor >= 0 && !motor_positions.empty() ? motor_positions[joint.motor] : 0.0;
    poses[i] = poses[joint.parent_link] * joint_transform(joint, q);
  }
}

double Description::standing_height() const {
  const std::vector<Eigen::Isometry3d> poses = forward_kinematics();
  double lowest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < links_.size(); ++i) {
    for (const Box& box : links_[i].collision) {
      const Eigen::Isometry3d frame = poses[i] * box.origin;
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d sign((corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1,
                                   (corner & 4) ? 1 : -1);
        lowest = std::min(lowest, (frame * (sign.cwiseProduct(box.size) / 2.0)).z());
      }
    }
  }
  return std::isfinite(lowest) ? -lowest : 0.0;
}

const std::vector<int>& Description::link_sensors(int link) const {
  static const std::vector<int> kNone;
  if (link < 0 || link >= int(sensors_by_link_.size())) return kNone;
  return sensors_by_link_[link];
}

std::vector<int> Description::patches_at(int link, const Eigen::Vector3d& point,
                                         double depth) const {
  constexpr double kEdge = 1e-9;  // a point on a patch's border is on the patch
  std::vector<int> hits;
  for (int id : link_sensors(link)) {
    const Sensor& s = sensors_[id];
    const Eigen::Vector3d d = point - s.centre;
    const Eigen::Vector3d v = s.normal.cross(s.u_axis);
    if (std::abs(d.dot(s.normal)) <= depth + kEdge &&
        std::abs(d.dot(s.u_axis)) <= s.size.x() / 2 + kEdge &&
        std::abs(d.dot(v)) <= s.size.y() / 2 + kEdge) {
      hits.push_back(id);
    }
  }
  return hits;
}

std::uint64_t Description::fingerprint() const {
  std::uint64_t hash = 14695981039346656037ull;  // FNV-1a 64 offset basis
  auto feed = [&hash](unsigned char byte) {
    hash ^= byte;
    hash *= 1099511628211ull;  // FNV-1a 64 prime
  };
  auto feed_name = [&feed](const std::string& name) {
    for (char c : name) feed(static_cast<unsigned char>(c));
    feed(0);
  };
  for (int joint : motors_) feed_name(joints_[joint].name);
  feed(1);
  for (const Sensor& s : sensors_) feed_name(s.name);
  return hash;
}

const Description& Description::shipped() {
  static const Description robot = [] {
    auto d = load(TBT_DEFAULT_ROBOT);
    if (!d) throw std::runtime_error("the shipped robot: " + d.error().message);
    return std::move(*d);
  }();
  return robot;
}

std::vector<std::vector<int>> sensors_within(const Description& description, double reach) {
  const auto poses = description.forward_kinematics();
  std::vector<Eigen::Vector3d> at;
  for (const Sensor& s : description.sensors()) {
    at.push_back(poses[static_cast<std::size_t>(s.link)] * s.centre);
  }
  std::vector<std::vector<int>> out(at.size());
  std::vector<std::pair<double, int>> near;
  for (std::size_t i = 0; i < at.size(); ++i) {
    near.clear();
    for (std::size_t j = 0; j < at.size(); ++j) {
      const double d = (at[i] - at[j]).norm();
      if (j != i && d <= reach) near.emplace_back(d, static_cast<int>(j));
    }
    std::sort(near.begin(), near.end());
    for (const auto& [d, j] : near) out[i].push_back(j);
  }
  return out;
}

}  // namespace tbt::robot
