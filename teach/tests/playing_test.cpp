// Touching while the motion plays (teach/README.md, "Touching while the motion plays"): the CoG
// velocity that fast mode puts in the context comes from tbt::state::CogEstimator fed with what
// the robot would measure following the motion; at a paused keyframe the CoG is at rest.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "tbt/state/support.hpp"
#include "tbt/teach/fast.hpp"
#include "tbt/teach/profile.hpp"
#include "tbt/teach/sweep.hpp"
#include "tbt/teach/teacher.hpp"

namespace tbt::teach {
namespace {

const robot::Description& robot() {
  return robot::Description::shipped();
}

std::size_t motor(const char* name) {
  return static_cast<std::size_t>(*robot().motor_index(name));
}
int sensor(const char* name) {
  return *robot().sensor_index(name);
}

// Both legs squatting with flat feet and the torso upright (hip -a, knee 2a, ankle -a).
std::vector<double> squat(double a) {
  std::vector<double> q(robot().motor_count(), 0.0);
  for (const char* hip : {"m06.lHipP", "m12.rHipP"}) q[motor(hip)] = -a;
  for (const char* knee : {"m07.lKnee", "m13.rKnee"}) q[motor(knee)] = 2.0 * a;
  for (const char* ankle : {"m08.lAnkP", "m14.rAnkP"}) q[motor(ankle)] = -a;
  return q;
}

// The true vertical velocity of the centre of mass at motion time t of the linear motion
// standing (0) -> squat(depth) (at `bottom`) -> standing (at `end`), its left foot kept flat
// where it is at the zero posture: straight from the kinematics, no estimator.
double true_cog_vz(double depth, double bottom, double end, double t) {
  const auto posture = [&](double at) {
    const double a = at <= bottom ? depth * at / bottom : depth * (end - at) / (end - bottom);
    return squat(a);
  };
  static const int foot = *robot().link_index("l_foot");
  static const Eigen::Isometry3d standing = robot().forward_kinematics()[foot];
  const auto com = [&](double at) {
    const auto q = posture(at);
    const Eigen::Isometry3d root = standing * robot().forward_kinematics(q)[foot].inverse();
    return state::centre_of_mass(robot(), robot().forward_kinematics(q, root));
  };
  constexpr double h = 1e-5;
  return (com(t).z() - com(t - h).z()) / h;  // arriving at t
}

interp::Options with_cog(bool on) {
  interp::Options o = interp::recommended_options();
  o.cog_velocity = on;
  return o;
}

TEST(Playing, TheCogVelocityIsAtRestPausedAndHasTheSignOfTheMotionPlaying) {
  // A fast squat: down to a = 0.5 in 0.2 s (the knees at 5 rad/s), up again in 0.4 s; the same
  // posture at 0.15 s going down and at 0.3 s coming up. (Right after the turn the estimate
  // overshoots: the linear motion turns within one sample, which the estimator's fusion takes
  // for a steady change over it; the excess fades with its 0.05 s time constant.)
  constexpr double kDepth = 0.5, kBottom = 0.2, kEnd = 0.6, kDown = 0.15, kUp = 0.3;
  const std::vector<TargetKeyframe> draft = {{kBottom, squat(kDepth)}, {kEnd, squat(0.0)}};
  FastStudio studio(robot(), with_cog(true), squat(0.0), 5);
  ASSERT_TRUE(studio.add_draft(draft));
  const std::size_t m = robot().motor_count();
  const std::vector<Press> head = {{sensor("s80.headTopF"), 0.5, 0.3}};
  const auto vz = [&] { return studio.last_context()[m + 4]; };
  ASSERT_EQ(studio.interpreter().context_size(), m + 5);

  // Going down: the knees bend, the centre of mass drops, as fast as the kinematics say.
  auto down = studio.play_to(kDown, 0.5);
  ASSERT_TRUE(down) << down.error().message;
  EXPECT_NEAR(down->velocity[motor("m07.lKnee")], 5.0, 1e-6) << "2 x 0.5 rad in 0.2 s";
  auto r = studio.touch(head);
  ASSERT_TRUE(r && r->seen);
  ASSERT_EQ(studio.last_context().size(), m + 5);
  const double truth_down = true_cog_vz(kDepth, kBottom, kEnd, kDown);
  EXPECT_LT(truth_down, -0.1);
  EXPECT_LT(vz(), -0.1);
  EXPECT_NEAR(vz(), truth_down, 0.01) << "the estimator follows the motion it is fed";
  EXPECT_LT(std::abs(studio.last_context()[m + 2]), 0.03) << "straight down: little x";
  EXPECT_LT(std::abs(studio.last_context()[m + 3]), 0.01) << "no y";
  EXPECT_DOUBLE_EQ(studio.passing_estimate().velocity.z(), vz());
  const double posture_down = studio.last_context()[motor("m07.lKnee")];

  // Coming up through the same posture (the interpreter knows nothing yet: the motion is as it
  // was).
  auto up = studio.play_to(kUp, 0.5);
  ASSERT_TRUE(up);
  EXPECT_NEAR(up->velocity[motor("m07.lKnee")], -2.5, 1e-6);
  r = studio.touch(head);
  ASSERT_TRUE(r && r->seen);
  EXPECT_GT(vz(), 0.05);
  // (The joints' measurement noise, 0.5 mrad per sample, moves the estimate by a few mm/s.)
  EXPECT_NEAR(vz(), true_cog_vz(kDepth, kBottom, kEnd, kUp), 0.02);
  EXPECT_NEAR(studio.last_context()[motor("m07.lKnee")], posture_down, 0.01)
      << "the same posture either way (within the measurement's noise)";

  // At a paused keyframe the robot is at rest: exactly 0, as before the estimator existed.
  ASSERT_TRUE(studio.seek(kBottom));
  r = studio.touch(head);
  ASSERT_TRUE(r && r->seen);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(studio.last_context()[m + 2 + i], 0.0);
  // And a touch after play_to then another edit is a paused one too.
  ASSERT_TRUE(studio.play_to(kDown, 0.5));
  ASSERT_TRUE(studio.set_posture(studio.session().posture()));
  r = studio.touch(head);
  ASSERT_TRUE(r && r->seen);
  EXPECT_EQ(vz(), 0.0);

  // Without the option the context has no CoG part at all.
  FastStudio plain(robot(), with_cog(false), squat(0.0), 5);
  ASSERT_TRUE(plain.add_draft(draft));
  ASSERT_TRUE(plain.play_to(kDown, 0.5));
  r = plain.touch(head);
  ASSERT_TRUE(r && r->seen);
  EXPECT_EQ(plain.last_context().size(), m + 2);
}

TEST(Playing, TheImuSampleIsUprightAtRestAndFeelsTheMotion) {
  FastStudio studio(robot(), with_cog(true), squat(0.0), 1, {}, Measurement{0.0, 0.0});
  ASSERT_TRUE(studio.add_draft(std::vector<TargetKeyframe>{{0.3, squat(0.5)}, {0.6, squat(0.0)}}));
  // Standing still before the squat: upright, gravity alone.
  const state::ImuSample still = studio.imu_at(0.0, 0.01);
  EXPECT_NEAR(still.specific_force.z(), state::kGravity, 1e-6);
  EXPECT_NEAR(still.specific_force.head<2>().norm(), 0.0, 1e-6);
  EXPECT_NEAR(still.orientation.angularDistance(Eigen::Quaterniond::Identity()), 0.0, 1e-9);
  // The squat keeps the torso upright (flat feet). Going down it drops faster and faster (less
  // than g on the sensor); at the bottom the motion turns within one sample: 2 x 0.13 m/s in
  // 10 ms, 2.6 g more (a real robot's servos could not).
  const state::ImuSample sitting = studio.imu_at(0.15, 0.01);
  EXPECT_NEAR(sitting.orientation.angularDistance(Eigen::Quaterniond::Identity()), 0.0, 1e-9);
  EXPECT_LT(sitting.specific_force.z(), state::kGravity - 0.2);
  EXPECT_NEAR(sitting.specific_force.x(), 0.0, 0.5);
  EXPECT_GT(studio.imu_at(0.31, 0.01).specific_force.z(), state::kGravity + 20.0);
  EXPECT_NEAR(studio.imu_at(0.30, 0.01).specific_force.z(), sitting.specific_force.z(), 1.0)
      << "a sample sees nothing after its instant";
}

// A version-2 protocol whose top of the head means "deeper" going down and "higher" coming up.
const char* const kUpDown = R"({
  "format": "tbt-teacher", "version": 2, "name": "updown", "seed": 3, "tolerance": 0.05,
  "target": {
    "draft": [{"time": 0.3, "posture": {"m07.lKnee": 0.8}}, {"time": 0.6, "posture": {"m07.lKnee": 0}}],
    "keyframes": [{"time": 0.3, "posture": {"m07.lKnee": 1.0}}, {"time": 0.6, "posture": {"m07.lKnee": 0}}]
  },
  "protocol": {"rules": [
    {"name": "deeper", "sensors": ["s80.headTopF"], "change": {"m07.lKnee": 0.3},
     "when": {"velocity": {"m07.lKnee": {"min": 0.3}}}},
    {"name": "higher", "sensors": ["s80.headTopF"], "change": {"m07.lKnee": -0.3},
     "when": {"velocity": {"m07.lKnee": {"max": -0.3}}}}
  ]},
  "playback": {"touch": "playing"}
})";

TEST(Playing, TheProtocolReaderReadsTheWayTheRobotMoves) {
  auto p = parse_profile(kUpDown, "updown.json", robot());
  ASSERT_TRUE(p) << p.error().message;
  const std::vector<Press> head = {{sensor("s80.headTopF"), 0.6, 0.3}};
  std::vector<double> q(robot().motor_count(), 0.0), v(q.size(), 0.0);
  q[motor("m07.lKnee")] = 0.5;
  v[motor("m07.lKnee")] = 2.0;
  EXPECT_NEAR(read_protocol(*p, robot(), head, q, v)[motor("m07.lKnee")], 0.3, 1e-12);
  v[motor("m07.lKnee")] = -2.0;
  EXPECT_NEAR(read_protocol(*p, robot(), head, q, v)[motor("m07.lKnee")], -0.3, 1e-12);
  EXPECT_EQ(read_protocol(*p, robot(), head, q)[motor("m07.lKnee")], 0.0) << "paused: neither";
}

// A studio that only knows paused touches (as the DDS mode's editor does) says so.
class PausedOnly : public Studio {
 public:
  Result<std::vector<double>> seek(double) override {
    return std::vector<double>(robot().motor_count(), 0.0);
  }
  Result<Response> touch(std::span<const Press>) override { return Response{}; }
  Result<std::vector<double>> teach(std::span<const double>) override {
    return std::vector<double>();
  }
  Result<void> set_posture(std::span<const double>) override { return {}; }
  Result<void> keep_keyframe() override { return {}; }
};

TEST(Playing, AStudioThatCannotPlayRefusesAPlayingTeacher) {
  auto p = parse_profile(kUpDown, "updown.json", robot());
  ASSERT_TRUE(p);
  PausedOnly studio;
  auto run = run_teacher(*p, robot(), studio, 1);
  ASSERT_FALSE(run);
  EXPECT_EQ(run.error().code, ErrorCode::kUnsupported);
}

TEST(Playing, ATeacherTouchingWhilePlayingConvergesAndLogsIt) {
  auto p = parse_profile(kUpDown, "updown.json", robot());
  ASSERT_TRUE(p) << p.error().message;
  auto run = run_fast(*p, robot(), with_cog(true), 3);
  ASSERT_TRUE(run) << run.error().message;
  EXPECT_EQ(run->keyframes_within, run->keyframes);
  ASSERT_FALSE(run->log.empty());
  for (const TouchRecord& r : run->log) {
    EXPECT_TRUE(r.playing);
    EXPECT_EQ(r.rules, "deeper") << "the bottom is reached going down";
  }
}

// Paused touches have the CoG at rest: turning the option on changes nothing for a teacher who
// never touches while the motion plays (the shipped teachers, the population), to the digit.
TEST(Playing, ThePausedTeachersAreUnchangedByTheCogVelocity) {
  auto p = load_profile(std::string(TBT_TEACHERS_DIR) + "/limb_local.json", robot());
  ASSERT_TRUE(p) << p.error().message;
  p->keyframes.resize(36);  // two rounds: enough
  auto off = run_fast(*p, robot(), with_cog(false), 2);
  auto on = run_fast(*p, robot(), with_cog(true), 2);
  ASSERT_TRUE(off && on);
  EXPECT_EQ(off->touches, on->touches);
  EXPECT_EQ(off->taught, on->taught);
  EXPECT_EQ(off->final_rms, on->final_rms);
  EXPECT_EQ(off->corrections_per_touch, on->corrections_per_touch);
}

// The claim of teach/README.md ("Touching while the motion plays"), on one seed: where the top
// of the head means deeper going down and higher coming up, the fast squat needs the CoG velocity
// (less than half the corrections with it); where it always means the same, it costs nothing.
TEST(Playing, TheFastUpDownTeacherNeedsTheCogVelocityAndItsControlDoesNot) {
  const std::string dir = std::string(TBT_TEACHERS_DIR) + "/playing/";
  auto updown = load_profile(dir + "updown_fast.json", robot());
  auto plain = load_profile(dir + "plain_fast.json", robot());
  ASSERT_TRUE(updown && plain);
  auto off = run_fast(*updown, robot(), with_cog(false), updown->seed);
  auto on = run_fast(*updown, robot(), with_cog(true), updown->seed);
  ASSERT_TRUE(off && on);
  EXPECT_EQ(on->keyframes_within, on->keyframes);
  EXPECT_LT(on->corrections_per_touch, 0.5 * off->corrections_per_touch)
      << on->corrections_per_touch << " against " << off->corrections_per_touch;
  auto plain_off = run_fast(*plain, robot(), with_cog(false), plain->seed);
  auto plain_on = run_fast(*plain, robot(), with_cog(true), plain->seed);
  ASSERT_TRUE(plain_off && plain_on);
  EXPECT_LT(plain_on->corrections_per_touch, plain_off->corrections_per_touch + 0.02);
}

}  // namespace
}  // namespace tbt::teach
