// A secure tbt-sim (TBT_SECURITY_KEYSTORE, its own enclave) on a domain of its own, and
// participants with and without the right credentials. "Moves the robot" is read on
// rt/joint_states by an authorized observer (the recorder's identity); every negative check runs
// while that observer keeps receiving, and ends with the same command sent by the editor's
// identity moving the joint: the bus was alive and the command would have worked.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <thread>
#include <tuple>

#include "security_support.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/topic_probe.hpp"

namespace {

using namespace tbt::testing::security;
using tbt::testing::TopicProbe;
namespace topics = tbt::topics;
namespace tmsg = tbt_msgs::msg::dds_;
using JointProbe = TopicProbe<std::remove_cvref_t<decltype(topics::kJointStates)>>;
using TactileProbe = TopicProbe<std::remove_cvref_t<decltype(topics::kTactile)>>;
using CommandWriter = tbt::dds::Writer<std::remove_cvref_t<decltype(topics::kJointCommand)>>;
using namespace std::chrono_literals;

constexpr auto kWindow = 2s;  // ≥ 14× the ≈ 0.14 s a secure first sample takes here

class SecureBus : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    ensure_keystores();
    auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
    if (!d) throw std::runtime_error(d.error().message);
    robot_ = new tbt::robot::Description(std::move(*d));
    neck_ = static_cast<int>(robot_->motor_index("m00.neckY").value());
    sim_ = start_sim({"TBT_SECURITY_KEYSTORE=" + keystore().string()}, {},
                     tbt::testing::log_path("security_sim"))
               .release();
    observer_ = must(participant(keystore(), "tbt-recorder")).release();
    joints_ = new JointProbe(*observer_, topics::kJointStates);
    tactile_ = new TactileProbe(*observer_, topics::kTactile);
    editor_ = must(participant(keystore(), "tbt-editor")).release();
    auto w = editor_->make_writer(topics::kJointCommand);
    if (!w) throw std::runtime_error(w.error().message);
    command_ = w->release();
  }
  static void TearDownTestSuite() {
    delete command_;
    delete editor_;
    delete tactile_;
    delete joints_;
    delete observer_;
    if (sim_ != nullptr) {
      EXPECT_EQ(sim_->stop(), 0) << "the secure tbt-sim did not stop cleanly";
      delete sim_;
    }
    delete robot_;
  }
  void SetUp() override {
    ASSERT_TRUE(sim_->running()) << "tbt-sim exited: see "
                                 << tbt::testing::log_path("security_sim");
    ASSERT_TRUE(joints_->wait_any(20s)) << "no joint states from the secure tbt-sim";
    ASSERT_TRUE(command_->wait_for_matched(1, 20s)) << "the editor identity never matched the sim";
  }

  static double neck() { return joints_->latest()->position()[neck_]; }
  // A target 0.5 rad from where the neck is, inside its ±1.5 rad range.
  static double away() { return neck() > 0 ? neck() - 0.5 : neck() + 0.5; }
  static tmsg::JointCommand_ neck_command(double target) {
    tmsg::JointCommand_ c;
    c.header().stamp(tbt::dds::stamp_now());
    c.name({robot_->motor_joint(neck_).name});
    c.position({target});
    return c;
  }

  // Positive control: the editor's identity moves the neck to `target`.
  static bool editor_moves_neck_to(double target) {
    if (!command_->write(neck_command(target))) return false;
    return joints_
        ->wait([target](const auto& s) { return std::abs(s.position()[neck_] - target) < 0.02; },
               10s)
        .has_value();
  }

  // `writer` (nullptr: none) keeps commanding `target` for kWindow while the observer keeps
  // receiving joint states; true if the neck stayed where it was the whole time.
  static bool neck_stays_while(CommandWriter* writer, double target) {
    const double q0 = neck();
    const auto count0 = joints_->count();
    std::atomic<bool> stop{false};
    std::thread attacker([&] {
      while (writer != nullptr && !stop) {
        writer->write(neck_command(target));
        std::this_thread::sleep_for(20ms);  // the editor's 50 Hz
      }
    });
    auto moved = joints_->wait(
        [q0](const auto& s) { return std::abs(s.position()[neck_] - q0) > 0.05; }, kWindow);
    stop = true;
    attacker.join();
    const auto received = joints_->count() - count0;
    EXPECT_GE(received, 20u) << "the observer stopped receiving: the test proves nothing";
    return !moved.has_value();
  }

  static tbt::robot::Description* robot_;
  static int neck_;
  static tbt::testing::Process* sim_;
  static tbt::dds::Participant* observer_;
  static JointProbe* joints_;
  static TactileProbe* tactile_;
  static tbt::dds::Participant* editor_;
  static CommandWriter* command_;
};
tbt::robot::Description* SecureBus::robot_ = nullptr;
int SecureBus::neck_ = 0;
tbt::testing::Process* SecureBus::sim_ = nullptr;
tbt::dds::Participant* SecureBus::observer_ = nullptr;
JointProbe* SecureBus::joints_ = nullptr;
TactileProbe* SecureBus::tactile_ = nullptr;
tbt::dds::Participant* SecureBus::editor_ = nullptr;
CommandWriter* SecureBus::command_ = nullptr;

TEST_F(SecureBus, AuthorizedSubscriberReceivesTactileDataAndTheEditorMovesTheRobot) {
  auto f = tactile_->wait_any(10s);
  ASSERT_TRUE(f) << "the recorder's identity received no tactile frame";
  EXPECT_EQ(f->pressure().size(), robot_->sensor_count());

  // A second authorized subscriber, the monitor's identity: how long until its first frame.
  const auto t0 = std::chrono::steady_clock::now();
  auto monitor = must(participant(keystore(), "tbt-monitor"));
  TactileProbe probe(*monitor, topics::kTactile);
  ASSERT_TRUE(probe.wait_any(10s)) << "the monitor's identity received no tactile frame";
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::printf("secure participant: first tactile frame %.0f ms after it was created\n", ms);

  EXPECT_TRUE(editor_moves_neck_to(away())) << "the editor's identity could not move the neck";
}

TEST_F(SecureBus, ParticipantWithoutCredentialsGetsNothingAndCannotMoveTheRobot) {
  auto plain = must(participant({}, ""));
  ASSERT_FALSE(plain->secure());
  TactileProbe stolen(*plain, topics::kTactile);
  auto w = plain->make_writer(topics::kJointCommand);
  ASSERT_TRUE(w) << w.error().message;
  const auto frames0 = tactile_->count();
  const double target = away();

  EXPECT_TRUE(neck_stays_while(w->get(), target)) << "an unauthenticated command moved the robot";
  EXPECT_EQ(stolen.count(), 0u) << "an unauthenticated participant received tactile data";
  EXPECT_GE(tactile_->count() - frames0, 20u) << "the authorized observer got no tactile data";
  EXPECT_EQ((*w)->matched(), 0u) << "the secure sim matched an unauthenticated writer";
  EXPECT_TRUE(editor_moves_neck_to(target)) << "positive control: the editor's command failed";
}

TEST_F(SecureBus, ParticipantFromAnotherCaGetsNothingAndCannotMoveTheRobot) {
  // The foreign keystore's editor: a valid identity with joint_command rights, from another CA.
  auto foreign = must(participant(foreign_keystore(), "tbt-editor"));
  ASSERT_TRUE(foreign->secure());
  TactileProbe stolen(*foreign, topics::kTactile);
  auto w = foreign->make_writer(topics::kJointCommand);
  ASSERT_TRUE(w) << w.error().message;
  const auto frames0 = tactile_->count();
  const double target = away();

  EXPECT_TRUE(neck_stays_while(w->get(), target)) << "a foreign CA's command moved the robot";
  EXPECT_EQ(stolen.count(), 0u) << "a participant from another CA received tactile data";
  EXPECT_GE(tactile_->count() - frames0, 20u) << "the authorized observer got no tactile data";
  EXPECT_EQ((*w)->matched(), 0u) << "the secure sim matched a foreign CA's writer";
  EXPECT_TRUE(editor_moves_neck_to(target)) << "positive control: the editor's command failed";
}

TEST_F(SecureBus, IdentityWithoutThePermissionCannotPublishJointCommand) {
  for (const char* enclave : {"tbt-recorder", "tbt-monitor", "tbt-interpreter", "tbt-sim"}) {
    SCOPED_TRACE(enclave);
    auto p = must(participant(keystore(), enclave));
    auto w = p->make_writer(topics::kJointCommand);
    ASSERT_FALSE(w) << enclave << " got a joint_command writer";
    EXPECT_NE(w.error().message.find("permissions file of enclave '" + std::string(enclave) + "'"),
              std::string::npos)
        << w.error().message;
  }
  // Nothing else commands the neck meanwhile: it stays, and the editor still moves it.
  const double target = away();
  EXPECT_TRUE(neck_stays_while(nullptr, target));
  EXPECT_TRUE(editor_moves_neck_to(target));
}

// The least-privilege matrix, written here independently of make_keystore.sh: each identity
// gets exactly the writers and readers listed, and is refused every other.
struct Grant {
  const char* enclave;
  std::set<std::string> publish, subscribe;
};
const std::vector<Grant>& matrix() {
  static const std::vector<Grant> m = {
      {"tbt-sim",
       {"rt/joint_states", "rt/imu", "rt/tbt/tactile", "rt/tbt/diagnostics"},
       {"rt/tbt/joint_command", "rt/tbt/sim/touch", "rt/tbt/sim/control"}},
      {"tbt-bridge",
       {"rt/joint_states", "rt/imu", "rt/tbt/tactile", "rt/tbt/pedal", "rt/tbt/diagnostics",
        "rt/tbt/bridge/estop"},
       {"rt/tbt/joint_command", "rt/tbt/bridge/estop"}},
      {"tbt-interpreter",
       {"rt/tbt/interpretation", "rt/tbt/examples", "rt/tbt/diagnostics"},
       {"rt/tbt/tactile", "rt/joint_states", "rt/imu", "rt/tbt/teach", "rt/tbt/motion",
        "rt/tbt/example_edit"}},
      {"tbt-editor",
       {"rt/tbt/joint_command", "rt/tbt/editor_state", "rt/tbt/motion", "rt/tbt/teach",
        "rt/tbt/pedal", "rt/tbt/sim/touch", "rt/tbt/diagnostics", "rt/tbt/example_edit",
        "rt/tbt/sim/control"},
       {"rt/tbt/interpretation", "rt/tbt/pedal", "rt/tbt/examples", "rt/joint_states",
        "rt/tbt/tactile", "rt/tbt/diagnostics", "rt/imu"}},
      {"tbt-recorder",
       {"rt/tbt/diagnostics"},
       {"rt/joint_states", "rt/imu", "rt/tbt/tactile", "rt/tbt/pedal", "rt/tbt/joint_command",
        "rt/tbt/interpretation", "rt/tbt/teach", "rt/tbt/examples", "rt/tbt/motion",
        "rt/tbt/editor_state", "rt/tbt/sim/touch", "rt/tbt/sim/control", "rt/tbt/diagnostics",
        "rt/tbt/bridge/estop", "rt/tbt/example_edit"}},
      {"tbt-monitor",
       {},
       {"rt/tbt/tactile", "rt/joint_states", "rt/imu", "rt/tbt/diagnostics",
        "rt/tbt/interpretation", "rt/tbt/examples"}},
  };
  return m;
}

inline constexpr const auto& kEstop = topics::kBridgeEstop;

TEST(SecurePermissions, EachIdentityGetsExactlyItsWritersAndReaders) {
  ensure_keystores();
  const auto specs = std::make_tuple(
      topics::kJointStates, topics::kImu, topics::kTactile, topics::kPedal, topics::kJointCommand,
      topics::kInterpretation, topics::kTeach, topics::kExamples, topics::kMotion,
      topics::kEditorState, topics::kSimTouch, topics::kSimControl, topics::kDiagnostics, kEstop,
      topics::kExampleEdit);
  for (const auto& g : matrix()) {
    SCOPED_TRACE(g.enclave);
    auto p = must(participant(keystore(), g.enclave));
    std::apply(
        [&](const auto&... spec) {
          auto check = [&](const auto& s) {
            const bool pub = g.publish.count(s.name) > 0, sub = g.subscribe.count(s.name) > 0;
            auto w = p->make_writer(s);
            EXPECT_EQ(w.has_value(), pub)
                << g.enclave << (pub ? " cannot" : " can") << " publish " << s.name;
            auto r = p->make_reader(s, [](const auto&, const auto&) {});
            EXPECT_EQ(r.has_value(), sub)
                << g.enclave << (sub ? " cannot" : " can") << " subscribe to " << s.name;
          };
          (check(spec), ...);
        },
        specs);
  }
}

}  // namespace
