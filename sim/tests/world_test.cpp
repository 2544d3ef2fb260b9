// The simulated robot's physics against the model it is built from: statics, settling, servo
// limits, compliance, falls and self-contact (the table in sim/README.md); and at the world what
// tbt-sim's topics carry (commands, the finger, the IMU, determinism, a second robot), so the
// process test checks only the topics and the refusals. Lock-step, no DDS.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <span>
#include <string>

#include "tbt/robot/contact_model.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/sim/world.hpp"

namespace {

using tbt::robot::Description;
using tbt::sim::World;

// The world's options: the default, or the model variant named by TBT_SIM_MODEL (the benchmark's
// spelling, e.g. "servo=torque,merge,friction=1"), so that every check here can be run against
// each of the model's cost options (sim/README.md, Benchmark).
tbt::sim::WorldOptions world_options() {
  tbt::sim::WorldOptions o;
  const char* spec = std::getenv("TBT_SIM_MODEL");
  if (spec != nullptr) {
    const auto parsed = tbt::sim::parse_model(spec, o);
    if (!parsed.empty()) ADD_FAILURE() << "TBT_SIM_MODEL: " << parsed;
  }
  return o;
}

struct Posture {
  const char* name;
  std::map<std::string, double> joints;
};

class WorldPhysics : public ::testing::Test {
 protected:
  void SetUp() override {
    auto d = Description::load(TBT_DEFAULT_ROBOT);
    ASSERT_TRUE(d) << d.error().message;
    robot_ = std::make_unique<Description>(std::move(*d));
    auto w = World::create(*robot_, world_options());
    ASSERT_TRUE(w) << w.error().message;
    world_ = std::move(*w);
  }

  std::size_t motor(const std::string& suffix) const {
    for (std::size_t k = 0; k < robot_->motor_count(); ++k) {
      const auto& n = robot_->motor_joint(k).name;
      if (n.size() >= suffix.size() &&
          n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0)
        return k;
    }
    ADD_FAILURE() << "no motor " << suffix;
    return 0;
  }
  int sensor(const std::string& name) const {
    for (const auto& s : robot_->sensors()) {
      if (s.name == name) return s.id;
    }
    ADD_FAILURE() << "no sensor " << name;
    return 0;
  }

  void run(double seconds) {
    const int n = static_cast<int>(std::lround(seconds / world_->options().step));
    for (int i = 0; i < n; ++i) world_->step();
  }
  // As the editor plays a motion: targets interpolated at 50 Hz over `seconds`.
  void ramp_to(const std::map<std::size_t, double>& targets, double seconds) {
    std::map<std::size_t, double> from;
    for (auto [k, v] : targets) from[k] = world_->joint_position(k);
    const int ticks = std::max(1, static_cast<int>(std::lround(seconds / 0.02)));
    for (int i = 1; i <= ticks; ++i) {
      const double a = static_cast<double>(i) / ticks;
      for (auto [k, v] : targets) world_->set_target(k, from[k] + a * (v - from[k]));
      run(0.02);
    }
  }

  // From a fresh reset, settled 0.5 s, to `posture` as the editor plays it (ramped over 0.5 s).
  void go_to(const Posture& posture) {
    world_->reset();
    run(0.5);
    std::map<std::size_t, double> targets;
    for (const auto& [j, v] : posture.joints) targets[motor(j)] = v;
    ramp_to(targets, 0.5);
  }

  // The contact model's prediction from what the robot's own sensors give: joint angles and up
  // in the root frame (as a resting accelerometer on the root gives it), with `skin` as read.
  void predict(const tbt::robot::ContactModel& model, std::span<const float> skin,
               tbt::robot::ExpectedContact& out) const {
    std::vector<double> q(robot_->motor_count());
    for (std::size_t k = 0; k < q.size(); ++k) q[k] = world_->joint_position(k);
    const Eigen::Vector3d up = world_->link_pose(0).linear().transpose() * Eigen::Vector3d::UnitZ();
    model.predict(q, up, skin, out);
  }

  double base_tilt_deg() const {
    const Eigen::Vector3d up = world_->link_pose(0).linear() * Eigen::Vector3d::UnitZ();
    return std::acos(std::clamp(up.z(), -1.0, 1.0)) * 180.0 / M_PI;
  }

  // The centre of mass from the URDF at the measured joint angles and the base pose.
  Eigen::Vector3d model_com() const {
    std::vector<double> q(robot_->motor_count());
    for (std::size_t k = 0; k < q.size(); ++k) q[k] = world_->joint_position(k);
    const auto poses = robot_->forward_kinematics(q, world_->link_pose(0));
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double mass = 0.0;
    for (std::size_t l = 0; l < robot_->links().size(); ++l) {
      const auto& in = robot_->links()[l].inertial;
      sum += in.mass * (poses[l] * in.com);
      mass += in.mass;
    }
    return sum / mass;
  }

  struct Soles {
    double load = 0.0;  // N
    Eigen::Vector2d cop = Eigen::Vector2d::Zero();
    std::vector<double> reading;  // per pad, mean fraction of full scale
  };
  // The sole sensors as a 200 Hz reader sees them, averaged over `seconds`.
  Soles soles(double seconds) {
    Soles out;
    const auto& pads = world_->support_pads();
    out.reading.assign(pads.size(), 0.0);
    int frames = 0;
    Eigen::Vector2d moment = Eigen::Vector2d::Zero();
    for (int i = 0; i < static_cast<int>(seconds / 0.005); ++i) {
      run(0.005);
      world_->update_skin();
      ++frames;
      for (std::size_t p = 0; p < pads.size(); ++p) {
        const auto& s = robot_->sensors()[pads[p]];
        const double f = world_->skin()[pads[p]] * s.full_scale;
        const Eigen::Vector3d at = world_->link_pose(s.link) * s.centre;
        out.load += f;
        moment += f * at.head<2>();
        out.reading[p] += world_->skin()[pads[p]];
      }
    }
    out.cop = moment / out.load;
    out.load /= frames;
    for (double& r : out.reading) r /= frames;
    return out;
  }

  std::unique_ptr<Description> robot_;
  std::unique_ptr<World> world_;
};

const std::vector<Posture>& balanced_postures() {
  static const std::vector<Posture> p = {
      {"standing", {}},
      {"neck pitched", {{"neckP", 0.3}}},
      {"arms forward", {{"lShP", -1.5}, {"rShP", -1.5}}},
      {"leaning", {{"waistP", 0.4}}},
      {"squatting",
       {{"lHipP", -0.6},
        {"rHipP", -0.6},
        {"lKnee", 1.2},
        {"rKnee", 1.2},
        {"lAnkP", -0.6},
        {"rAnkP", -0.6}}},
      {"twisted, arm out", {{"lShR", 1.5}, {"waistY", 0.5}}},
  };
  return p;
}

TEST_F(WorldPhysics, StandingTheSolesCarryTheWeightUnderTheCentreOfMass) {
  const double weight = robot_->total_mass() * 9.81;
  ASSERT_EQ(world_->support_pads().size(), 16u);  // eight sole sensors per foot
  for (const auto& posture : balanced_postures()) {
    go_to(posture);
    run(1.0);
    const Eigen::Vector3d com = model_com();
    const Soles s = soles(0.5);
    const double cop_error_mm = 1000.0 * (s.cop - com.head<2>()).norm();
    std::printf("[physics] %-18s load %.2f N of %.2f (%.2f %%), CoP - CoM %.2f mm, tilt %.3f deg\n",
                posture.name, s.load, weight, 100.0 * (s.load / weight - 1.0), cop_error_mm,
                base_tilt_deg());
    EXPECT_NEAR(s.load, weight, 0.02 * weight) << posture.name;
    EXPECT_LT(cop_error_mm, 3.0) << posture.name;
    EXPECT_LT(base_tilt_deg(), 0.5) << posture.name;
  }
}

TEST_F(WorldPhysics, AStillRobotReadsTheSameOnItsSolesWhicheverWayItGotThere) {
  // The same posture reached twice by different paths: each sole sensor reads the same (within
  // its noise), as load cells under a rigid robot do. Rigid box contacts split the weight over
  // four corners in whatever way the solver's iterations left it.
  world_->reset();
  run(1.0);
  const Soles direct = soles(0.5);
  ramp_to({{motor("lShP"), -1.5}, {motor("neckP"), 0.4}}, 0.3);
  run(0.5);
  ramp_to({{motor("lShP"), 0.0}, {motor("neckP"), 0.0}}, 0.3);
  run(1.0);
  const Soles back = soles(0.5);
  double worst = 0.0;
  for (std::size_t p = 0; p < direct.reading.size(); ++p) {
    worst = std::max(worst, std::abs(direct.reading[p] - back.reading[p]));
    EXPECT_GT(direct.reading[p], 0.02) << "pad " << p << " carries nothing";
  }
  std::printf("[physics] same posture, two paths: largest sole difference %.4f of full scale\n",
              worst);
  EXPECT_LT(worst, 0.02);  // friction keeps a little shear from the path taken
}

TEST_F(WorldPhysics, AfterABalancedPostureChangeItSettlesWithinAFractionOfASecond) {
  for (const auto& posture : balanced_postures()) {
    if (posture.joints.empty()) continue;
    go_to(posture);
    // From the end of the move: the last moment the tilt was off its final value by > 0.5 deg or
    // the centre of pressure off the centre of mass by > 5 mm (10 ms windows).
    std::vector<double> tilt, cop;
    for (int i = 0; i < 200; ++i) {
      const Soles s = soles(0.01);
      tilt.push_back(base_tilt_deg());
      cop.push_back(1000.0 * (s.cop - model_com().head<2>()).norm());
    }
    double tilt_settled = 0.0, cop_settled = 0.0;
    for (std::size_t i = 0; i < tilt.size(); ++i) {
      if (std::abs(tilt[i] - tilt.back()) > 0.5) tilt_settled = 0.01 * (i + 1);
      if (cop[i] > 5.0) cop_settled = 0.01 * (i + 1);
    }
    std::printf("[physics] %-18s tilt settled %.2f s, CoP within 5 mm %.2f s after the move\n",
                posture.name, tilt_settled, cop_settled);
    if (std::getenv("TBT_PHYSICS_TRACE") != nullptr) {
      for (std::size_t i = 0; i < tilt.size(); i += 5)
        std::printf("  %.2f tilt %.3f cop %.2f\n", 0.01 * i, tilt[i], cop[i]);
    }
    EXPECT_LT(tilt_settled, 0.3) << posture.name;
    // The trunk and arms ring for a while after a fast move (a few millimetres of CoP).
    EXPECT_LT(cop_settled, 1.5) << posture.name;
  }
}

TEST_F(WorldPhysics, AStandingRobotIsStill) {
  // The two legs on the floor are a closed chain: a solver that does not converge there leaves
  // the hip rolls pushing against each other and the ankles and hips vibrating (with 10
  // iterations and no warm start of the servo rows: ±1.8 N m, 0.1 rad/s in a lean).
  for (const auto& posture : balanced_postures()) {
    go_to(posture);
    run(1.0);
    const std::size_t n = robot_->motor_count();
    std::vector<double> sum(n, 0.0), sum2(n, 0.0);
    double fastest = 0.0;
    std::string fastest_joint;
    constexpr int kSteps = 500;
    for (int i = 0; i < kSteps; ++i) {
      world_->step();
      for (std::size_t k = 0; k < n; ++k) {
        const double v = std::abs(world_->joint_velocity(k));
        if (v > fastest) {
          fastest = v;
          fastest_joint = robot_->motor_joint(k).name;
        }
        sum[k] += world_->joint_effort(k);
        sum2[k] += world_->joint_effort(k) * world_->joint_effort(k);
      }
    }
    double ringing = 0.0;  // the largest standard deviation of a servo's torque, N m
    std::string ringing_joint;
    for (std::size_t k = 0; k < n; ++k) {
      const double mean = sum[k] / kSteps;
      const double sd = std::sqrt(std::max(0.0, sum2[k] / kSteps - mean * mean));
      if (sd > ringing) {
        ringing = sd;
        ringing_joint = robot_->motor_joint(k).name;
      }
    }
    std::printf("[physics] %-18s still: fastest joint %.4f rad/s (%s), torque s.d. %.4f N m (%s)\n",
                posture.name, fastest, fastest_joint.c_str(), ringing, ringing_joint.c_str());
    EXPECT_LT(fastest, 0.02) << posture.name << ": " << fastest_joint;
    EXPECT_LT(ringing, 0.06) << posture.name << ": " << ringing_joint;
  }
}

TEST_F(WorldPhysics, ServosKeepTheirSpeedAndTorqueLimits) {
  world_->reset();
  run(0.5);
  const std::size_t k = motor("lShP");
  const auto& joint = robot_->motor_joint(k);
  world_->set_target(k, joint.lower);  // a step: the servo slews at its speed limit
  double fastest = 0.0, strongest = 0.0;
  for (int i = 0; i < 1000; ++i) {
    world_->step();
    fastest = std::max(fastest, std::abs(world_->joint_velocity(k)));
    strongest = std::max(strongest, std::abs(world_->joint_effort(k)));
  }
  std::printf("[physics] step command: peak %.2f rad/s (limit %.2f), %.3f N m (limit %.3f)\n",
              fastest, joint.max_velocity, strongest, joint.max_effort);
  EXPECT_LT(fastest, joint.max_velocity * 1.05);
  EXPECT_GT(fastest, joint.max_velocity * 0.8);  // and it does use its speed
  EXPECT_LE(strongest, joint.max_effort * (1.0 + 1e-6));
  EXPECT_NEAR(world_->joint_position(k), joint.lower, 0.02);
}

TEST_F(WorldPhysics, APushMovesACompliantArmAndNotAStiffOne) {
  const std::size_t k = motor("lShP");
  const int forearm = sensor("s64.lForearmF");
  for (auto mode : {tbt::sim::JointMode::kPosition, tbt::sim::JointMode::kCompliant}) {
    world_->reset();
    run(0.5);
    ramp_to({{k, -1.0}}, 0.3);
    run(0.3);
    world_->set_mode(k, mode);
    const double before = world_->joint_position(k);
    ASSERT_TRUE(world_->touch_sensor(forearm, 2.0, 0.5));
    run(0.6);
    const double moved = std::abs(world_->joint_position(k) - before);
    std::printf("[physics] 2 N on the forearm for 0.5 s, %s shoulder: moved %.3f rad\n",
                mode == tbt::sim::JointMode::kPosition ? "stiff" : "compliant", moved);
    if (mode == tbt::sim::JointMode::kPosition) {
      EXPECT_LT(moved, 0.02);
    } else {
      EXPECT_GT(moved, 0.1);
    }
  }
}

TEST_F(WorldPhysics, ItFallsWhenAPushTakesItsCentreOfMassOffItsFeetAndNotBefore) {
  const int back = sensor("s43.upBack");
  for (double force : {1.0, 15.0}) {
    world_->reset();
    run(0.5);
    ASSERT_TRUE(world_->touch_sensor(back, force, 0.4));
    double worst = 0.0;
    for (int i = 0; i < 300; ++i) {
      run(0.01);
      worst = std::max(worst, base_tilt_deg());
    }
    std::printf("[physics] %.0f N on the upper back for 0.4 s: largest tilt %.1f deg\n", force,
                worst);
    if (force < 5.0) {
      EXPECT_LT(worst, 2.0);
    } else {
      EXPECT_GT(worst, 45.0);
    }
  }
}

// A steady hand on the trunk: the push that throws the free robot over (15 N on the upper back
// for 0.4 s, and 5 N held 1.5 s on the front of an upper arm, as the page's click pressed) moves
// the held one a few millimetres; its weight stays on its feet; let go, it stands where it was.
TEST_F(WorldPhysics, AHeldRobotStandsAPushThatThrowsTheFreeOneOver) {
  struct Push {
    const char* sensor;
    double force, duration;
  };
  for (const Push& push : {Push{"s43.upBack", 15.0, 0.4}, Push{"s60.lUpArmF", 5.0, 1.5}}) {
    for (const bool held : {false, true}) {
      world_->reset();
      run(0.5);
      world_->hold(held);
      EXPECT_EQ(world_->held(), held);
      const Eigen::Vector3d before = world_->link_pose(0).translation();
      ASSERT_TRUE(world_->touch_sensor(sensor(push.sensor), push.force, push.duration));
      double worst = 0.0, moved = 0.0;
      for (int i = 0; i < 300; ++i) {
        run(0.01);
        worst = std::max(worst, base_tilt_deg());
        moved = std::max(moved, (world_->link_pose(0).translation() - before).norm());
      }
      std::printf(
          "[physics] %.0f N on %s for %.1f s, %s: largest tilt %.1f deg, trunk moved %.1f mm\n",
          push.force, push.sensor, push.duration, held ? "held" : "free", worst, 1000 * moved);
      if (!held) {
        EXPECT_GT(worst, 45.0) << push.sensor << ": the free robot falls";
        continue;
      }
      EXPECT_LT(worst, 2.0) << push.sensor;
      EXPECT_LT(moved, 0.01) << push.sensor;
      const double weight = robot_->total_mass() * 9.81;
      EXPECT_NEAR(soles(0.2).load, weight, 0.1 * weight)
          << "the feet carry the weight, not the hand";
      world_->hold(false);
      run(1.0);
      EXPECT_LT(base_tilt_deg(), 2.0) << "let go, it stands";
    }
  }
}

// The simulator's ground truth of the centre of mass's velocity (published on sim/cog_truth):
// Bullet's link velocities agree with the centre of mass's own change over a step, standing and
// falling (but at the impact's steps, where the contact changes the velocity within the step).
TEST_F(WorldPhysics, TheCentreOfMassVelocityIsTheRateOfChangeOfTheCentreOfMass) {
  world_->reset();
  run(0.5);
  ASSERT_TRUE(world_->touch_sensor(sensor("s43.upBack"), 15.0, 0.4));
  std::vector<double> off;
  double fastest = 0.0;
  for (int i = 0; i < 150; ++i) {
    run(0.01);
    const Eigen::Vector3d before = world_->centre_of_mass();
    world_->step();
    // Bullet steps the velocities, then moves the bodies at the new ones.
    const Eigen::Vector3d v = world_->centre_of_mass_velocity();
    const Eigen::Vector3d rate = (world_->centre_of_mass() - before) / world_->options().step;
    off.push_back((rate - v).norm());
    fastest = std::max(fastest, v.norm());
  }
  std::ranges::sort(off);
  const double p95 = off[off.size() * 95 / 100];
  std::printf(
      "[physics] CoM velocity while falling: up to %.3f m/s, off its rate by %.4f m/s "
      "(95th percentile), %.3f m/s at worst\n",
      fastest, p95, off.back());
  EXPECT_GT(fastest, 0.3);  // it did fall
  EXPECT_LT(p95, 0.01 * fastest + 1e-3);
}

TEST_F(WorldPhysics, SelfContactReadsOnBothSkinsAndNothingElseTouches) {
  world_->reset();
  run(1.0);
  const Soles idle = soles(0.2);
  (void)idle;
  std::vector<bool> pad(robot_->sensor_count(), false);
  for (int p : world_->support_pads()) pad[p] = true;
  for (std::size_t s = 0; s < robot_->sensor_count(); ++s) {
    if (!pad[s]) {
      EXPECT_LT(world_->skin()[s], 0.025) << robot_->sensors()[s].name << " standing";
    }
  }
  // The left arm rolled in as far as it goes: the palm lands on the thigh's outer side.
  ramp_to({{motor("lShR"), robot_->motor_joint(motor("lShR")).lower}}, 0.3);
  run(0.5);
  soles(0.2);
  const int palm = sensor("s68.lPalm"), thigh = sensor("s04.lThighOut");
  const double f_palm = world_->skin()[palm] * robot_->sensors()[palm].full_scale;
  const double f_thigh = world_->skin()[thigh] * robot_->sensors()[thigh].full_scale;
  std::printf("[physics] arm rolled in: palm %.2f N, thigh %.2f N\n", f_palm, f_thigh);
  EXPECT_GT(f_palm, 1.0);
  EXPECT_NEAR(f_thigh, f_palm, 0.2 * f_palm);  // action and reaction
}

// A deep squat: the knees fold until the thigh pads meet the calves (at 2.2 rad, short of the 2.4
// limit) and not before; both skins read it, the knees stop there, the robot stays on its feet,
// and the contact model knows it is the robot touching itself.
TEST_F(WorldPhysics, InADeepSquatTheThighsMeetTheCalvesAndBothSkinsReadIt) {
  std::map<std::string, int> pads;
  for (const auto& s : robot_->sensors()) {
    for (const char* n : {"lThighB", "lCalf", "rThighB", "rCalf"}) {
      if (s.name.ends_with(std::string(".") + n)) pads[n] = s.id;
    }
  }
  ASSERT_EQ(pads.size(), 4u);
  // Feet kept flat under an upright pelvis: hip + knee + ankle = 0.
  auto squat = [&](double hip, double knee, double ankle) {
    ramp_to({{motor("lHipP"), hip},
             {motor("rHipP"), hip},
             {motor("lKnee"), knee},
             {motor("rKnee"), knee},
             {motor("lAnkP"), ankle},
             {motor("rAnkP"), ankle}},
            1.5);
    run(1.0);
    soles(0.2);
  };
  world_->reset();
  run(0.5);
  squat(-1.15, 2.1, -0.95);  // 0.1 rad short of the pads
  for (const auto& [name, id] : pads) EXPECT_LT(world_->skin()[id], 0.025) << name << " at 2.1 rad";
  // Commanded past them: a stalled position servo presses with its whole torque (2.5 N m at the
  // pads' 64 mm), beyond the 10 N full scale of either skin.
  squat(-1.2, 2.3, -1.0);
  EXPECT_LT(base_tilt_deg(), 10.0) << "it squats; it does not fall";
  tbt::robot::ContactModel model(*robot_);
  tbt::robot::ExpectedContact expected;
  predict(model, world_->skin(), expected);
  for (const char* side : {"l", "r"}) {
    const double knee = world_->joint_position(motor(std::string(side) + "Knee"));
    const int thigh = pads[std::string(side) + "ThighB"], calf = pads[std::string(side) + "Calf"];
    std::printf(
        "[physics] deep squat, %s leg: knee %.3f rad, thigh pad %.2f, calf %.2f of full "
        "scale\n",
        side, knee, world_->skin()[thigh], world_->skin()[calf]);
    EXPECT_NEAR(knee, 2.2, 0.03) << side << ": the pads stop the knee short of its 2.3 target";
    EXPECT_GT(world_->skin()[thigh], 0.9) << side;
    EXPECT_GT(world_->skin()[calf], 0.9) << side;
    EXPECT_TRUE(expected.self_contact[thigh]) << side;
    EXPECT_TRUE(expected.self_contact[calf]) << side;
  }
  // Whatever else reads off the soles (the shins' fronts on the feet at the ankle limit) is the
  // robot touching itself too, and the model says so: the interpreter takes none of it for a touch.
  std::vector<bool> sole(robot_->sensor_count(), false);
  for (int p : world_->support_pads()) sole[p] = true;
  for (std::size_t id = 0; id < robot_->sensor_count(); ++id) {
    if (sole[id] || world_->skin()[id] < 0.05) continue;
    std::printf("[physics] deep squat: %s reads %.2f\n", robot_->sensors()[id].name.c_str(),
                world_->skin()[id]);
    EXPECT_TRUE(expected.self_contact[id]) << robot_->sensors()[id].name << " is not explained";
  }
}

// The interpreter's contact model, from the robot's own sensors only (joint angles, the IMU's
// gravity direction), against what the simulated skin reads.
TEST_F(WorldPhysics, TheContactModelPredictsWhatTheSolesReadAndWhereTheBodyTouchesItself) {
  tbt::robot::ContactModel model(*robot_);
  tbt::robot::ExpectedContact expected;
  auto worst_pad_error = [&](const Soles& s, const tbt::robot::ExpectedContact& e) {
    double worst = 0.0;
    for (std::size_t p = 0; p < s.reading.size(); ++p) {
      worst = std::max(worst, std::abs(s.reading[p] - e.pressure[world_->support_pads()[p]]));
    }
    return worst;
  };
  EXPECT_EQ(model.support(), world_->support_pads());
  for (const auto& posture : balanced_postures()) {
    go_to(posture);
    run(1.0);
    const Soles s = soles(0.5);
    predict(model, world_->skin(), expected);
    const double worst = worst_pad_error(s, expected);
    std::printf("[physics] %-18s model vs soles: largest difference %.4f of full scale\n",
                posture.name, worst);
    EXPECT_TRUE(expected.standing) << posture.name;
    // Within 0.6 N per sole sensor, a good deal below the 0.05 of full scale that makes a touch.
    EXPECT_LT(worst, 0.03) << posture.name;
    for (std::size_t id = 0; id < robot_->sensor_count(); ++id) {
      EXPECT_FALSE(expected.self_contact[id]) << posture.name << ": " << robot_->sensors()[id].name;
    }
  }
  // A steady 1 N push on the forehead moves the weight toward the heels; the model, told what the
  // forehead reads, predicts it.
  world_->reset();
  run(1.0);
  const int forehead = sensor("s82.forehead");
  ASSERT_TRUE(world_->touch_sensor(forehead, 1.0, 2.0));
  run(1.0);
  const Soles pushed = soles(0.3);
  predict(model, world_->skin(), expected);
  const double worst_pushed = worst_pad_error(pushed, expected);
  std::vector<float> untouched(world_->skin().begin(), world_->skin().end());
  untouched[forehead] = 0.0f;
  tbt::robot::ExpectedContact ignorant;
  predict(model, untouched, ignorant);
  const double worst_ignorant = worst_pad_error(pushed, ignorant);
  std::printf(
      "[physics] 1 N on the forehead (reads %.3f, CoP %.1f mm, model %.1f mm): model vs "
      "soles %.4f (without the push: %.4f)\n",
      world_->skin()[forehead], 1000 * pushed.cop.x(), 1000 * expected.centre_of_pressure.x(),
      worst_pushed, worst_ignorant);
  EXPECT_LT(worst_pushed, 0.03);
  EXPECT_GT(worst_ignorant, 2.0 * worst_pushed);
  // Self-contact: the arm rolled in against the thigh.
  world_->reset();
  run(0.5);
  ramp_to({{motor("lShR"), robot_->motor_joint(motor("lShR")).lower}}, 0.3);
  run(0.5);
  soles(0.1);
  predict(model, world_->skin(), expected);
  EXPECT_TRUE(expected.self_contact[sensor("s68.lPalm")]);
  EXPECT_TRUE(expected.self_contact[sensor("s04.lThighOut")]);
  EXPECT_FALSE(expected.self_contact[sensor("s82.forehead")]);
}

// What tbt-sim's process test used to check through the topics, at the world: a commanded
// posture, the finger on one sensor, the IMU standing and lying, determinism, a second robot.

TEST_F(WorldPhysics, ACommandedPostureIsReachedAtTheServosSpeedAndStopsAtTheLimits) {
  world_->reset();
  run(0.3);
  const std::size_t neck = motor("neckY"), shoulder = motor("lShP"), elbow = motor("rElbow");
  const auto& jn = robot_->motor_joint(neck);
  const auto& js = robot_->motor_joint(shoulder);
  const auto& je = robot_->motor_joint(elbow);
  const double shoulder_goal = std::clamp(0.9, js.lower, js.upper);
  const double elbow_goal = 0.5 * (je.lower + je.upper);
  const double q0 = world_->joint_position(shoulder);
  world_->set_target(neck, jn.upper + 0.5);  // past its limit: it stops at the limit
  world_->set_target(shoulder, shoulder_goal);
  world_->set_target(elbow, elbow_goal);
  run(0.1);
  EXPECT_LE(std::abs(world_->joint_position(shoulder) - q0), js.max_velocity * 0.1 + 0.02);
  EXPECT_GT(std::abs(world_->joint_position(shoulder) - q0), 0.05) << "the shoulder did not move";
  run(1.9);
  EXPECT_NEAR(world_->joint_position(neck), jn.upper, 0.03);
  EXPECT_LE(world_->joint_position(neck), jn.upper + 0.01);
  EXPECT_NEAR(world_->joint_position(shoulder), shoulder_goal, 0.03);
  EXPECT_NEAR(world_->joint_position(elbow), elbow_goal, 0.03);
  for (std::size_t m = 0; m < robot_->motor_count(); ++m) {
    EXPECT_LE(std::abs(world_->joint_effort(m)), robot_->motor_joint(m).max_effort * 1.001)
        << robot_->motor_joint(m).name;
  }
}

TEST_F(WorldPhysics, ACommandsSpeedPacesTheJointBelowItsServosOwn) {
  world_->reset();
  run(0.3);
  const std::size_t shoulder = motor("lShP");
  const double q0 = world_->joint_position(shoulder);
  world_->set_target(shoulder, q0 + 1.0, 0.5);
  run(0.4);
  const double moved = std::abs(world_->joint_position(shoulder) - q0);
  EXPECT_NEAR(moved, 0.2, 0.03) << "0.4 s at 0.5 rad/s";
}

TEST_F(WorldPhysics, AFingerPressReadsOnItsSensorAndNotOnDistantOnes) {
  world_->reset();
  run(0.3);
  // The top of the head, pressed downward: a press that does not tip the robot over.
  int target = -1;
  for (const auto& s : robot_->sensors()) {
    if (robot_->links()[s.link].name.find("head") != std::string::npos && s.normal.z() > 0.9)
      target = s.id;
  }
  ASSERT_GE(target, 0) << "no sensor on the top of the head";
  const auto& s = robot_->sensors()[target];
  ASSERT_TRUE(world_->touch_sensor(target, 0.4 * s.full_scale, 1.0));
  run(0.195);
  world_->update_skin();
  run(0.005);  // one 200 Hz frame, as a tactile subscriber reads it
  world_->update_skin();
  EXPECT_NEAR(world_->skin()[target], 0.4, 0.06) << s.name;
  for (const auto& other : robot_->sensors()) {
    if (other.id == target) continue;
    if (robot_->links()[other.link].name.find("foot") != std::string::npos) continue;  // weight
    EXPECT_LT(world_->skin()[other.id], 0.05) << other.name << " read a press on " << s.name;
  }
  // Released: the reading goes back to noise.
  run(0.895);
  world_->update_skin();
  run(0.005);
  world_->update_skin();
  EXPECT_LT(world_->skin()[target], 0.05);
}

// What tells a fall from a bow: standing or bent far forward on its feet, no link but the feet
// comes near the floor; lying, the body rests on it.
TEST_F(WorldPhysics, OnlyTheFeetReachTheFloorUntilItLiesOnIt) {
  world_->reset();
  run(0.5);
  const World::Clearance standing = world_->body_clearance();
  // As the page's sliders bend it: the waist, then the hips, at about the soft speed.
  ramp_to({{motor("waistP"), 0.8}}, 1.0);
  ramp_to({{motor("lHipP"), -0.15}, {motor("rHipP"), -0.15}}, 1.0);
  run(1.0);
  // The trunk's tilt, as tbt-sim tells a fall by it (the IMU is on the trunk, above the waist).
  const double bow_tilt =
      std::acos(std::clamp((world_->imu().orientation * Eigen::Vector3d::UnitZ()).z(), -1.0, 1.0)) *
      180.0 / M_PI;
  const World::Clearance bowing = world_->body_clearance();
  Eigen::Isometry3d lying = Eigen::Isometry3d::Identity();
  lying.linear() = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  lying.translation() = Eigen::Vector3d(0, 0, 0.12);
  world_->reset({}, lying);
  run(1.5);
  const World::Clearance down = world_->body_clearance();
  auto name = [&](const World::Clearance& c) {
    return c.link >= 0 ? robot_->links()[static_cast<std::size_t>(c.link)].name : std::string("-");
  };
  std::printf(
      "[physics] lowest link but the feet: standing %s %.1f mm, bowing (tilt %.0f deg) %s "
      "%.1f mm, lying %s %.1f mm\n",
      name(standing).c_str(), 1000 * standing.height, bow_tilt, name(bowing).c_str(),
      1000 * bowing.height, name(down).c_str(), 1000 * down.height);
  EXPECT_GT(bow_tilt, 45.0) << "the bow is not as deep as the test means";
  EXPECT_GT(standing.height, 0.02);
  EXPECT_GT(bowing.height, 0.02);
  EXPECT_LT(down.height, 0.005);
}

TEST_F(WorldPhysics, TheImuReadsGravityStandingAndLyingDown) {
  auto tilt_deg = [](const Eigen::Quaterniond& q) {
    return std::acos(std::clamp((q * Eigen::Vector3d::UnitZ()).z(), -1.0, 1.0)) * 180.0 / M_PI;
  };
  constexpr double kG = 9.81;
  world_->reset();
  run(0.5);
  EXPECT_LT(tilt_deg(world_->imu().orientation), 10.0);
  EXPECT_NEAR(world_->imu().linear_acceleration.z(), kG, 1.0);  // along the trunk's up axis

  Eigen::Isometry3d lying = Eigen::Isometry3d::Identity();
  lying.linear() = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  lying.translation() = Eigen::Vector3d(0, 0, 0.12);
  world_->reset({}, lying);
  run(1.5);
  EXPECT_GT(tilt_deg(world_->imu().orientation), 60.0);
  const Eigen::Vector3d a = world_->imu().linear_acceleration;
  EXPECT_NEAR(a.norm(), kG, 1.5) << "at rest the accelerometer reads gravity";
  EXPECT_LT(std::abs(a.z()), 0.5 * kG) << "lying, gravity is no longer along the trunk's up axis";
}

TEST_F(WorldPhysics, TheSameSeedGivesTheSameRunAndAnotherSeedOtherNoise) {
  auto run_once = [&](World& w) {
    w.reset();
    w.set_target(motor("lShP"), 0.7);
    for (int i = 0; i < 400; ++i) w.step();
    w.update_skin();
    std::vector<double> q;
    for (std::size_t m = 0; m < robot_->motor_count(); ++m) q.push_back(w.joint_position(m));
    return std::pair{q, w.skin()};
  };
  auto fresh = [&](std::uint64_t seed) {
    tbt::sim::WorldOptions o = world_options();
    o.seed = seed;
    auto w = World::create(*robot_, o);
    EXPECT_TRUE(w) << w.error().message;
    return std::move(*w);
  };
  const auto a = run_once(*world_);
  const auto again = run_once(*world_);  // reset: the same motion (the noise runs on)
  const auto b = run_once(*fresh(1));
  const auto c = run_once(*fresh(2));
  for (std::size_t m = 0; m < a.first.size(); ++m) {
    EXPECT_NEAR(a.first[m], again.first[m], 1e-9) << m;
    EXPECT_NEAR(a.first[m], b.first[m], 1e-9) << m;
  }
  EXPECT_EQ(a.second, b.second) << "the same seed, the same skin noise";
  EXPECT_NE(a.second, c.second) << "another seed, other skin noise";
}

// The model's cost options that change nothing in the physics (sim/README.md, Benchmark): the
// servo and limit rows on one body are Bullet's two-body rows to the bit; the contact rows from a
// foot's six responses and the cone's clip by a square root are Bullet's to float rounding.
TEST(WorldModel, TheSolversOwnRowsAreBulletsRows) {
  auto d = Description::load(TBT_DEFAULT_ROBOT);
  ASSERT_TRUE(d) << d.error().message;
  auto run = [&](const char* spec) {
    tbt::sim::WorldOptions o;
    EXPECT_EQ(tbt::sim::parse_model(spec, o), "");
    auto w = World::create(*d, o);
    EXPECT_TRUE(w) << w.error().message;
    World& world = **w;
    // Standing, a shoulder and an elbow moving (the elbow starts on its limit), a finger.
    world.set_target(16, -1.0);
    world.set_target(21, 0.8);
    for (int i = 0; i < 300; ++i) {
      if (i == 100) world.touch_sensor(43, 2.0, 0.1);
      world.step();
    }
    std::vector<double> q;
    for (std::size_t m = 0; m < d->motor_count(); ++m) q.push_back(world.joint_position(m));
    return q;
  };
  const auto bullet = run("rows=bullet,responses=bullet,cone=bullet");
  const auto one_body = run("rows=one-body,responses=bullet,cone=bullet");
  const auto ours = run("rows=one-body,responses=link,cone=sqrt");
  for (std::size_t m = 0; m < bullet.size(); ++m) {
    EXPECT_EQ(bullet[m], one_body[m]) << d->motor_joint(m).name;
    EXPECT_NEAR(bullet[m], ours[m], 1e-3) << d->motor_joint(m).name;
  }
}

TEST(WorldModel, AModelIsSpelledAsTheBenchAndTbtSimTakeIt) {
  tbt::sim::WorldOptions o;
  EXPECT_EQ(tbt::sim::describe_model(o), "default");
  EXPECT_EQ(tbt::sim::parse_model("classic", o), "");
  EXPECT_TRUE(o.two_body_joint_rows);
  EXPECT_FALSE(o.merge_fixed_links);
  EXPECT_FALSE(o.sphere_box_contacts);
  EXPECT_EQ(tbt::sim::describe_model(o),
            "rows=bullet,cone=bullet,responses=bullet,pads=gjk,merge=0");
  o = {};
  EXPECT_EQ(tbt::sim::parse_model("servo=legs,gain=0.4,friction=1,rate=500,iterations=12", o), "");
  EXPECT_EQ(o.servo_model, tbt::sim::WorldOptions::ServoModel::kTorqueOffLegs);
  EXPECT_EQ(o.torque_servo_gain, 0.4);
  EXPECT_EQ(o.friction_directions, 1);
  EXPECT_DOUBLE_EQ(o.step, 0.002);
  EXPECT_EQ(o.solver_iterations, 12);
  EXPECT_EQ(tbt::sim::describe_model(o), "servo=legs,gain=0.4,friction=1,rate=500,iterations=12");
  for (const char* wrong : {"servo=fast", "friction=3", "rate=50", "iterations=2.5", "merge=2",
                            "gain=-1", "nonsense"}) {
    tbt::sim::WorldOptions w;
    EXPECT_NE(tbt::sim::parse_model(wrong, w), "") << wrong;
  }
}

// A second description, nothing like the humanoid: the same world runs it unchanged.
TEST(WorldTurntable, ItsContinuousJointTurnsPastAHalfTurnAndItsSliderStopsAtItsLimit) {
  auto d = Description::load(std::string(TBT_DEFAULT_ROBOT) + "/../turntable");
  ASSERT_TRUE(d) << d.error().message;
  auto w = World::create(*d, world_options());
  ASSERT_TRUE(w) << w.error().message;
  World& world = **w;
  ASSERT_EQ(d->motor_count(), 2u);
  ASSERT_EQ(d->sensor_count(), 3u);
  for (int i = 0; i < 100; ++i) world.step();
  world.set_target(0, 3.5);  // spin: continuous
  world.set_target(1, 0.2);  // slide: beyond its limit
  for (int i = 0; i < 3000; ++i) world.step();
  EXPECT_NEAR(world.joint_position(0), 3.5, 0.05);
  EXPECT_NEAR(world.joint_position(1), 0.05, 0.005);
  ASSERT_TRUE(world.touch_sensor(0, 2.5, 1.0));
  for (int i = 0; i < 195; ++i) world.step();
  world.update_skin();
  for (int i = 0; i < 5; ++i) world.step();
  world.update_skin();
  EXPECT_NEAR(world.skin()[0], 0.5, 0.08);
}

// A press held by repeated stimuli at one place is one finger: renewed, never a second finger on
// top (the skin would read twice the force), and it ends when lifted, not when its first
// stimulus's time ran out.
TEST(WorldTouch, ARenewedTouchIsOneFingerAndALiftEndsIt) {
  auto d = Description::load(std::string(TBT_DEFAULT_ROBOT) + "/../turntable");
  ASSERT_TRUE(d) << d.error().message;
  auto w = World::create(*d, world_options());
  ASSERT_TRUE(w) << w.error().message;
  World& world = **w;
  for (int i = 0; i < 100; ++i) world.step();
  const auto& sensor = d->sensors()[0];
  const double force = 0.5 * sensor.full_scale;
  // The skin's mean over the next `ms` steps.
  auto read = [&](int ms) {
    world.update_skin();
    for (int i = 0; i < ms; ++i) world.step();
    world.update_skin();
    return world.skin()[0];
  };
  ASSERT_TRUE(world.touch_sensor(0, force, 0.3));
  for (int i = 0; i < 150; ++i) world.step();
  EXPECT_NEAR(read(50), 0.5, 0.08) << "the first stimulus presses";
  for (int k = 0; k < 3; ++k) {  // renewed every 0.2 s, each for 0.3 s from then
    ASSERT_TRUE(world.touch_sensor(0, force, 0.3));
    for (int i = 0; i < 150; ++i) world.step();
    EXPECT_NEAR(read(50), 0.5, 0.08) << "renewal " << k << ": one finger, not two";
  }
  // 0.8 s after the first stimulus (0.3 s long): still pressing, at a new force.
  ASSERT_TRUE(world.touch_sensor(0, 0.25 * sensor.full_scale, 0.3));
  for (int i = 0; i < 100; ++i) world.step();
  EXPECT_NEAR(read(50), 0.25, 0.06) << "the renewal's force replaces the finger's";
  ASSERT_TRUE(world.lift_touch(sensor.link, sensor.centre));
  for (int i = 0; i < 60; ++i) world.step();
  EXPECT_LT(read(50), 0.02) << "lifted over the 50 ms ramp, long before its 0.3 s ran out";
  EXPECT_FALSE(world.lift_touch(sensor.link, sensor.centre)) << "nothing presses there any more";
  // Another place of the same link is another finger: the two add up where they overlap.
  ASSERT_TRUE(world.touch_sensor(0, force, 0.5));
  ASSERT_TRUE(world.add_touch({sensor.link, sensor.centre + 0.002 * sensor.normal.unitOrthogonal(),
                               sensor.normal, force, 0.5}));
  for (int i = 0; i < 150; ++i) world.step();
  EXPECT_GT(read(50), 0.8) << "two fingers 2 mm apart press twice as hard";
}

// The virtual finger is a hand, not a wrecking ball: a stimulus that would break the simulation
// is refused with its reason, and what is refused changes nothing.
TEST(WorldTouch, AbsurdStimuliAreRefusedWithTheirReason) {
  auto d = Description::load(TBT_DEFAULT_ROBOT);
  ASSERT_TRUE(d) << d.error().message;
  auto w = World::create(*d, world_options());
  ASSERT_TRUE(w) << w.error().message;
  World& world = **w;
  const tbt::sim::Touch ok{0, Eigen::Vector3d(0.0, 0.0, 0.05), Eigen::Vector3d::UnitX(), 5.0, 0.5};
  EXPECT_EQ(world.check_touch(ok), "");
  auto with = [&](auto change) {
    tbt::sim::Touch t = ok;
    change(t);
    return world.check_touch(t);
  };
  EXPECT_NE(with([](tbt::sim::Touch& t) { t.point.x() = std::nan(""); }).find("point"),
            std::string::npos);
  EXPECT_NE(with([](tbt::sim::Touch& t) { t.point.z() = 3.0; }).find("within"), std::string::npos);
  EXPECT_NE(with([](tbt::sim::Touch& t) { t.force = 1e30; }).find("force"), std::string::npos);
  EXPECT_NE(with([](tbt::sim::Touch& t) { t.force = std::nan(""); }).find("force"),
            std::string::npos);
  EXPECT_NE(with([](tbt::sim::Touch& t) { t.duration = 1e9; }).find("duration"), std::string::npos);
  EXPECT_NE(with([](tbt::sim::Touch& t) { t.normal = Eigen::Vector3d::Zero(); }).find("normal"),
            std::string::npos);
  EXPECT_NE(with([](tbt::sim::Touch& t) { t.link = 999; }).find("link"), std::string::npos);
  tbt::sim::Touch nan_point = ok;
  nan_point.point.y() = std::nan("");
  EXPECT_FALSE(world.add_touch(nan_point));
  for (int i = 0; i < 200; ++i) world.step();
  for (std::size_t m = 0; m < d->motor_count(); ++m)
    EXPECT_TRUE(std::isfinite(world.joint_position(m))) << d->motor_joint(m).name;
}

// A reset is refused with its reason when it would put NaN or an absurd pose into the physics.
TEST(WorldReset, AnImpossiblePoseIsRefusedWithItsReason) {
  auto d = Description::load(TBT_DEFAULT_ROBOT);
  ASSERT_TRUE(d) << d.error().message;
  auto w = World::create(*d, world_options());
  ASSERT_TRUE(w) << w.error().message;
  const World& world = **w;
  EXPECT_EQ(world.check_reset({}, std::nullopt), "");
  EXPECT_EQ(world.check_reset({}, world.standing_base()), "");
  std::vector<double> posture(d->motor_count(), 0.1);
  EXPECT_EQ(world.check_reset(posture, std::nullopt), "");
  posture[3] = std::nan("");
  EXPECT_NE(world.check_reset(posture, std::nullopt).find(d->motor_joint(3).name),
            std::string::npos);
  EXPECT_NE(world.check_reset(std::vector<double>(d->motor_count() + 1, 0.0), std::nullopt), "");
  Eigen::Isometry3d base = world.standing_base();
  base.translation().x() = std::nan("");
  EXPECT_NE(world.check_reset({}, base).find("position"), std::string::npos);
  base = world.standing_base();
  base.translation().z() = 1e30;
  EXPECT_NE(world.check_reset({}, base).find("position"), std::string::npos);
  base = world.standing_base();
  base.linear() *= 2.0;  // not a rotation
  EXPECT_NE(world.check_reset({}, base).find("orientation"), std::string::npos);
}

// If the physics ever produces a non-finite state, the world stops there and says where, and a
// reset brings it back; nothing steps on NaN.
TEST(WorldStep, ADivergedStateStopsTheWorldUntilAReset) {
  auto d = Description::load(TBT_DEFAULT_ROBOT);
  ASSERT_TRUE(d) << d.error().message;
  auto w = World::create(*d, world_options());
  ASSERT_TRUE(w) << w.error().message;
  World& world = **w;
  world.step();
  EXPECT_EQ(world.diverged(), "");
  // What check_reset refuses, forced past it: the one way to make Bullet's state NaN here.
  Eigen::Isometry3d base = world.standing_base();
  base.translation().x() = std::nan("");
  world.reset({}, base);
  world.step();
  ASSERT_NE(world.diverged(), "");
  EXPECT_NE(world.diverged().find("not finite"), std::string::npos) << world.diverged();
  const auto steps = world.steps();
  world.step();
  EXPECT_EQ(world.steps(), steps) << "a diverged world stepped on";
  world.reset();
  EXPECT_EQ(world.diverged(), "");
  for (int i = 0; i < 100; ++i) world.step();
  EXPECT_EQ(world.diverged(), "");
  for (std::size_t m = 0; m < d->motor_count(); ++m)
    EXPECT_TRUE(std::isfinite(world.joint_position(m))) << d->motor_joint(m).name;
}

}  // namespace
