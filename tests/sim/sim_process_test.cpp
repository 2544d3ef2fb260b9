// tbt-sim as its own process, driven over DDS in lock-step, exactly as any test or tool drives it:
// what goes in and out on the topics, and what is refused. The physics behind the topics is
// sim/tests/world_test.cpp's, at the world.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>

#include "tbt/dds/diagnostics.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/diagnostics.hpp"
#include "tbt/testing/interpreter_helpers.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"

namespace {

using tbt::testing::Process;
using tbt::testing::SimClient;

class SimProcess : public ::testing::Test {
 protected:
  virtual std::string robot_dir() const { return TBT_DEFAULT_ROBOT; }
  virtual std::vector<std::string> extra_args() const { return {}; }
  void SetUp() override {
    auto d = tbt::robot::Description::load(robot_dir());
    ASSERT_TRUE(d) << d.error().message;
    robot_ = std::make_unique<tbt::robot::Description>(std::move(*d));
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::vector<std::string> args{"--lockstep", "--robot", robot_dir()};
    for (const auto& a : extra_args()) args.push_back(a);
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, args,
                                     tbt::testing::log_path(std::string("sim_") + info->name()));
    client_ = std::make_unique<SimClient>();
    ASSERT_TRUE(client_->wait_ready()) << "tbt-sim was not discovered";
  }
  void TearDown() override {
    client_.reset();
    if (sim_) {
      EXPECT_EQ(sim_->stop(), 0) << "tbt-sim did not stop cleanly on SIGTERM";
    }
  }

  int motor(const std::string& name) const {
    auto m = robot_->motor_index(name);
    EXPECT_TRUE(m) << name;
    return m.value_or(0);
  }
  double position(int m) { return client_->joints().position()[m]; }
  // Sensors on links whose name contains `part`.
  std::vector<int> sensors_on(const std::string& part) const {
    std::vector<int> ids;
    for (const auto& s : robot_->sensors()) {
      if (robot_->links()[s.link].name.find(part) != std::string::npos) ids.push_back(s.id);
    }
    return ids;
  }

  std::unique_ptr<tbt::robot::Description> robot_;
  std::unique_ptr<Process> sim_;
  std::unique_ptr<SimClient> client_;
};

TEST_F(SimProcess, PublishesEveryJointAndSensorOfTheDescription) {
  ASSERT_TRUE(client_->step(10));
  auto j = client_->joints();
  ASSERT_EQ(j.name().size(), robot_->motor_count());
  for (std::size_t m = 0; m < robot_->motor_count(); ++m)
    EXPECT_EQ(j.name()[m], robot_->motor_joint(m).name);
  EXPECT_EQ(j.position().size(), robot_->motor_count());
  EXPECT_EQ(j.velocity().size(), robot_->motor_count());
  EXPECT_EQ(j.effort().size(), robot_->motor_count());
  EXPECT_EQ(j.header().frame_id(), robot_->name());
  const auto t0 = client_->tactile();
  EXPECT_EQ(t0.pressure().size(), robot_->sensor_count());
  EXPECT_EQ(t0.header().frame_id(), robot_->name());
  EXPECT_EQ(client_->imu().header().frame_id(), "imu_link");
  // Stamped with simulated time, the tactile frames numbered on.
  const double s0 = client_->state_time();
  ASSERT_TRUE(client_->step(100));
  EXPECT_NEAR(client_->state_time() - s0, 0.1, 1e-6);
  EXPECT_GT(client_->tactile().seq(), t0.seq());
}

// Each named joint goes where the command says, at the command's speed where it gives one; a
// target past a limit is accepted (not refused) and the joint stops at the limit.
TEST_F(SimProcess, ACommandMovesEachNamedJointAtItsSpeedAndAPastLimitTargetStopsAtTheLimit) {
  ASSERT_TRUE(client_->step(300));
  const int neck = motor("m00.neckY");
  const int shoulder = motor("m16.lShP");
  const int elbow = motor("m21.rElbow");
  const auto& jn = robot_->motor_joint(neck);
  const auto& js = robot_->motor_joint(shoulder);
  const auto& je = robot_->motor_joint(elbow);
  const double shoulder_goal = std::clamp(0.9, js.lower, js.upper);
  const double elbow_goal = 0.5 * (je.lower + je.upper);
  const double q0 = position(shoulder);
  // The shoulder at 1 rad/s (its servo does 6), the others at their servo's own speed.
  ASSERT_TRUE(client_->command({jn.name, js.name, je.name},
                               {jn.upper + 0.5, shoulder_goal, elbow_goal}, {}, {0.0, 1.0, 0.0}));
  ASSERT_TRUE(client_->step(100));
  EXPECT_LE(std::abs(position(shoulder) - q0), 1.0 * 0.1 + 0.02) << "faster than commanded";
  EXPECT_GT(std::abs(position(shoulder) - q0), 0.05) << "the shoulder did not start moving";
  ASSERT_TRUE(client_->step(1900));
  EXPECT_NEAR(position(neck), jn.upper, 0.03);
  EXPECT_LE(position(neck), jn.upper + 0.01);
  EXPECT_NEAR(position(shoulder), shoulder_goal, 0.03);
  EXPECT_NEAR(position(elbow), elbow_goal, 0.03);
}

TEST_F(SimProcess, CommandNamingAnUnknownJointIsRefusedWhole) {
  ASSERT_TRUE(client_->step(100));
  const int neck = motor("m00.neckY");
  const double before = position(neck);
  ASSERT_TRUE(client_->command({robot_->motor_joint(neck).name, "m99.noSuchJoint"}, {0.5, 0.0}));
  ASSERT_TRUE(client_->step(500));
  EXPECT_NEAR(position(neck), before, 0.01) << "a malformed command was partly applied";
}

// The robot side's rules (robot_io, the same in tbt-bridge): each malformed command is refused
// whole, counted on diagnostics with what and where, and moves nothing.
TEST_F(SimProcess, MalformedCommandsAreRefusedWholeCountedAndSaidWhy) {
  tbt::testing::DiagnosticsProbe diagnostics(client_->participant(), tbt::topics::kDiagnostics);
  ASSERT_TRUE(diagnostics.reader().wait_for_matched(1, std::chrono::seconds(10)));
  ASSERT_TRUE(client_->step(100));
  const int neck = motor("m00.neckY");
  const int shoulder = motor("m16.lShP");
  const std::string n = robot_->motor_joint(neck).name, s = robot_->motor_joint(shoulder).name;
  const double neck0 = position(neck), shoulder0 = position(shoulder);
  // One step after each: the simulator applies the latest command at a step boundary, so a
  // command sent before the previous one was taken would replace it uncounted.
  auto send = [&](const std::vector<std::string>& names, const std::vector<double>& q,
                  const std::vector<std::uint8_t>& modes = {},
                  const std::vector<double>& speeds = {}) {
    return client_->command(names, q, modes, speeds) && client_->step(1);
  };
  ASSERT_TRUE(send({s, n, n}, {0.5, 0.5, -0.5}));          // named twice
  ASSERT_TRUE(send({s, n}, {0.5, std::nan("")}));          // not finite
  ASSERT_TRUE(send({s, n}, {0.5, 0.5}, {0, 9}));           // unknown mode
  ASSERT_TRUE(send({s, n}, {0.5, 0.5}, {}, {1.0}));        // lengths
  ASSERT_TRUE(send({s, n}, {0.5, 0.5}, {}, {1.0, -1.0}));  // negative speed
  ASSERT_TRUE(client_->step(500));
  EXPECT_NEAR(position(neck), neck0, 0.01) << "a malformed command was partly applied";
  EXPECT_NEAR(position(shoulder), shoulder0, 0.01) << "a malformed command was partly applied";
  auto value = [](const tbt_msgs::msg::dds_::Diagnostics_& d, const std::string& key) {
    return tbt::testing::diagnostics_value(d, key).value_or("");
  };
  auto d = diagnostics.wait(
      [&](const tbt_msgs::msg::dds_::Diagnostics_& d) {
        return d.process() == "tbt-sim" && value(d, "rejected") == "5";
      },
      std::chrono::seconds(5));
  ASSERT_TRUE(d) << "tbt-sim did not count 5 rejected commands";
  EXPECT_EQ(value(*d, "commands"), "0");
  EXPECT_EQ(value(*d, "last_rejected"),
            "joint_command: joint 'm00.neckY' (entry 2 of 2): max_velocity -1 is negative (0 means "
            "the servo's own speed)");
}

// By role, tbt-sim on the bus is both the robot (the source of joint_states and tactile) and the
// simulator (it takes sim/touch and sim/control).
TEST_F(SimProcess, ALateSubscriberGetsTheUrdfAndTheSkinMapFromTheBus) {
  ASSERT_TRUE(client_->step(10));
  // Joining after the simulator published them (transient local): as a third-party tool would.
  tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kRobotDescription)>> urdf(
      client_->participant(), tbt::topics::kRobotDescription);
  tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kSkinDescription)>> skin(
      client_->participant(), tbt::topics::kSkinDescription);
  ASSERT_TRUE(urdf.wait_count(1, std::chrono::seconds(20))) << "no rt/robot_description";
  ASSERT_TRUE(skin.wait_count(1, std::chrono::seconds(20))) << "no rt/tbt/skin_description";
  std::ifstream in(robot_->urdf_path());
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(urdf.latest()->data(), text.str());
  const auto map = *skin.latest();
  EXPECT_EQ(map.robot(), robot_->name());
  EXPECT_EQ(map.fingerprint(), robot_->fingerprint());
  ASSERT_EQ(map.patches().size(), robot_->sensor_count());
  for (std::size_t i = 0; i < map.patches().size(); ++i) {
    const auto& p = map.patches()[i];
    const auto& s = robot_->sensors()[i];
    EXPECT_EQ(p.id(), s.id);
    EXPECT_EQ(p.name(), s.name);
    EXPECT_EQ(p.link(), robot_->links()[static_cast<std::size_t>(s.link)].name);
    EXPECT_DOUBLE_EQ(p.centre().z(), s.centre.z());
    EXPECT_DOUBLE_EQ(p.normal().x(), s.normal.x());
    EXPECT_DOUBLE_EQ(p.full_scale(), s.full_scale);
  }
}

TEST_F(SimProcess, DiagnosticsSayItIsTheRobotAndTheSimulator) {
  tbt::testing::DiagnosticsProbe diagnostics(client_->participant(), tbt::topics::kDiagnostics);
  auto d = diagnostics.wait(
      [](const tbt_msgs::msg::dds_::Diagnostics_& d) { return d.process() == "tbt-sim"; },
      std::chrono::seconds(5));
  ASSERT_TRUE(d) << "no diagnostics from tbt-sim";
  EXPECT_TRUE(tbt::dds::has_role(*d, tbt::dds::role::kRobot));
  EXPECT_TRUE(tbt::dds::has_role(*d, tbt::dds::role::kSimulator));
  EXPECT_EQ(d->idl_version(), tbt_msgs::msg::IDL_VERSION);
}

// sim/touch by sensor id, and by link and point (the nearest patch's normal), reads on that
// sensor's index of the tactile frame; released, it goes back to noise. A second stimulus there
// renews the same finger (its force replaces the first's), and force 0 lifts it before its time.
TEST_F(SimProcess, AFingerPressBySensorOrByLinkAndPointReadsOnThatSensor) {
  int target = -1;
  for (int id : sensors_on("head")) {
    if (robot_->sensors()[id].normal.z() > 0.9) target = id;  // the top: it does not tip over
  }
  ASSERT_GE(target, 0) << "no sensor on the top of the head";
  const auto& s = robot_->sensors()[target];
  auto writer = client_->participant().make_writer(tbt::topics::kSimTouch);
  ASSERT_TRUE(writer) << writer.error().message;
  tbt::testing::DiagnosticsProbe diagnostics(client_->participant(), tbt::topics::kDiagnostics);
  for (bool by_point : {false, true}) {
    SCOPED_TRACE(by_point ? "by link and point" : "by sensor id");
    ASSERT_TRUE(client_->reset());
    ASSERT_TRUE(client_->step(300));
    auto press = [&](double force, double duration) {
      tbt_msgs::msg::dds_::TouchStimulus_ t;
      t.header().stamp(tbt::dds::stamp_now());
      t.sensor_id(by_point ? -1 : target);
      if (by_point) {
        t.link(robot_->links()[s.link].name);
        t.point().x(s.centre.x());
        t.point().y(s.centre.y());
        t.point().z(s.centre.z());
      }
      t.force(force);
      t.duration(duration);
      return (*writer)->wait_for_matched(1, std::chrono::seconds(10)) && (*writer)->write(t) &&
             (*writer)->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)) ==
                 eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
    };
    ASSERT_TRUE(press(0.4 * s.full_scale, 1.0));
    ASSERT_TRUE(client_->step(200));
    EXPECT_NEAR(client_->tactile().pressure()[target], 0.4, 0.06) << s.name;
    ASSERT_TRUE(client_->step(900));
    EXPECT_LT(client_->tactile().pressure()[target], 0.05) << "released after its second";

    ASSERT_TRUE(press(0.4 * s.full_scale, 1.0));
    ASSERT_TRUE(client_->step(200));
    ASSERT_TRUE(press(0.2 * s.full_scale, 1.0));  // renewed: one finger at the new force
    ASSERT_TRUE(client_->step(150));
    EXPECT_NEAR(client_->tactile().pressure()[target], 0.2, 0.05) << "not two fingers (0.6)";
    ASSERT_TRUE(press(0.0, 0.0));  // lifted, 0.35 s into its second
    ASSERT_TRUE(client_->step(100));
    EXPECT_LT(client_->tactile().pressure()[target], 0.05) << "lifted before its time ran out";
    ASSERT_TRUE(press(0.0, 0.0)) << "a lift where nothing presses is no error";
    const std::string lifted = by_point ? "2" : "1";  // the lift of a finger that pressed
    auto d = diagnostics.wait(
        [&](const tbt_msgs::msg::dds_::Diagnostics_& m) {
          return m.process() == "tbt-sim" &&
                 tbt::testing::diagnostics_value(m, "touches_lifted").value_or("") == lifted;
        },
        std::chrono::seconds(10));
    EXPECT_TRUE(d) << "diagnostics count " << lifted << " lift(s)";
  }
}

// A touch the simulator cannot do is refused and counted, and presses nothing.
// The trunk's tilt from vertical, degrees, from the IMU's orientation.
double tilt_deg(const sensor_msgs::msg::dds_::Imu_& m) {
  Eigen::Quaterniond q(m.orientation().w(), m.orientation().x(), m.orientation().y(),
                       m.orientation().z());
  return std::acos(std::clamp((q * Eigen::Vector3d::UnitZ()).z(), -1.0, 1.0)) * 180.0 / M_PI;
}

TEST_F(SimProcess, ImpossibleTouchesAreRefusedAndCounted) {
  tbt::testing::DiagnosticsProbe diagnostics(client_->participant(), tbt::topics::kDiagnostics);
  ASSERT_TRUE(diagnostics.reader().wait_for_matched(1, std::chrono::seconds(10)));
  auto writer = client_->participant().make_writer(tbt::topics::kSimTouch);
  ASSERT_TRUE(writer) << writer.error().message;
  ASSERT_TRUE((*writer)->wait_for_matched(1, std::chrono::seconds(10)));
  ASSERT_TRUE(client_->step(100));
  auto send = [&](int sensor, const std::string& link, double force, double duration,
                  double x = 0.0) {
    tbt_msgs::msg::dds_::TouchStimulus_ t;
    t.sensor_id(sensor);
    t.link(link);
    t.force(force);
    t.duration(duration);
    t.point().x(x);
    return (*writer)->write(t) &&
           (*writer)->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)) ==
               eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  };
  ASSERT_TRUE(send(0, "", -1.0, 0.5));                                        // force
  ASSERT_TRUE(send(0, "", 1.0, std::nan("")));                                // duration
  ASSERT_TRUE(send(static_cast<int>(robot_->sensor_count()), "", 1.0, 0.5));  // no such sensor
  ASSERT_TRUE(send(-1, "no_such_link", 1.0, 0.5));                            // no such link
  // Absurd stimuli that once wrecked the simulation: a NaN point, 1e30 N.
  const std::string trunk = robot_->links()[0].name;
  ASSERT_TRUE(send(-1, trunk, 1.0, 0.5, std::nan("")));
  ASSERT_TRUE(send(0, "", 1e30, 0.5));
  ASSERT_TRUE(client_->step(100));
  auto value = [](const tbt_msgs::msg::dds_::Diagnostics_& d, const std::string& key) {
    return tbt::testing::diagnostics_value(d, key).value_or("");
  };
  auto d = diagnostics.wait(
      [&](const tbt_msgs::msg::dds_::Diagnostics_& d) {
        return d.process() == "tbt-sim" && value(d, "rejected") == "6";
      },
      std::chrono::seconds(5));
  ASSERT_TRUE(d) << "tbt-sim did not count 6 refused touches";
  EXPECT_EQ(value(*d, "touches"), "0");
  EXPECT_EQ(value(*d, "last_rejected"), "sim/touch: sensor 0: force 1e+30 N is outside (0, 100]");
  // Nothing of it reached the physics: every joint state is finite and the robot stands.
  ASSERT_TRUE(client_->step(200));
  for (double q : client_->joints().position()) EXPECT_TRUE(std::isfinite(q));
  EXPECT_LT(tilt_deg(client_->imu()), 10.0) << "the robot was thrown over";
}

// A reset to a NaN or far-away pose, or a step of 4e9 steps (sim/control is open to any peer),
// is refused and counted; the simulation stays sound and responsive.
TEST_F(SimProcess, AnImpossibleResetOrStepIsRefusedAndCounted) {
  tbt::testing::DiagnosticsProbe diagnostics(client_->participant(), tbt::topics::kDiagnostics);
  ASSERT_TRUE(diagnostics.reader().wait_for_matched(1, std::chrono::seconds(10)));
  ASSERT_TRUE(client_->step(100));
  Eigen::Isometry3d nan_base = Eigen::Isometry3d::Identity();
  nan_base.translation() = Eigen::Vector3d(std::nan(""), 0.0, 0.5);
  ASSERT_TRUE(client_->reset(&nan_base));
  Eigen::Isometry3d far_base = Eigen::Isometry3d::Identity();
  far_base.translation() = Eigen::Vector3d(0.0, 0.0, 1e30);
  ASSERT_TRUE(client_->reset(&far_base));
  tbt_msgs::msg::dds_::SimControl_ forever;
  forever.command(tbt_msgs::msg::SIM_STEP);
  forever.steps(4000000000u);
  ASSERT_TRUE(client_->send_control(forever));
  ASSERT_TRUE(client_->step(100));
  auto value = [](const tbt_msgs::msg::dds_::Diagnostics_& d, const std::string& key) {
    return tbt::testing::diagnostics_value(d, key).value_or("");
  };
  auto d = diagnostics.wait(
      [&](const tbt_msgs::msg::dds_::Diagnostics_& d) {
        return d.process() == "tbt-sim" && value(d, "rejected") == "3";
      },
      std::chrono::seconds(5));
  ASSERT_TRUE(d) << "tbt-sim did not count 2 refused resets and a refused step";
  EXPECT_EQ(value(*d, "last_rejected"),
            "sim/control: step refused: 4000000000 steps (at most 100000 a request, 1000000 "
            "pending)");
  EXPECT_EQ(value(*d, "physics"), "ok");
  EXPECT_NE(d->level(), tbt_msgs::msg::DIAG_ERROR);
  ASSERT_TRUE(client_->step(100));
  for (double q : client_->joints().position()) EXPECT_TRUE(std::isfinite(q));
  EXPECT_LT(tilt_deg(client_->imu()), 10.0);
}

TEST_F(SimProcess, PressOnACompliantArmMovesItAndOnAStiffArmDoesNot) {
  // The front of the left forearm, pushed backward.
  int target = -1;
  for (int id : sensors_on("l_forearm")) {
    if (robot_->sensors()[id].normal.x() > 0.9) target = id;
  }
  ASSERT_GE(target, 0) << "no sensor on the front of the left forearm";
  const std::vector<std::string> arm = {"m16.lShP", "m17.lShR", "m18.lElbow"};
  auto arm_motion = [&](bool compliant) {
    EXPECT_TRUE(client_->reset());
    EXPECT_TRUE(client_->step(300));
    if (compliant) {
      std::vector<double> q;
      for (const auto& n : arm) q.push_back(position(motor(n)));
      const std::uint8_t c = tbt_msgs::msg::JOINT_MODE_COMPLIANT;
      EXPECT_TRUE(client_->command(arm, q, {c, c, c}));
      EXPECT_TRUE(client_->step(100));
    }
    std::vector<double> before;
    for (const auto& n : arm) before.push_back(position(motor(n)));
    EXPECT_TRUE(client_->touch_sensor(target, 2.0, 0.5));
    EXPECT_TRUE(client_->step(500));
    double moved = 0.0;
    for (std::size_t i = 0; i < arm.size(); ++i) {
      moved = std::max(moved, std::abs(position(motor(arm[i])) - before[i]));
    }
    return moved;
  };
  const double stiff = arm_motion(false);
  const double compliant = arm_motion(true);
  EXPECT_LT(stiff, 0.05) << "a stiff arm gave way to a 2 N push";
  EXPECT_GT(compliant, 0.2) << "a compliant arm did not follow a 2 N push";
}

TEST_F(SimProcess, LyingDownChangesTheImuOrientation) {
  tbt::testing::DiagnosticsProbe diagnostics(client_->participant(), tbt::topics::kDiagnostics);
  ASSERT_TRUE(diagnostics.reader().wait_for_matched(1, std::chrono::seconds(10)));
  ASSERT_TRUE(client_->step(500));
  auto up = client_->imu();
  EXPECT_LT(tilt_deg(up), 10.0);
  // Standing, tbt-sim reports the robot up.
  auto standing = diagnostics.wait(
      [](const tbt_msgs::msg::dds_::Diagnostics_& d) {
        return d.process() == "tbt-sim" && tbt::testing::diagnostics_value(d, "fallen") == "no";
      },
      std::chrono::seconds(5));
  EXPECT_TRUE(standing) << "no diagnostics with fallen=no while standing";
  // A deep bow, the trunk tilted past 45 degrees on its feet, is no fall.
  ASSERT_TRUE(client_->command({"m03.waistP"}, {0.8}, {}, {0.8}));
  ASSERT_TRUE(client_->step(1500));
  ASSERT_TRUE(client_->command({"m06.lHipP", "m12.rHipP"}, {-0.15, -0.15}, {}, {0.3, 0.3}));
  ASSERT_TRUE(client_->step(1500));
  EXPECT_GT(tilt_deg(client_->imu()), 45.0) << "the bow is not as deep as the test means";
  ASSERT_TRUE(client_->step(100));
  auto bowing = diagnostics.wait(
      [](const tbt_msgs::msg::dds_::Diagnostics_& d) {
        return d.process() == "tbt-sim" && d.level() == tbt_msgs::msg::DIAG_OK &&
               std::stod(tbt::testing::diagnostics_value(d, "tilt_deg").value_or("0")) > 45.0;
      },
      std::chrono::seconds(5));
  ASSERT_TRUE(bowing) << "no diagnostics of a bow past 45 degrees at level OK";
  EXPECT_EQ(tbt::testing::diagnostics_value(*bowing, "fallen"), "no") << "a bow called a fall";

  Eigen::Isometry3d lying = Eigen::Isometry3d::Identity();
  lying.linear() = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  lying.translation() = Eigen::Vector3d(0, 0, 0.12);
  ASSERT_TRUE(client_->reset(&lying));
  ASSERT_TRUE(client_->step(1500));
  auto down = client_->imu();
  EXPECT_GT(tilt_deg(down), 60.0) << "sim/control RESET's base orientation was not applied";
  // And tbt-sim says so on its diagnostics (a session where touches stop working is explained).
  ASSERT_TRUE(client_->step(100));
  auto fallen = diagnostics.wait(
      [](const tbt_msgs::msg::dds_::Diagnostics_& d) {
        return d.process() == "tbt-sim" && tbt::testing::diagnostics_value(d, "fallen") == "yes";
      },
      std::chrono::seconds(5));
  ASSERT_TRUE(fallen) << "no diagnostics with fallen=yes from tbt-sim";
  EXPECT_EQ(fallen->level(), tbt_msgs::msg::DIAG_WARN);
  EXPECT_NE(fallen->message().find("fallen"), std::string::npos) << fallen->message();
  EXPECT_NE(fallen->message().find("on the floor"), std::string::npos)
      << "says what it lies on: " << fallen->message();
}

// sim/control HOLD: a steady hand on the trunk, said on the diagnostics; held, the push that
// throws the free robot over (15 N on the upper back for 0.4 s) leaves it standing; RELEASE lets
// go, and the same push throws it over again. A reset keeps the hand.
TEST_F(SimProcess, HeldATrunkStandsAPushThatThrowsItOverLetGo) {
  tbt::testing::DiagnosticsProbe diagnostics(client_->participant(), tbt::topics::kDiagnostics);
  ASSERT_TRUE(diagnostics.reader().wait_for_matched(1, std::chrono::seconds(10)));
  auto says = [&](const std::string& key, const std::string& value) {
    return diagnostics
        .wait(
            [&](const tbt_msgs::msg::dds_::Diagnostics_& d) {
              return d.process() == "tbt-sim" &&
                     tbt::testing::diagnostics_value(d, key).value_or("") == value;
            },
            std::chrono::seconds(5))
        .has_value();
  };
  auto control = [&](std::uint8_t command) {
    tbt_msgs::msg::dds_::SimControl_ c;
    c.command(command);
    return client_->send_control(c);
  };
  const int back = *robot_->sensor_index("s43.upBack");
  auto pushed_tilt = [&] {
    EXPECT_TRUE(client_->step(300));
    EXPECT_TRUE(client_->touch_sensor(back, 15.0, 0.4));
    double worst = 0.0;
    for (int i = 0; i < 30; ++i) {
      EXPECT_TRUE(client_->step(100));
      worst = std::max(worst, tilt_deg(client_->imu()));
    }
    return worst;
  };
  ASSERT_TRUE(client_->step(100));
  EXPECT_TRUE(says("held", "no")) << "tbt-sim does not say it is not held";
  ASSERT_TRUE(control(tbt_msgs::msg::SIM_HOLD));
  ASSERT_TRUE(client_->step(100));
  EXPECT_TRUE(says("held", "yes")) << "tbt-sim does not say it holds the trunk";
  ASSERT_TRUE(client_->reset());  // the hand stays, on the pose reset to
  const double held = pushed_tilt();
  EXPECT_LT(held, 5.0) << "held, the push threw it over";
  EXPECT_TRUE(says("fallen", "no"));
  ASSERT_TRUE(control(tbt_msgs::msg::SIM_RELEASE));
  ASSERT_TRUE(client_->step(100));
  EXPECT_TRUE(says("held", "no")) << "tbt-sim does not say it let go";
  ASSERT_TRUE(client_->reset());
  const double free = pushed_tilt();
  EXPECT_GT(free, 45.0) << "let go, the push did not throw it over: the test's push is too weak";
  std::printf("[sim] 15 N on the upper back for 0.4 s: held %.1f deg, free %.1f deg\n", held, free);
}

// The tactile frame is indexed by sensor id: standing, both soles read and the head does not.
TEST_F(SimProcess, StandingTheSolesReadOnTheirSensorIdsAndTheHeadDoesNot) {
  ASSERT_TRUE(client_->step(1000));
  auto f = client_->tactile().pressure();
  bool left = false, right = false;
  for (int id : sensors_on("foot")) {
    const auto& s = robot_->sensors()[id];
    if (s.normal.z() > -0.9) continue;  // only the undersides
    if (f[id] > 0.05) (robot_->links()[s.link].name.find("l_") == 0 ? left : right) = true;
  }
  EXPECT_TRUE(left && right) << "both feet must read";
  for (int id : sensors_on("head")) EXPECT_LT(f[id], 0.05) << robot_->sensors()[id].name;
}

TEST_F(SimProcess, SameSeedSameRun) {
  // Lock-step is deterministic: two resets and the same steps give the same joint angles.
  auto run = [&] {
    EXPECT_TRUE(client_->reset());
    EXPECT_TRUE(client_->command({"m16.lShP"}, {0.7}));
    EXPECT_TRUE(client_->step(400));
    return client_->joints().position();
  };
  auto a = run();
  auto b = run();
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-9) << i;
}

// A second description, nothing like the humanoid: the same simulator runs it unchanged.
// Playback's commands, 50 a second, stamped with the motion time: the neck ramps 0 -> 0.4 rad at
// 1 rad/s. Returns the neck's advance over each 5 ms of the steady part (the ramp's middle).
std::vector<double> play_ramp(SimClient& client, const std::string& neck, int motor) {
  std::vector<double> advance;
  if (!client.step(300) || !client.command_on_timeline({neck}, {0.0}, 0.0) || !client.step(200))
    return advance;
  double last = client.joints().position()[motor];
  for (int k = 1; k <= 20; ++k) {
    if (!client.command_on_timeline({neck}, {0.02 * k}, 0.02 * k)) return {};
    for (int q = 0; q < 4; ++q) {
      if (!client.step(5)) return {};
      const double now = client.joints().position()[motor];
      if (k > 4 && k < 18) advance.push_back(now - last);
      last = now;
    }
  }
  return advance;
}

double max_over_mean(const std::vector<double>& v) {
  double sum = 0.0, max = 0.0;
  for (double x : v) {
    sum += x;
    max = std::max(max, x);
  }
  return v.empty() ? 0.0 : max / (sum / static_cast<double>(v.size()));
}

TEST_F(SimProcess, PlaybackCommandsAreFollowedAlongTheMotionNotAsAStaircase) {
  const auto advance = play_ramp(*client_, "m00.neckY", motor("m00.neckY"));
  ASSERT_EQ(advance.size(), 13u * 4u);
  double sum = 0.0;
  for (double a : advance) sum += a;
  // The ramp's speed (1 rad/s: 5 mrad per 5 ms), evenly: no 5 ms moves far more than its share.
  EXPECT_NEAR(sum / static_cast<double>(advance.size()), 0.005, 0.001);
  EXPECT_LT(max_over_mean(advance), 1.3) << "the joint moves in bursts between commands";
  EXPECT_GE(*std::min_element(advance.begin(), advance.end()), 0.004)
      << "it stops between commands";
}

// The same commands to a simulator told to step to each: the staircase the interpolation removes
// (and the proof that the test above can see one).
class SteppingSim : public SimProcess {
 protected:
  std::vector<std::string> extra_args() const override { return {"--no-interpolation"}; }
};

TEST_F(SteppingSim, WithoutInterpolationPlaybackCommandsAreAStaircase) {
  const auto advance = play_ramp(*client_, "m00.neckY", motor("m00.neckY"));
  ASSERT_EQ(advance.size(), 13u * 4u);
  EXPECT_GT(max_over_mean(advance), 2.0);
  EXPECT_LT(*std::min_element(advance.begin(), advance.end()), 0.001);
}

class TurntableSim : public SimProcess {
 protected:
  std::string robot_dir() const override {
    return std::string(TBT_DEFAULT_ROBOT) + "/../turntable";
  }
};

TEST_F(TurntableSim, RunsASecondRobotWithItsOwnCounts) {
  ASSERT_TRUE(client_->step(100));
  auto j = client_->joints();
  ASSERT_EQ(j.name().size(), 2u);
  EXPECT_EQ(j.name()[0], "spin");
  EXPECT_EQ(j.name()[1], "slide");
  ASSERT_EQ(client_->tactile().pressure().size(), 3u);
  // Commanded by its own names (how far each goes is the world test's).
  ASSERT_TRUE(client_->command({"slide", "spin"}, {0.2, 3.5}));
  ASSERT_TRUE(client_->step(1000));
  EXPECT_GT(position(0), 1.0);
  EXPECT_GT(position(1), 0.01);
}

}  // namespace
