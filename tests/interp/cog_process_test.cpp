// The CoG estimate on the bus (tbt-interpreter, rt/tbt/cog_state, from joint_states and imu only)
// against the simulator's own centre of mass (tbt-sim, rt/tbt/sim/cog_truth, from Bullet), as
// processes in lock-step: standing, squatting, swaying and falling. Each pair of samples is
// matched by stamp (both carry the joint_states sample's).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>

#include "tbt/dds/time.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"
#include "tbt/testing/topic_probe.hpp"

namespace {

using tbt::testing::Process;
using tbt::testing::SimClient;
namespace tmsg = tbt_msgs::msg::dds_;
using CogProbe = tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kCogState)>>;

std::int64_t stamp_ns(const tmsg::CogState_& s) {
  return static_cast<std::int64_t>(s.header().stamp().sec()) * 1000000000 +
         s.header().stamp().nanosec();
}

Eigen::Vector3d position(const tmsg::CogState_& s) {
  return {s.position().x(), s.position().y(), s.position().z()};
}
Eigen::Vector3d velocity(const tmsg::CogState_& s) {
  return {s.velocity().x(), s.velocity().y(), s.velocity().z()};
}

// How far the estimate was from the truth over a stretch of samples.
struct Agreement {
  int pairs = 0;
  double velocity_rms = 0.0, velocity_worst = 0.0;  // m/s
  double height_worst = 0.0;                        // m
  double displacement_worst = 0.0;  // m: x-y moved since the stretch began, estimate vs truth
  double fastest = 0.0;             // m/s: the truth's
  int estimate_falling = 0, truth_falling = 0;  // samples flagged COG_FALLING
  double first_flag = -1.0;  // s into the stretch the estimate first said falling; -1: never
};

class CogProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
    ASSERT_TRUE(d) << d.error().message;
    robot_ = std::make_unique<tbt::robot::Description>(std::move(*d));
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    const auto data =
        std::filesystem::path(tbt::testing::log_path("cog_" + name + "_data")).replace_extension();
    std::filesystem::remove_all(data);
    std::filesystem::create_directories(data);
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{"--lockstep"},
                                     tbt::testing::log_path("cog_sim_" + name));
    interpreter_ = std::make_unique<Process>(
        TBT_INTERPRETER_EXE,
        std::vector<std::string>{"--data-dir", data.string(), "--user", "cog", "--verbose"},
        tbt::testing::log_path("cog_interpreter_" + name));
    client_ = std::make_unique<SimClient>();
    estimates_ = std::make_unique<CogProbe>(client_->participant(), tbt::topics::kCogState);
    truths_ = std::make_unique<CogProbe>(client_->participant(), tbt::topics::kSimCogTruth);
    estimates_->keep_all(true);
    truths_->keep_all(true);
    ASSERT_TRUE(client_->wait_ready()) << "tbt-sim was not discovered";
    ASSERT_TRUE(truths_->reader().wait_for_matched(1, std::chrono::seconds(20)));
    ASSERT_TRUE(estimates_->reader().wait_for_matched(1, std::chrono::seconds(20)))
        << "tbt-interpreter was not discovered";
    // The estimator following the sim: the interpreter may match the sim's joint_states and imu
    // writers after this process matched both, and a lock-step sample written before that is
    // lost to it; so step in small batches until an estimate of a batch's last truth comes in.
    ASSERT_TRUE(step_until_followed()) << "tbt-interpreter never estimated a stepped sample";
    // Standing settled.
    ASSERT_TRUE(step(500));
  }
  void TearDown() override {
    estimates_.reset();
    truths_.reset();
    client_.reset();
    if (interpreter_) {
      EXPECT_EQ(interpreter_->stop(), 0) << "tbt-interpreter did not stop cleanly";
    }
    if (sim_) {
      EXPECT_EQ(sim_->stop(), 0);
    }
  }

  // Steps the sim, then waits until the estimate of the last truth's stamp is in (the
  // interpreter runs on its own).
  bool step(std::uint32_t steps, std::chrono::milliseconds wait = std::chrono::seconds(10)) {
    if (!client_->step(steps)) return false;
    const auto last = truths_->latest();
    if (!last) return false;
    const std::int64_t at = stamp_ns(*last);
    return estimates_->wait([at](const tmsg::CogState_& e) { return stamp_ns(e) >= at; }, wait)
        .has_value();
  }

  bool step_until_followed() {
    for (int i = 0; i < 40; ++i) {
      if (step(25, std::chrono::milliseconds(500))) return true;
    }
    return false;
  }

  // The pairs stamped after `from_ns` and up to `until_ns`, compared.
  Agreement compare(std::int64_t from_ns,
                    std::int64_t until_ns = std::numeric_limits<std::int64_t>::max(),
                    const char* what = "") {
    std::map<std::int64_t, tmsg::CogState_> truth;
    for (const auto& t : truths_->all()) {
      if (stamp_ns(t) > from_ns && stamp_ns(t) <= until_ns) truth.emplace(stamp_ns(t), t);
    }
    Agreement a;
    double sum = 0.0;
    std::optional<Eigen::Vector2d> est0, truth0;
    for (const auto& e : estimates_->all()) {
      const auto it = truth.find(stamp_ns(e));
      if (it == truth.end()) continue;
      const tmsg::CogState_& t = it->second;
      EXPECT_EQ(e.header().frame_id(), "odom");
      EXPECT_EQ(t.header().frame_id(), "world");
      if (!est0) {
        est0 = position(e).head<2>();
        truth0 = position(t).head<2>();
      }
      const double dv = (velocity(e) - velocity(t)).norm();
      sum += dv * dv;
      ++a.pairs;
      a.velocity_worst = std::max(a.velocity_worst, dv);
      a.height_worst = std::max(a.height_worst, std::abs(position(e).z() - position(t).z()));
      a.displacement_worst =
          std::max(a.displacement_worst,
                   ((position(e).head<2>() - *est0) - (position(t).head<2>() - *truth0)).norm());
      a.fastest = std::max(a.fastest, velocity(t).norm());
      if (e.state() == tbt_msgs::msg::COG_FALLING) {
        ++a.estimate_falling;
        if (a.first_flag < 0) a.first_flag = 1e-9 * static_cast<double>(stamp_ns(e) - from_ns);
      }
      if (t.state() == tbt_msgs::msg::COG_FALLING) ++a.truth_falling;
    }
    a.velocity_rms = a.pairs ? std::sqrt(sum / a.pairs) : 0.0;
    std::printf(
        "[cog] %s%s: %d pairs, velocity off by %.4f m/s rms (%.4f worst, truth up to %.3f "
        "m/s), height by %.4f m, x-y displacement by %.4f m; falling: estimate %d, "
        "truth %d samples\n",
        ::testing::UnitTest::GetInstance()->current_test_info()->name(), what, a.pairs,
        a.velocity_rms, a.velocity_worst, a.fastest, a.height_worst, a.displacement_worst,
        a.estimate_falling, a.truth_falling);
    return a;
  }

  // A motion on the feet followed: at least `pairs` compared, the truth faster than `moved` (the
  // motion did move the CoM), the velocity within `rms`, height within 1 cm, x-y within 2 cm,
  // never "falling".
  static void expect_followed(const Agreement& a, int pairs, double moved, double rms) {
    ASSERT_GE(a.pairs, pairs);
    EXPECT_GT(a.fastest, moved) << "the motion did not move the centre of mass";
    EXPECT_LT(a.velocity_rms, rms);
    EXPECT_LT(a.height_worst, 0.01);
    EXPECT_LT(a.displacement_worst, 0.02);
    EXPECT_EQ(a.estimate_falling, 0);
  }

  std::int64_t now_ns() {
    const auto t = truths_->latest();
    return t ? stamp_ns(*t) : 0;
  }

  int motor(const char* name) const { return *robot_->motor_index(name); }

  // Commands the legs (hips, knees, ankles pitch) and waits until the sim has it; with
  // `seconds`, each joint's speed is set so that all arrive together from the last command (a
  // squat whose knees lag its hips pitches the trunk and throws the robot over).
  bool legs(double hip, double knee, double ankle, double seconds = 0.0) {
    std::vector<std::string> names;
    std::vector<double> positions, speeds;
    const std::map<std::string, double> target{{"HipP", hip}, {"Knee", knee}, {"AnkP", ankle}};
    for (std::size_t m = 0; m < robot_->motor_count(); ++m) {
      const std::string& n = robot_->motor_joint(m).name;
      if (n.size() < 5) continue;
      const auto it = target.find(n.substr(5));
      if ((n[4] != 'l' && n[4] != 'r') || it == target.end()) continue;
      names.push_back(n);
      positions.push_back(it->second);
      speeds.push_back(std::max(std::abs(it->second - commanded_[n]), 1e-3) /
                       std::max(seconds, 1e-3));
      commanded_[n] = it->second;
    }
    EXPECT_EQ(names.size(), 6u);
    return client_->command(names, positions, {}, seconds > 0 ? speeds : std::vector<double>{});
  }

  std::map<std::string, double> commanded_;  // per leg joint: the last command's target
  std::unique_ptr<tbt::robot::Description> robot_;
  std::unique_ptr<Process> sim_, interpreter_;
  std::unique_ptr<SimClient> client_;
  std::unique_ptr<CogProbe> estimates_, truths_;
};

TEST_F(CogProcess, StandingTheEstimateIsAtRestAtTheTrueHeightAndBalanced) {
  const std::int64_t from = now_ns();
  ASSERT_TRUE(step(1000));
  const Agreement a = compare(from);
  ASSERT_GE(a.pairs, 90);
  EXPECT_LT(a.velocity_worst, 0.01);
  EXPECT_LT(a.height_worst, 0.005);
  EXPECT_LT(a.displacement_worst, 0.002);
  EXPECT_EQ(a.estimate_falling, 0);
  const auto e = estimates_->latest();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->state(), tbt_msgs::msg::COG_BALANCED);
  EXPECT_GE(e->support().size(), 4u);
  EXPECT_GT(e->support_margin(), 0.005);
}

// A quick squat down in 0.3 s and up again in 0.3 s, the joints together.
TEST_F(CogProcess, AFastSquatIsFollowed) {
  const std::int64_t from = now_ns();
  ASSERT_TRUE(legs(-0.5, 1.0, -0.5, 0.3));
  ASSERT_TRUE(step(600));
  ASSERT_TRUE(legs(0.0, 0.0, 0.0, 0.3));
  ASSERT_TRUE(step(600));
  expect_followed(compare(from), 100, 0.1, 0.03);
}

// Forward and back on the ankles at 0.5 Hz, the commands at 50 Hz as the editor plays (faster or
// wider, the feet rock onto their edges and the robot falls).
TEST_F(CogProcess, SwayingOnTheAnklesIsFollowed) {
  const std::int64_t from = now_ns();
  for (int k = 0; k < 150; ++k) {
    const double t = 0.02 * k;
    ASSERT_TRUE(legs(0.0, 0.0, 0.05 * std::sin(M_PI * t), 0.02));
    ASSERT_TRUE(step(20));
  }
  expect_followed(compare(from), 250, 0.03, 0.02);
}

// A push it recovers from (3 N on the upper back for 0.4 s sways it at up to 0.19 m/s; 3.5 N
// throws it over) is never "falling": the CoM stays over the feet, even when only the toes still
// touch the floor.
TEST_F(CogProcess, APushItRecoversFromIsNotAFall) {
  const std::int64_t from = now_ns();
  const int back = *robot_->sensor_index("s43.upBack");
  ASSERT_TRUE(client_->touch_sensor(back, 3.0, 0.4));
  ASSERT_TRUE(step(1500));
  const Agreement a = compare(from);
  ASSERT_GE(a.pairs, 140);
  EXPECT_GT(a.fastest, 0.1) << "the push did not move it";
  EXPECT_EQ(a.truth_falling, 0) << "it fell: the push is too strong for this test";
  EXPECT_EQ(a.estimate_falling, 0);
  EXPECT_LT(a.velocity_rms, 0.01);
  const auto e = estimates_->latest();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->state(), tbt_msgs::msg::COG_BALANCED);
}

// A 15 N push on the upper back for 0.4 s throws it over: the estimate follows the fall and
// says "falling" while it falls. The impact itself (a few samples where the body bounces on new
// supports and the IMU's 10 ms means blur an abrupt stop) is not followed closely; once it lies
// still the estimate is at rest again.
TEST_F(CogProcess, AFallIsFollowedAndFlaggedFromTheEstimate) {
  const std::int64_t from = now_ns();
  client_->imu_probe().keep_all(true);
  const int back = *robot_->sensor_index("s43.upBack");
  ASSERT_TRUE(client_->touch_sensor(back, 15.0, 0.4));
  ASSERT_TRUE(step(1500));
  // When the trunk passed 45 degrees (what a tilt rule would go by): the IMU's z axis.
  double tilted = -1.0;
  for (const auto& m : client_->imu_probe().all()) {
    const auto& q = m.orientation();
    const double t =
        1e-9 * static_cast<double>(tbt::dds::to_seconds(m.header().stamp()) * 1e9 - from);
    if (t > 0 && 1.0 - 2.0 * (q.x() * q.x() + q.y() * q.y()) < std::cos(M_PI / 4)) {
      tilted = t;
      break;
    }
  }
  ASSERT_GT(tilted, 0.0) << "the trunk never tilted past 45 degrees";
  // The impact: the first truth sample with the CoM below 8 cm (it stands at 26 cm, lies at 4).
  std::int64_t impact = 0;
  for (const auto& t : truths_->all()) {
    if (stamp_ns(t) > from && t.position().z() < 0.08) {
      impact = stamp_ns(t);
      break;
    }
  }
  ASSERT_GT(impact, 0) << "it did not fall";
  const Agreement falling = compare(from, impact - 20'000'000, " (until 20 ms before the impact)");
  ASSERT_GE(falling.pairs, 20);
  EXPECT_GT(falling.fastest, 1.0);
  EXPECT_GT(falling.truth_falling, 0);
  EXPECT_GT(falling.estimate_falling, 0) << "the estimate never said falling";
  std::printf(
      "[cog] the estimate said falling %.0f ms after the push began, the trunk passed 45 "
      "degrees at %.0f ms\n",
      1e3 * falling.first_flag, 1e3 * tilted);
  EXPECT_LT(falling.first_flag, tilted - 0.05) << "no earlier than a tilt rule";
  EXPECT_LT(falling.velocity_rms, 0.1);
  EXPECT_LT(falling.height_worst, 0.02);
  const Agreement lying = compare(impact + 300'000'000, std::numeric_limits<std::int64_t>::max(),
                                  " (lying, from 0.3 s after the impact)");
  ASSERT_GE(lying.pairs, 50);
  EXPECT_LT(lying.velocity_worst, 0.05);
  EXPECT_LT(lying.height_worst, 0.01);
  EXPECT_EQ(lying.estimate_falling, 0);
}

}  // namespace
