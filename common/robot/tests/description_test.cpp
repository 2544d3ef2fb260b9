// Tests of tbt::robot::Description: the shipped M3-Neony model, every kind of broken file, and
// a second (tiny) robot, so that nothing is found to depend on 22 motors or 90 sensors.
#include "tbt/robot/description.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <regex>
#include <set>
#include <sstream>

namespace tbt::robot {
namespace {

namespace fs = std::filesystem;

const fs::path kModel = TBT_DEFAULT_ROBOT;

std::string read(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void write(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

// A fresh directory per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = fs::temp_directory_path() /
            ("tbt_robot_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// `text` with the first `from` replaced by `to`; fails the test when `from` is absent, so a
// broken variant can never silently be the good file.
std::string edit(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "'" << from << "' not in the file";
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// 1-based line of the first occurrence of `needle`.
int line_of(const std::string& text, const std::string& needle) {
  const auto at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << needle;
  return 1 + int(std::count(text.begin(), text.begin() + std::ptrdiff_t(at), '\n'));
}

const std::array<const char*, 22> kMotors = {
    "m00.neckY",  "m01.neckP", "m02.waistY", "m03.waistP", "m04.lHipY", "m05.lHipR",
    "m06.lHipP",  "m07.lKnee", "m08.lAnkP",  "m09.lAnkR",  "m10.rHipY", "m11.rHipR",
    "m12.rHipP",  "m13.rKnee", "m14.rAnkP",  "m15.rAnkR",  "m16.lShP",  "m17.lShR",
    "m18.lElbow", "m19.rShP",  "m20.rShR",   "m21.rElbow"};

class ShippedModel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto loaded = Description::load(kModel);
    ASSERT_TRUE(loaded) << loaded.error().message;
    robot_ = new Description(std::move(*loaded));
  }
  static void TearDownTestSuite() {
    delete robot_;
    robot_ = nullptr;
  }
  static const Description& robot() { return *robot_; }
  static Description* robot_;
};
Description* ShippedModel::robot_ = nullptr;

TEST_F(ShippedModel, HasTheMotorsOfTheM3NeonyInMotorOrder) {
  EXPECT_EQ(robot().name(), "m3neony");
  ASSERT_EQ(robot().motor_count(), kMotors.size());
  for (std::size_t m = 0; m < kMotors.size(); ++m) {
    const Joint& joint = robot().motor_joint(m);
    EXPECT_EQ(joint.name, kMotors[m]);
    EXPECT_EQ(joint.motor, int(m));
    EXPECT_EQ(joint.type, JointType::kRevolute);
    EXPECT_EQ(robot().motor_index(kMotors[m]), int(m));
    EXPECT_LT(joint.lower, joint.upper) << joint.name;
    EXPECT_GT(joint.max_effort, 0.0) << joint.name;
    EXPECT_GE(joint.max_velocity, 5.0) << joint.name;
    EXPECT_LE(joint.max_velocity, 6.0) << joint.name;
    EXPECT_NEAR(joint.axis.norm(), 1.0, 1e-12);
    EXPECT_GT(joint.damping, 0.0);
  }
  const Joint& knee = robot().motor_joint(7);
  EXPECT_DOUBLE_EQ(knee.lower, 0.0);
  EXPECT_DOUBLE_EQ(knee.upper, 2.4);
  EXPECT_DOUBLE_EQ(knee.max_effort, 2.5);
  EXPECT_DOUBLE_EQ(robot().motor_joint(2).max_effort, 2.0);   // waist
  EXPECT_DOUBLE_EQ(robot().motor_joint(18).max_effort, 1.2);  // elbow
  EXPECT_DOUBLE_EQ(robot().motor_joint(0).max_effort, 0.6);   // neck
  EXPECT_DOUBLE_EQ(robot().motor_joint(18).lower, 0.0);       // elbows bend one way
  EXPECT_DOUBLE_EQ(robot().motor_joint(21).lower, 0.0);
  // A fixed joint is no motor.
  const auto imu_joint = robot().joint_index("imu_joint");
  ASSERT_TRUE(imu_joint);
  EXPECT_EQ(robot().joints()[*imu_joint].motor, -1);
  EXPECT_FALSE(robot().motor_index("imu_joint"));
  EXPECT_FALSE(robot().motor_index("nope"));
}

TEST_F(ShippedModel, LinksFormATreeInTreeOrder) {
  const auto& links = robot().links();
  const auto& joints = robot().joints();
  ASSERT_FALSE(links.empty());
  EXPECT_EQ(links[0].name, "pelvis");
  EXPECT_EQ(links[0].parent_joint, -1);
  for (std::size_t i = 1; i < links.size(); ++i) {
    ASSERT_GE(links[i].parent_joint, 0) << links[i].name;
    const Joint& joint = joints[links[i].parent_joint];
    EXPECT_EQ(joint.child_link, int(i));
    EXPECT_LT(joint.parent_link, int(i)) << "parent after child: " << links[i].name;
    const auto& siblings = links[joint.parent_link].child_joints;
    EXPECT_NE(std::find(siblings.begin(), siblings.end(), links[i].parent_joint), siblings.end());
  }
  std::size_t child_joint_count = 0;
  for (const Link& link : links) child_joint_count += link.child_joints.size();
  EXPECT_EQ(child_joint_count, joints.size());
  EXPECT_EQ(joints.size(), links.size() - 1);
  for (std::size_t i = 0; i < links.size(); ++i) {
    EXPECT_EQ(robot().link_index(links[i].name), int(i));
    if (links[i].name == "imu_link") continue;  // the only massless link
    EXPECT_GT(links[i].inertial.mass, 0.0) << links[i].name;
    EXPECT_EQ(links[i].collision.size(), 1u) << links[i].name;
  }
  // The torso carries the head and arms; waist yaw/pitch lead to it from the pelvis.
  const auto parent_of = [&](const char* link) {
    return links[joints[links[*robot().link_index(link)].parent_joint].parent_link].name;
  };
  EXPECT_EQ(parent_of("waist_link"), "pelvis");
  EXPECT_EQ(parent_of("torso"), "waist_link");
  EXPECT_EQ(parent_of("neck_link"), "torso");
  EXPECT_EQ(parent_of("l_shoulder_link"), "torso");
  EXPECT_EQ(parent_of("r_hip_yaw_link"), "pelvis");
}

TEST_F(ShippedModel, MassAndInertiaAreRealistic) {
  EXPECT_GT(robot().total_mass(), 2.5);
  EXPECT_LT(robot().total_mass(), 3.5);
  for (const Link& link : robot().links()) {
    if (link.collision.empty()) continue;
    // A solid box of the link's collision box: I_xx = m/12 (y^2 + z^2), ...
    const Eigen::Vector3d s = link.collision[0].size;
    const double m = link.inertial.mass;
    const Eigen::Vector3d expected(m / 12 * (s.y() * s.y() + s.z() * s.z()),
                                   m / 12 * (s.x() * s.x() + s.z() * s.z()),
                                   m / 12 * (s.x() * s.x() + s.y() * s.y()));
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(link.inertial.inertia(k, k), expected[k], expected[k] * 1e-5) << link.name;
    }
    EXPECT_TRUE(link.inertial.inertia.isDiagonal(1e-12)) << link.name;
    EXPECT_TRUE(link.inertial.com.isApprox(link.collision[0].origin.translation())) << link.name;
  }
}

TEST_F(ShippedModel, ImuIsOnTheTorso) {
  const Imu& imu = robot().imu();
  ASSERT_GE(imu.link, 0);
  EXPECT_EQ(robot().links()[imu.link].name, "torso");
  EXPECT_TRUE(imu.origin.translation().isApprox(Eigen::Vector3d(0, 0, 0.05)));
}

TEST_F(ShippedModel, HasNinetySensorsNamedInOrder) {
  const auto& sensors = robot().sensors();
  ASSERT_EQ(robot().sensor_count(), 90u);
  EXPECT_EQ(sensors[0].name, "s00.lHipB");
  EXPECT_EQ(sensors[1].name, "s01.lHipF");
  EXPECT_EQ(robot().links()[sensors[0].link].name, "l_thigh");
  EXPECT_EQ(robot().links()[sensors[1].link].name, "l_thigh");
  EXPECT_LT(sensors[0].normal.x(), -0.99);  // back of the thigh
  EXPECT_GT(sensors[1].normal.x(), 0.99);   // front
  const std::regex pattern("s([0-9]{2})\\.[a-z][A-Za-z]*");
  std::set<std::string> names;
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const Sensor& s = sensors[i];
    EXPECT_EQ(s.id, int(i));
    std::smatch match;
    ASSERT_TRUE(std::regex_match(s.name, match, pattern)) << s.name;
    EXPECT_EQ(std::stoi(match[1]), int(i)) << s.name;
    EXPECT_TRUE(names.insert(s.name).second) << s.name;
    EXPECT_EQ(robot().sensor_index(s.name), int(i));
    EXPECT_GT(s.full_scale, 0.0);
    EXPECT_NEAR(s.noise, 0.005, 1e-12);
    EXPECT_NEAR(s.normal.norm(), 1.0, 1e-9);
    EXPECT_NEAR(s.u_axis.dot(s.normal), 0.0, 1e-9);
  }
  EXPECT_FALSE(robot().sensor_index("s90.nothing"));
}

TEST_F(ShippedModel, SensorsCoverEveryBodyPart) {
  std::map<std::string, int> per_link;
  for (const Sensor& s : robot().sensors()) ++per_link[robot().links()[s.link].name];
  EXPECT_GE(per_link["head"], 8);
  EXPECT_GE(per_link["torso"] + per_link["pelvis"], 20);
  for (const char* side : {"l", "r"}) {
    const std::string p = side;
    EXPECT_GE(per_link[p + "_upper_arm"] + per_link[p + "_forearm"] + per_link[p + "_hand"], 8);
    EXPECT_GE(per_link[p + "_hand"], 1);
    EXPECT_GE(per_link[p + "_thigh"], 5);
    EXPECT_GE(per_link[p + "_shin"], 3);
    EXPECT_GE(per_link[p + "_foot"], 6);
  }
  int total = 0;
  for (const auto& [link, count] : per_link) {
    total += count;
    EXPECT_EQ(robot().link_sensors(*robot().link_index(link)).size(), std::size_t(count));
  }
  EXPECT_EQ(total, 90);
  EXPECT_TRUE(robot().link_sensors(-1).empty());
  EXPECT_TRUE(robot().link_sensors(10000).empty());
}

TEST_F(ShippedModel, EveryPatchIsFoundAtItsCentreAndOnlyThere) {
  const auto& sensors = robot().sensors();
  for (const Sensor& s : sensors) {
    const auto hits = robot().patches_at(s.link, s.centre);
    EXPECT_NE(std::find(hits.begin(), hits.end(), s.id), hits.end()) << s.name;
    for (int hit : hits) EXPECT_EQ(sensors[hit].link, s.link);
    // Not found on another link at the same point.
    for (std::size_t other = 0; other < robot().links().size(); ++other) {
      if (int(other) == s.link) continue;
      const auto elsewhere = robot().patches_at(int(other), s.centre);
      EXPECT_EQ(std::find(elsewhere.begin(), elsewhere.end(), s.id), elsewhere.end()) << s.name;
    }
    // Just past its edges, or deeper than `depth`, it is not this patch.
    const Eigen::Vector3d v = s.normal.cross(s.u_axis);
    for (const Eigen::Vector3d& outside :
         {Eigen::Vector3d(s.centre + s.u_axis * (s.size.x() / 2 + 0.001)),
          Eigen::Vector3d(s.centre - v * (s.size.y() / 2 + 0.001)),
          Eigen::Vector3d(s.centre - s.normal * 0.006)}) {
      const auto hits_out = robot().patches_at(s.link, outside);
      EXPECT_EQ(std::find(hits_out.begin(), hits_out.end(), s.id), hits_out.end()) << s.name;
    }
    const auto pressed = robot().patches_at(s.link, s.centre - s.normal * 0.004);
    EXPECT_NE(std::find(pressed.begin(), pressed.end(), s.id), pressed.end()) << s.name;
  }
  EXPECT_TRUE(robot().patches_at(-1, Eigen::Vector3d::Zero()).empty());
}

// The test's own forward kinematics, with every joint at 0: compose the joint origins from the
// root; independent of Description::forward_kinematics.
std::vector<Eigen::Isometry3d> zero_pose(const Description& robot, double root_height) {
  const auto& links = robot.links();
  std::vector<Eigen::Isometry3d> pose(links.size());
  std::vector<bool> done(links.size(), false);
  pose[0] = Eigen::Translation3d(0, 0, root_height) * Eigen::Isometry3d::Identity();
  done[0] = true;
  for (bool changed = true; changed;) {
    changed = false;
    for (const Joint& joint : robot.joints()) {
      if (done[joint.parent_link] && !done[joint.child_link]) {
        pose[joint.child_link] = pose[joint.parent_link] * joint.origin;
        done[joint.child_link] = changed = true;
      }
    }
  }
  return pose;
}

double lowest_point(const Box& box, const Eigen::Isometry3d& link_pose) {
  double lowest = INFINITY;
  for (double x : {-0.5, 0.5}) {
    for (double y : {-0.5, 0.5}) {
      for (double z : {-0.5, 0.5}) {
        const Eigen::Vector3d corner = box.size.cwiseProduct(Eigen::Vector3d(x, y, z));
        lowest = std::min(lowest, (link_pose * box.origin * corner).z());
      }
    }
  }
  return lowest;
}

TEST_F(ShippedModel, StandingHeightPutsTheSolesOnTheFloor) {
  const double height = robot().standing_height();
  // The value the URDF documents in its comment.
  std::smatch match;
  const std::string urdf = read(kModel / "robot.urdf");
  ASSERT_TRUE(std::regex_search(urdf, match, std::regex("standing_height = ([0-9.]+) m")));
  EXPECT_NEAR(height, std::stod(match[1]), 1e-4);
  EXPECT_NEAR(height, 0.28, 1e-9);

  const auto pose = zero_pose(robot(), height);
  double lowest = INFINITY;
  std::string lowest_link;
  for (std::size_t i = 0; i < robot().links().size(); ++i) {
    for (const Box& box : robot().links()[i].collision) {
      const double z = lowest_point(box, pose[i]);
      if (z < lowest - 1e-9) lowest_link = robot().links()[i].name;
      lowest = std::min(lowest, z);
    }
  }
  EXPECT_NEAR(lowest, 0.0, 1e-9);
  EXPECT_TRUE(lowest_link == "l_foot" || lowest_link == "r_foot") << lowest_link;
  // Both soles, not just one, are on the floor; the head is ~0.5 m up.
  for (const char* foot : {"l_foot", "r_foot"}) {
    const int i = *robot().link_index(foot);
    EXPECT_NEAR(lowest_point(robot().links()[i].collision[0], pose[i]), 0.0, 1e-9) << foot;
  }
  const int head = *robot().link_index("head");
  const Box& head_box = robot().links()[head].collision[0];
  const double top = (pose[head] * head_box.origin).translation().z() + head_box.size.z() / 2;
  EXPECT_GT(top, 0.45);
  EXPECT_LT(top, 0.6);

  // The library's forward kinematics agrees with the test's at the zero pose.
  const auto fk = robot().forward_kinematics(
      {}, Eigen::Translation3d(0, 0, height) * Eigen::Isometry3d::Identity());
  ASSERT_EQ(fk.size(), pose.size());
  for (std::size_t i = 0; i < fk.size(); ++i) EXPECT_TRUE(fk[i].isApprox(pose[i], 1e-12));
}

TEST_F(ShippedModel, OnlyParentAndChildBoxesTouchAtTheZeroPose) {
  const auto pose = zero_pose(robot(), 0.0);
  const auto& links = robot().links();
  const auto bounds = [&](int link) {  // world-axis bounds of the link's (only) box
    const Box& box = links[link].collision[0];
    Eigen::AlignedBox3d out;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d sign((corner & 1) ? 0.5 : -0.5, (corner & 2) ? 0.5 : -0.5,
                                 (corner & 4) ? 0.5 : -0.5);
      out.extend(pose[link] * box.origin * sign.cwiseProduct(box.size));
    }
    return out;
  };
  const auto parent = [&](int link) {
    return links[link].parent_joint < 0 ? -1
                                        : robot().joints()[links[link].parent_joint].parent_link;
  };
  for (int a = 0; a < int(links.size()); ++a) {
    for (int b = a + 1; b < int(links.size()); ++b) {
      if (links[a].collision.empty() || links[b].collision.empty()) continue;
      if (parent(a) == b || parent(b) == a) continue;
      const Eigen::AlignedBox3d overlap = bounds(a).intersection(bounds(b));
      EXPECT_TRUE(overlap.isEmpty() || overlap.sizes().minCoeff() < 1e-9)
          << links[a].name << " and " << links[b].name << " overlap";
    }
  }
}

TEST_F(ShippedModel, StandingRobotPressesItsSoleSensorsWithinRange) {
  const auto pose = zero_pose(robot(), robot().standing_height());
  int soles = 0;
  double full_scale = 0.0;
  for (const Sensor& s : robot().sensors()) {
    const Eigen::Vector3d centre = pose[s.link] * s.centre;
    const Eigen::Vector3d normal = pose[s.link].linear() * s.normal;
    if (std::abs(centre.z()) < 1e-9 && normal.z() < -0.999) {
      ++soles;
      full_scale = s.full_scale;
    }
  }
  EXPECT_EQ(soles, 16);
  // The weight spread over the sole sensors (evenly, or on the 8 corner patches only, as a
  // physics engine's box contacts would put it) reads well above 0 and below 1.
  const double weight = robot().total_mass() * 9.81;
  EXPECT_GT(weight / soles / full_scale, 0.05);
  EXPECT_LT(weight / 8 / full_scale, 0.5);
}

TEST_F(ShippedModel, ForwardKinematicsMovesTheChain) {
  std::vector<double> q(robot().motor_count(), 0.0);
  q[*robot().motor_index("m07.lKnee")] = std::numbers::pi / 2;
  const auto poses = robot().forward_kinematics(q);
  const int shin = *robot().link_index("l_shin");
  const int foot = *robot().link_index("l_foot");
  // A bent knee swings the shin (hanging along -z) backward: the ankle goes to -x.
  const Eigen::Vector3d ankle = poses[foot].translation() - poses[shin].translation();
  EXPECT_NEAR(ankle.x(), -0.095, 1e-9);
  EXPECT_NEAR(ankle.z(), 0.0, 1e-9);
  EXPECT_THROW(robot().forward_kinematics(std::vector<double>(3, 0.0)), std::invalid_argument);
}

TEST_F(ShippedModel, FingerprintIsStableAndLoadsAgain) {
  auto again = Description::load(kModel / "robot.urdf");  // a .urdf path takes skin.csv beside it
  ASSERT_TRUE(again) << again.error().message;
  EXPECT_EQ(again->fingerprint(), robot().fingerprint());
  EXPECT_NE(robot().fingerprint(), 0u);
  EXPECT_EQ(again->directory(), kModel);
}

// ---------------------------------------------------------------------------------------------
// Broken files: each is the shipped model with one small edit, and must be refused with a
// message naming the file, the element and the problem.

class BrokenModel : public ::testing::Test {
 protected:
  void SetUp() override {
    urdf_ = read(kModel / "robot.urdf");
    skin_ = read(kModel / "skin.csv");
    ASSERT_FALSE(urdf_.empty());
    ASSERT_FALSE(skin_.empty());
  }
  // Loads the model with `urdf` and `skin` as its files; returns the error message ("" when it
  // loaded, which fails the test).
  std::string refusal(const std::string& urdf, const std::string& skin) {
    write(dir_.path() / "robot.urdf", urdf);
    write(dir_.path() / "skin.csv", skin);
    auto loaded = Description::load(dir_.path());
    EXPECT_FALSE(loaded) << "a broken model loaded";
    return loaded ? std::string() : loaded.error().message;
  }
  std::string urdf_path() const { return (dir_.path() / "robot.urdf").string(); }
  std::string skin_path() const { return (dir_.path() / "skin.csv").string(); }

  TempDir dir_;
  std::string urdf_;
  std::string skin_;
};

#define EXPECT_MENTIONS(message, part) \
  EXPECT_NE((message).find(part), std::string::npos) << "'" << (part) << "' not in: " << (message)

TEST_F(BrokenModel, TheUneditedCopyLoads) {
  write(dir_.path() / "robot.urdf", urdf_);
  write(dir_.path() / "skin.csv", skin_);
  auto loaded = Description::load(dir_.path());
  ASSERT_TRUE(loaded) << loaded.error().message;
  EXPECT_EQ(loaded->sensor_count(), 90u);
}

TEST_F(BrokenModel, JointToAMissingLink) {
  const std::string urdf = edit(urdf_, "<child link=\"l_shin\"/>", "<child link=\"l_shinX\"/>");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, urdf_path() + ":" + std::to_string(line_of(urdf_, "name=\"m07.lKnee\"")));
  EXPECT_MENTIONS(m, "joint 'm07.lKnee'");
  EXPECT_MENTIONS(m, "child link 'l_shinX' is not defined");
}

TEST_F(BrokenModel, LinkRemoved) {
  // Without its <link>, the joints to and from l_hand name a link that does not exist.
  const std::string urdf =
      edit(urdf_, "<link name=\"l_hand\">", "<!-- gone --><link name=\"l_hand_removed\">");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, urdf_path());
  EXPECT_MENTIONS(m, "joint 'l_hand_joint'");
  EXPECT_MENTIONS(m, "child link 'l_hand' is not defined");
}

TEST_F(BrokenModel, SensorOnAMissingLink) {
  const std::string row = "1,s01.lHipF,l_thigh,";
  const std::string skin = edit(skin_, row, "1,s01.lHipF,l_thighX,");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, skin_path() + ":" + std::to_string(line_of(skin_, row)));
  EXPECT_MENTIONS(m, "field 'link'");
  EXPECT_MENTIONS(m, "link 'l_thighX' is not in robot.urdf");
}

TEST_F(BrokenModel, DuplicateLinkName) {
  const std::string urdf = edit(urdf_, "<link name=\"r_hand\">", "<link name=\"l_hand\">");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, urdf_path() + ":" + std::to_string(line_of(urdf_, "<link name=\"r_hand\">")));
  EXPECT_MENTIONS(m, "link 'l_hand'");
  EXPECT_MENTIONS(m, "duplicate link name");
}

TEST_F(BrokenModel, DuplicateJointName) {
  const std::string urdf = edit(urdf_, "name=\"m13.rKnee\"", "name=\"m07.lKnee\"");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, urdf_path() + ":" + std::to_string(line_of(urdf_, "name=\"m13.rKnee\"")));
  EXPECT_MENTIONS(m, "joint 'm07.lKnee'");
  EXPECT_MENTIONS(m, "duplicate joint name");
}

TEST_F(BrokenModel, XmlSyntaxError) {
  // tinyxml2 reports a mismatched end tag at the line of the element it fails to close.
  const std::string urdf = edit(urdf_, "</joint>", "</jiont>");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, urdf_path() + ":" + std::to_string(line_of(urdf_, "<joint name=")));
  EXPECT_MENTIONS(m, "XML syntax error");
  EXPECT_MENTIONS(m, "MISMATCHED_ELEMENT");
}

TEST_F(BrokenModel, XmlSyntaxErrorInAnAttribute) {
  const std::string good = "<origin xyz=\"0 0 0.11\" rpy=\"0 0 0\"/>";
  const std::string urdf = edit(urdf_, good, "<origin xyz=\"0 0 0.11 rpy=\"0 0 0\"/>");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, urdf_path() + ":" + std::to_string(line_of(urdf_, good)));
  EXPECT_MENTIONS(m, "XML syntax error");
}

TEST_F(BrokenModel, ValueUrdfdomOnlyLogsIsRefused) {
  // urdfdom parses on past a malformed box size (dropping the box); its complaint is the error.
  const std::string urdf =
      edit(urdf_, "<box size=\"0.07 0.11 0.04\"/>", "<box size=\"0.07 0.11\"/>");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, urdf_path());
  EXPECT_MENTIONS(m, "urdfdom refused the file");
  EXPECT_MENTIONS(m, "[0.07 0.11]");
  EXPECT_MENTIONS(m, "pelvis");
}

TEST_F(BrokenModel, NonPositiveMass) {
  const std::string thigh = "<link name=\"l_thigh\">";
  const auto at = urdf_.find(thigh);
  ASSERT_NE(at, std::string::npos);
  const std::string key = "<mass value=\"";
  const auto mass = urdf_.find(key, at) + key.size();
  std::string urdf = urdf_;
  urdf.replace(mass, urdf_.find('"', mass) - mass, "0");
  ASSERT_NE(urdf, urdf_);
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, urdf_path() + ":" + std::to_string(line_of(urdf_, thigh)));
  EXPECT_MENTIONS(m, "link 'l_thigh'");
  EXPECT_MENTIONS(m, "mass");
  EXPECT_MENTIONS(m, "must be > 0");
}

TEST_F(BrokenModel, NegativeMass) {
  const std::string urdf = edit(urdf_, "<mass value=\"0.3\"/>", "<mass value=\"-0.3\"/>");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, "link 'pelvis'");
  EXPECT_MENTIONS(m, "must be > 0 kg, got -0.3");
}

TEST_F(BrokenModel, NonPositiveEffort) {
  const std::string joint = "name=\"m18.lElbow\"";
  const auto at = urdf_.find(joint);
  ASSERT_NE(at, std::string::npos);
  std::string urdf = urdf_;
  const auto effort = urdf.find("effort=\"1.2\"", at);
  urdf.replace(effort, std::string("effort=\"1.2\"").size(), "effort=\"0\"");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, urdf_path() + ":" + std::to_string(line_of(urdf_, joint)));
  EXPECT_MENTIONS(m, "joint 'm18.lElbow'");
  EXPECT_MENTIONS(m, "<limit effort> must be > 0");
}

TEST_F(BrokenModel, NonPositiveVelocity) {
  const std::string urdf = edit(urdf_, "velocity=\"6\"", "velocity=\"-1\"");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, "joint 'm00.neckY'");
  EXPECT_MENTIONS(m, "<limit velocity> must be > 0");
}

TEST_F(BrokenModel, LowerAboveUpper) {
  const std::string urdf =
      edit(urdf_, "lower=\"0\" upper=\"2.4\"", "lower=\"2.5\" upper=\"2.4\"");  // m07.lKnee
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, "joint 'm07.lKnee'");
  EXPECT_MENTIONS(m, "lower 2.5 > upper 2.4");
}

TEST_F(BrokenModel, ActuatedJointWithoutLimit) {
  const std::string urdf =
      edit(urdf_, "<limit lower=\"-1.5\" upper=\"1.5\" effort=\"0.6\" velocity=\"6\"/>", "");
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, "joint 'm00.neckY'");
  EXPECT_MENTIONS(m, "<limit effort");
}

TEST_F(BrokenModel, MassLessMovingLink) {
  const std::string thigh = "<link name=\"l_thigh\">";
  const auto begin = urdf_.find(thigh);
  const auto inertial = urdf_.find("<inertial>", begin);
  const auto end = urdf_.find("</inertial>", begin) + std::string("</inertial>").size();
  std::string urdf = urdf_;
  urdf.erase(inertial, end - inertial);
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, "link 'l_thigh'");
  EXPECT_MENTIONS(m, "no <inertial>");
  EXPECT_MENTIONS(m, "m06.lHipP");
}

TEST_F(BrokenModel, MissingImuLink) {
  std::string urdf = edit(urdf_, "<link name=\"imu_link\"/>", "");
  const auto begin = urdf.find("<joint name=\"imu_joint\"");
  ASSERT_NE(begin, std::string::npos);
  const auto end = urdf.find("</joint>", begin) + std::string("</joint>").size();
  urdf.erase(begin, end - begin);
  const std::string m = refusal(urdf, skin_);
  EXPECT_MENTIONS(m, urdf_path());
  EXPECT_MENTIONS(m, "no link 'imu_link'");
}

TEST_F(BrokenModel, DuplicateSensorId) {
  const std::string row = "\n5,s05.lThighIn,";
  const std::string skin = edit(skin_, row, "\n4,s05.lThighIn,");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, skin_path() + ":" + std::to_string(line_of(skin_, row) + 1));
  EXPECT_MENTIONS(m, "field 'id'");
  EXPECT_MENTIONS(m, "duplicate sensor id 4");
}

TEST_F(BrokenModel, SensorIdNotItsRowIndex) {
  const std::string skin = edit(skin_, "\n5,s05.lThighIn,", "\n50,s05.lThighIn,");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, skin_path());
  EXPECT_MENTIONS(m, "field 'id'");
  EXPECT_MENTIONS(m, "is not its row's index 5");
}

TEST_F(BrokenModel, DuplicateSensorName) {
  const std::string skin = edit(skin_, "5,s05.lThighIn,", "5,s04.lThighOut,");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, "field 'name'");
  EXPECT_MENTIONS(m, "duplicate sensor name 's04.lThighOut'");
}

TEST_F(BrokenModel, PatchOffItsLink) {
  // s01.lHipF's centre moved 1 cm in front of the thigh's front face.
  const std::string row = "1,s01.lHipF,l_thigh,0.0225,";
  const std::string skin = edit(skin_, row, "1,s01.lHipF,l_thigh,0.0325,");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, skin_path() + ":" + std::to_string(line_of(skin_, row)));
  EXPECT_MENTIONS(m, "sensor 's01.lHipF'");
  EXPECT_MENTIONS(m, "patch off its link");
  EXPECT_MENTIONS(m, "is not on a face of link 'l_thigh'");
}

TEST_F(BrokenModel, PatchWithTheWrongNormal) {
  // On the front face but pointing backward (and u flipped to stay in the plane).
  const std::string skin = edit(skin_, "1,s01.lHipF,l_thigh,0.0225,0,-0.025,1,0,0,0,1,0,",
                                "1,s01.lHipF,l_thigh,0.0225,0,-0.025,-1,0,0,0,-1,0,");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, "sensor 's01.lHipF'");
  EXPECT_MENTIONS(m, "is not the outward normal");
}

TEST_F(BrokenModel, PatchLargerThanItsFace) {
  // The thigh's front face is 0.05 x 0.085 m.
  const std::string skin = edit(skin_, "1,s01.lHipF,l_thigh,0.0225,0,-0.025,1,0,0,0,1,0,0.04,",
                                "1,s01.lHipF,l_thigh,0.0225,0,-0.025,1,0,0,0,1,0,0.06,");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, "sensor 's01.lHipF'");
  EXPECT_MENTIONS(m, "is larger than face +x");
}

TEST_F(BrokenModel, PatchPastTheEdgeOfItsFace) {
  // Centre on the face, but the 0.035 m tall patch reaches 7.5 mm above the thigh's top.
  const std::string skin =
      edit(skin_, "1,s01.lHipF,l_thigh,0.0225,0,-0.025,", "1,s01.lHipF,l_thigh,0.0225,0,-0.015,");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, "sensor 's01.lHipF'");
  EXPECT_MENTIONS(m, "past the edge");
}

TEST_F(BrokenModel, UnknownSkinVersion) {
  const std::string skin = edit(skin_, "format,tbt-skin,1", "format,tbt-skin,2");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, skin_path() + ":" + std::to_string(line_of(skin_, "format,tbt-skin")));
  EXPECT_MENTIONS(m, "field 'version'");
  EXPECT_MENTIONS(m, "version 2 is not supported");
}

TEST_F(BrokenModel, NoFormatLine) {
  const std::string skin = edit(skin_, "format,tbt-skin,1\n", "");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, skin_path());
  EXPECT_MENTIONS(m, "expected the format line");
}

TEST_F(BrokenModel, MalformedNumber) {
  const std::string row = "1,s01.lHipF,l_thigh,0.0225,";
  const std::string skin = edit(skin_, row, "1,s01.lHipF,l_thigh,0.02x5,");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, skin_path() + ":" + std::to_string(line_of(skin_, row)));
  EXPECT_MENTIONS(m, "field 'cx'");
  EXPECT_MENTIONS(m, "'0.02x5' is not a number");
}

TEST_F(BrokenModel, MalformedId) {
  const std::string skin = edit(skin_, "\n3,s03.", "\nthree,s03.");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, "field 'id'");
  EXPECT_MENTIONS(m, "'three' is not a whole number");
}

TEST_F(BrokenModel, WrongColumnCount) {
  const std::string row = "1,s01.lHipF,l_thigh,0.0225,";
  const std::string skin = edit(skin_, row, "1,s01.lHipF,l_thigh,0.0225,0.0,");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, skin_path() + ":" + std::to_string(line_of(skin_, row)));
  EXPECT_MENTIONS(m, "expected 16 fields, got 17");
}

TEST_F(BrokenModel, WrongHeader) {
  const std::string skin = edit(skin_, "id,name,link,cx", "id,name,body,cx");
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, "header column 3 is 'body', expected 'link'");
}

TEST_F(BrokenModel, ZeroSensors) {
  const auto header = skin_.find("id,name,link");
  const std::string skin = skin_.substr(0, skin_.find('\n', header) + 1);
  const std::string m = refusal(urdf_, skin);
  EXPECT_MENTIONS(m, skin_path());
  EXPECT_MENTIONS(m, "no sensors");
}

TEST_F(BrokenModel, MissingFiles) {
  write(dir_.path() / "robot.urdf", urdf_);
  auto no_skin = Description::load(dir_.path());
  ASSERT_FALSE(no_skin);
  EXPECT_MENTIONS(no_skin.error().message, skin_path());
  EXPECT_MENTIONS(no_skin.error().message, "cannot open file");

  fs::remove(dir_.path() / "robot.urdf");
  write(dir_.path() / "skin.csv", skin_);
  auto no_urdf = Description::load(dir_.path());
  ASSERT_FALSE(no_urdf);
  EXPECT_MENTIONS(no_urdf.error().message, urdf_path());
  EXPECT_MENTIONS(no_urdf.error().message, "no such file");

  auto no_dir = Description::load(dir_.path() / "nowhere");
  ASSERT_FALSE(no_dir);
  EXPECT_MENTIONS(no_dir.error().message, "nowhere");
}

TEST_F(BrokenModel, FingerprintFollowsSensorNamesNotRobotName) {
  write(dir_.path() / "robot.urdf", edit(urdf_, "<robot name=\"m3neony\">", "<robot name=\"x\">"));
  write(dir_.path() / "skin.csv", skin_);
  auto renamed_robot = Description::load(dir_.path());
  ASSERT_TRUE(renamed_robot) << renamed_robot.error().message;
  write(dir_.path() / "skin.csv", edit(skin_, "s89.nape", "s89.neck"));
  auto renamed_sensor = Description::load(dir_.path());
  ASSERT_TRUE(renamed_sensor) << renamed_sensor.error().message;
  auto shipped = Description::load(kModel);
  ASSERT_TRUE(shipped);
  EXPECT_EQ(renamed_robot->name(), "x");
  EXPECT_EQ(renamed_robot->fingerprint(), shipped->fingerprint());
  EXPECT_NE(renamed_sensor->fingerprint(), shipped->fingerprint());
}

// ---------------------------------------------------------------------------------------------
// Another robot: nothing may depend on the M3-Neony's 22 motors and 90 sensors.

constexpr const char* kTinyUrdf = R"(<?xml version="1.0"?>
<robot name="tiny">
  <link name="base">
    <inertial><origin xyz="0 0 0.05"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
    <collision><origin xyz="0 0 0.05"/><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <link name="arm">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <collision><origin xyz="0.1 0 0"/><geometry><box size="0.2 0.02 0.02"/></geometry></collision>
  </link>
  <link name="slider">
    <inertial><mass value="0.1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <link name="imu_link"/>
  <joint name="spin" type="continuous">
    <parent link="base"/><child link="arm"/><origin xyz="0 0 0.1"/><axis xyz="0 0 2"/>
    <limit effort="1" velocity="3"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="arm"/><child link="slider"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.05" effort="10" velocity="0.1"/>
  </joint>
  <joint name="imu_joint" type="fixed">
    <parent link="base"/><child link="imu_link"/><origin xyz="0 0 0.02" rpy="0 0 1.5707963"/>
  </joint>
</robot>
)";

constexpr const char* kTinySkin = R"(# a tiny skin
format,tbt-skin,1

id,name,link,cx,cy,cz,nx,ny,nz,ux,uy,uz,su,sv,full_scale,noise
0,top,base,0,0,0.1,0,0,1,1,0,0,0.08,0.08,5,0
1,armTop,arm,0.1,0,0.01,0,0,1,1,0,0,0.18,0.02,2,0.01
# a comment between rows
2,armTip,arm,0.2,0,0,1,0,0,0,1,0,0.02,0.02,2,0.01
)";

TEST(TinyRobot, LoadsWithItsOwnCounts) {
  TempDir dir;
  write(dir.path() / "robot.urdf", kTinyUrdf);
  write(dir.path() / "skin.csv", kTinySkin);
  auto loaded = Description::load(dir.path());
  ASSERT_TRUE(loaded) << loaded.error().message;
  const Description& tiny = *loaded;
  EXPECT_EQ(tiny.name(), "tiny");
  ASSERT_EQ(tiny.motor_count(), 2u);
  EXPECT_EQ(tiny.motor_joint(0).name, "spin");
  EXPECT_EQ(tiny.motor_joint(0).type, JointType::kContinuous);
  EXPECT_TRUE(std::isinf(tiny.motor_joint(0).lower) && tiny.motor_joint(0).lower < 0);
  EXPECT_TRUE(tiny.motor_joint(0).axis.isApprox(Eigen::Vector3d::UnitZ()));  // normalised
  EXPECT_EQ(tiny.motor_joint(1).name, "slide");
  EXPECT_EQ(tiny.motor_joint(1).type, JointType::kPrismatic);
  EXPECT_DOUBLE_EQ(tiny.motor_joint(1).upper, 0.05);
  ASSERT_EQ(tiny.sensor_count(), 3u);
  EXPECT_EQ(tiny.sensors()[2].name, "armTip");
  EXPECT_NEAR(tiny.total_mass(), 1.3, 1e-12);
  EXPECT_EQ(tiny.links()[tiny.imu().link].name, "base");
  EXPECT_TRUE(tiny.imu().origin.translation().isApprox(Eigen::Vector3d(0, 0, 0.02)));
  EXPECT_NEAR(tiny.imu().origin.linear()(1, 0), 1.0, 1e-6);  // yawed 90 degrees
  EXPECT_NEAR(tiny.standing_height(), 0.0, 1e-12);           // the base box rests on z = 0

  const int arm = *tiny.link_index("arm");
  EXPECT_EQ(tiny.patches_at(arm, Eigen::Vector3d(0.2, 0.005, 0.0)), std::vector<int>{2});
  EXPECT_EQ(tiny.patches_at(arm, Eigen::Vector3d(0.05, 0.0, 0.012)), std::vector<int>{1});
  EXPECT_TRUE(tiny.patches_at(*tiny.link_index("base"), Eigen::Vector3d(0.03, 0, 0.1)).size() == 1);

  // Spinning the arm by 90 degrees puts the slider at +y; sliding moves it along the arm.
  const auto poses = tiny.forward_kinematics(std::vector<double>{std::numbers::pi / 2, 0.03});
  EXPECT_TRUE(poses[*tiny.link_index("slider")].translation().isApprox(
      Eigen::Vector3d(0, 0.23, 0.1), 1e-9));
  EXPECT_NE(tiny.fingerprint(), Description::load(kModel)->fingerprint());
}

TEST(TinyRobot, CycleAndSecondRootAreRefused) {
  TempDir dir;
  write(dir.path() / "skin.csv", kTinySkin);
  // Give the root a parent: no link is left without one.
  std::string urdf = kTinyUrdf;
  urdf = edit(urdf, "</robot>", R"(<joint name="loop" type="fixed"><parent link="slider"/>
    <child link="base"/></joint></robot>)");
  write(dir.path() / "robot.urdf", urdf);
  auto cycle = Description::load(dir.path());
  ASSERT_FALSE(cycle);
  EXPECT_MENTIONS(cycle.error().message, "no root link");

  write(dir.path() / "robot.urdf", edit(kTinyUrdf, "<link name=\"imu_link\"/>",
                                        "<link name=\"imu_link\"/><link name=\"x\"/>"));
  auto two_roots = Description::load(dir.path());
  ASSERT_FALSE(two_roots);
  EXPECT_MENTIONS(two_roots.error().message, "several root links ('base', 'x')");
}

}  // namespace
}  // namespace tbt::robot
