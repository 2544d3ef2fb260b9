// The teaching loop end to end on the simulator, as processes: tbt-sim (lock-step),
// tbt-interpreter and tbt-editor; the test plays the teacher through the virtual finger, the pedal
// topic and the editor's API.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "tbt/dds/time.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/editor_client.hpp"
#include "tbt/testing/interpreter_helpers.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"

namespace {

using json = nlohmann::json;
using tbt::testing::Process;
namespace tmsg = tbt_msgs::msg::dds_;

class TeachingLoop : public ::testing::Test {
 protected:
  void SetUp() override {
    auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
    ASSERT_TRUE(d);
    robot_ = std::make_unique<tbt::robot::Description>(std::move(*d));
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    port_ = 18500 + std::atoi(std::getenv("TBT_DOMAIN_ID") ? std::getenv("TBT_DOMAIN_ID") : "0");
    data_ = std::filesystem::path(tbt::testing::log_path("teach_" + name + "_data"))
                .replace_extension();
    std::filesystem::remove_all(data_);
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{"--lockstep"},
                                     tbt::testing::log_path("teach_sim_" + name));
    start_interpreter();
    editor_ =
        std::make_unique<Process>(TBT_EDITOR_EXE,
                                  std::vector<std::string>{"--http-port", std::to_string(port_),
                                                           "--data-dir", data_.string()},
                                  tbt::testing::log_path("teach_editor_" + name));
    client_ = std::make_unique<tbt::testing::SimClient>();
    interpretations_ = std::make_unique<
        tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kInterpretation)>>>(
        client_->participant(), tbt::topics::kInterpretation);
    examples_ = std::make_unique<
        tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kExamples)>>>(
        client_->participant(), tbt::topics::kExamples);
    diagnostics_ = std::make_unique<
        tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kDiagnostics)>>>(
        client_->participant(), tbt::topics::kDiagnostics);
    auto pw = client_->participant().make_writer(tbt::topics::kPedal);
    ASSERT_TRUE(pw);
    pedal_ = std::move(*pw);
    ASSERT_TRUE(client_->wait_ready());
    ASSERT_TRUE(pedal_->wait_for_matched(1, std::chrono::seconds(20)))
        << "the editor did not subscribe the pedal";
    ASSERT_TRUE(interpretations_->reader().wait_for_matched(1, std::chrono::seconds(20)));
    api_ = std::make_unique<tbt::testing::EditorClient>(port_);
    ASSERT_TRUE(api_->wait_up());
    ASSERT_TRUE(tbt::testing::step_until_interpreter_ready(*client_, *diagnostics_))
        << "the interpreter never reported its skin baseline ready";
  }
  void TearDown() override {
    pedal_.reset();
    diagnostics_.reset();
    examples_.reset();
    interpretations_.reset();
    client_.reset();
    for (auto* p : {&editor_, &interpreter_, &sim_}) {
      if (*p) {
        EXPECT_EQ((*p)->stop(), 0);
      }
    }
  }

  void start_interpreter() {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    interpreter_ = std::make_unique<Process>(
        TBT_INTERPRETER_EXE,
        // This test is about the editor-interpreter loop; the simulated robot sways after a posture
        // change (weight moving between sole sensors by up to ~0.3 FS), which the default
        // --support-margin 0.2 does not absorb: see the README's known limits.
        std::vector<std::string>{"--data-dir", data_.string(), "--user", "teacher", "--verbose",
                                 "--support-margin", "0.6"},
        tbt::testing::log_path("teach_interpreter_" + name));
  }
  std::vector<json> keyframes() {
    return json::parse(api_->get("/api/motion").text)["keyframes"].get<std::vector<json>>();
  }
  double joint(int motor) { return client_->joints().position()[motor]; }
  // Teaches "this press means neck pitch `pitch`" at the paused playhead, through pedal + slider.
  void teach_neck(std::uint64_t episode, double pitch) {
    ASSERT_TRUE(pedal(true));
    ASSERT_TRUE(api_->wait_state([](const json& s) { return s["mode"] == "teach"; }));
    auto slide = api_->post("/api/joints", {{"m01.neckP", pitch}});
    ASSERT_EQ(slide.status, 200) << slide.text;
    ASSERT_TRUE(client_->step(300));
    ASSERT_TRUE(pedal(false));
    auto ack =
        examples_->wait([&](const tmsg::TeachingExample_& e) { return e.episode_id() == episode; },
                        std::chrono::seconds(10));
    ASSERT_TRUE(ack) << "the interpreter did not acknowledge the taught example";
  }
  int head_top() const { return tbt::testing::head_top_sensor(*robot_); }
  std::optional<tmsg::Interpretation_> press(int sensor) {
    const std::uint64_t last = last_episode_;
    if (!client_->touch_sensor(sensor, 0.5 * robot_->sensors()[sensor].full_scale, 0.3))
      return std::nullopt;
    if (!client_->step(800)) return std::nullopt;
    auto f = interpretations_->wait(
        [&](const tmsg::Interpretation_& i) { return i.is_final() && i.episode_id() > last; },
        std::chrono::seconds(10));
    if (f) last_episode_ = f->episode_id();
    return f;
  }
  bool pedal(bool pressed) {
    tmsg::Pedal_ p;
    p.header().stamp(tbt::dds::stamp_now());
    p.pressed(pressed);
    p.source("test");
    if (!pedal_->write(p)) return false;
    return pedal_->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)) ==
           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
  }
  json state() { return api_->state(); }
  bool wait_state(const std::function<bool(const json&)>& pred) { return api_->wait_state(pred); }

  std::unique_ptr<tbt::robot::Description> robot_;
  int port_ = 0;
  std::uint64_t last_episode_ = 0;
  std::filesystem::path data_;
  std::unique_ptr<Process> sim_, interpreter_, editor_;
  std::unique_ptr<tbt::testing::SimClient> client_;
  std::unique_ptr<
      tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kInterpretation)>>>
      interpretations_;
  std::unique_ptr<tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kExamples)>>>
      examples_;
  std::unique_ptr<
      tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kDiagnostics)>>>
      diagnostics_;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kPedal)>>> pedal_;
  std::unique_ptr<tbt::testing::EditorClient> api_;
};

TEST_F(TeachingLoop, UntaughtTouchMovesNothingTeachThenTheSameTouchMovesAsTaughtAndUndoRestores) {
  const int sensor = head_top();
  const int neck = *robot_->motor_index("m01.neckP");
  // A motion of two keyframes (the standing posture) to work on; paused at 0.
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 2.0}}).status, 200);
  // Before anything is taught, a press moves nothing and adds no keyframe.
  auto first = press(sensor);
  ASSERT_TRUE(first);
  ASSERT_TRUE(wait_state([](const json& s) { return s["touches"] == 1; }));
  EXPECT_EQ(state()["keyframes"], 2);
  const double before = joint(neck);

  // Pedal: the sliders take over; show "look down" and release.
  ASSERT_TRUE(pedal(true));
  ASSERT_TRUE(wait_state([](const json& s) { return s["mode"] == "teach"; }));
  auto slide = api_->post("/api/joints", {{"m01.neckP", 0.3}});
  ASSERT_EQ(slide.status, 200) << slide.text;
  ASSERT_TRUE(client_->step(300));
  EXPECT_NEAR(joint(neck), 0.3, 0.03) << "the slider moves the robot";
  ASSERT_TRUE(pedal(false));
  auto ack =
      examples_->wait([](const tmsg::TeachingExample_&) { return true; }, std::chrono::seconds(10));
  ASSERT_TRUE(ack) << "the interpreter did not acknowledge the taught example";
  EXPECT_NEAR(ack->shown_change()[neck], 0.3 - before, 0.03)
      << "shown = slider posture - posture before";
  EXPECT_EQ(ack->episode_id(), first->episode_id());
  EXPECT_TRUE(wait_state([](const json& s) { return s["taught"] == 1 && s["pending_teach"] == 0; }))
      << "taught counts once acknowledged";

  // At another instant, the same press now means "look down": a keyframe appears there and the
  // robot goes there.
  ASSERT_EQ(api_->post("/api/seek", {{"time", 1.0}}).status, 200);
  ASSERT_TRUE(client_->step(600));
  const double neck_at_1 = state()["posture"][neck];
  ASSERT_NEAR(joint(neck), neck_at_1, 0.03);
  const auto keyframes_before = keyframes();
  auto second = press(sensor);
  ASSERT_TRUE(second);
  // The taught change comes back in proportion to the pressure read (the same force reads a
  // little differently once the robot has moved), and the posture here differs from the taught
  // one (the neck is half-way, 0.15 rad, 1.5 context floors): the default kernel keeps at least
  // half of the taught size anywhere and never more than it (one example).
  const double ratio = second->touch()[sensor] / first->touch()[sensor];
  EXPECT_NEAR(ratio, 1.0, 0.35) << "the same press should read about the same";
  EXPECT_GE(second->change()[neck], 0.5 * 0.3 * ratio - 0.01) << "ratio " << ratio;
  EXPECT_LE(second->change()[neck], 0.3 * ratio + 0.01) << "ratio " << ratio;
  ASSERT_TRUE(wait_state([](const json& s) { return s["touches"] == 2 && s["keyframes"] == 3; }));
  ASSERT_TRUE(client_->step(300));
  EXPECT_NEAR(joint(neck), neck_at_1 + second->change()[neck], 0.07)
      << "applied at the paused instant";
  // Undo restores the keyframes exactly, and the robot goes back.
  ASSERT_EQ(api_->post("/api/undo").status, 200);
  EXPECT_EQ(keyframes(), keyframes_before);
  ASSERT_TRUE(client_->step(600));
  EXPECT_NEAR(joint(neck), neck_at_1, 0.05);
  auto counters = api_->get("/api/counters").body;
  EXPECT_EQ(counters["touches"], 2);
  EXPECT_EQ(counters["taught"], 1);
  EXPECT_DOUBLE_EQ(counters["ratio"].get<double>(), 0.5);
  EXPECT_EQ(counters["series"].size(), 3U) << "one sample per touch and per taught example";
}

TEST_F(TeachingLoop, CompliantJointsShowTheChangeByHand) {
  // The teacher moves the left arm by hand (the virtual finger pushes the front of the forearm)
  // while the pedal holds it compliant; the measured posture is what is taught.
  int forearm = -1;
  for (int id : robot_->link_sensors(*robot_->link_index("l_forearm"))) {
    if (robot_->sensors()[id].normal.x() > 0.9) forearm = id;
  }
  ASSERT_GE(forearm, 0);
  const std::vector<std::string> arm = {"m16.lShP", "m17.lShR", "m18.lElbow"};
  ASSERT_EQ(api_->post("/api/compliant", {{"joints", arm}}).status, 200);
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  auto episode = press(head_top());
  ASSERT_TRUE(episode);
  ASSERT_TRUE(pedal(true));
  ASSERT_TRUE(wait_state([](const json& s) { return s["mode"] == "teach"; }));
  ASSERT_TRUE(client_->step(100));
  ASSERT_TRUE(client_->touch_sensor(forearm, 2.0, 0.5));
  ASSERT_TRUE(client_->step(700));
  double moved = 0.0;
  for (const auto& n : arm) moved = std::max(moved, std::abs(joint(*robot_->motor_index(n))));
  ASSERT_GT(moved, 0.15) << "the compliant arm follows the push";
  std::vector<double> by_hand;
  for (const auto& n : arm) by_hand.push_back(joint(*robot_->motor_index(n)));
  ASSERT_TRUE(pedal(false));
  auto ack = examples_->wait(
      [&](const tmsg::TeachingExample_& e) { return e.episode_id() == episode->episode_id(); },
      std::chrono::seconds(10));
  ASSERT_TRUE(ack);
  for (std::size_t i = 0; i < arm.size(); ++i) {
    EXPECT_NEAR(ack->shown_change()[*robot_->motor_index(arm[i])], by_hand[i], 0.03) << arm[i];
  }
  // The shown posture is now in the keyframe, and the arm is stiff again: another push does not
  // move it.
  EXPECT_NEAR(keyframes()[0]["position"][*robot_->motor_index(arm[0])].get<double>(), by_hand[0],
              0.03);
  ASSERT_TRUE(client_->step(200));
  const double held = joint(*robot_->motor_index(arm[0]));
  ASSERT_TRUE(client_->touch_sensor(forearm, 2.0, 0.5));
  ASSERT_TRUE(client_->step(700));
  EXPECT_NEAR(joint(*robot_->motor_index(arm[0])), held, 0.05);
}

TEST_F(TeachingLoop, KilledInterpreterIsReportedTheMotionIsKeptAndTeachingResumes) {
  const int sensor = head_top();
  const int neck = *robot_->motor_index("m01.neckP");
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 2.0}}).status, 200);
  auto first = press(sensor);
  ASSERT_TRUE(first);
  teach_neck(first->episode_id(), 0.3);
  ASSERT_EQ(api_->post("/api/joints", {{"m01.neckP", 0.0}}).status, 200);
  ASSERT_TRUE(client_->step(300));
  const auto motion = keyframes();

  interpreter_->kill_hard();
  EXPECT_TRUE(api_->wait_state([](const json& s) { return s["health"]["interpreter"] == false; },
                               std::chrono::seconds(15)))
      << "the editor reports the interpreter lost";
  EXPECT_EQ(keyframes(), motion) << "the motion is kept";
  // A teach while it is away is reported as not acknowledged, not counted as taught.
  ASSERT_TRUE(pedal(true));
  ASSERT_TRUE(wait_state([](const json& s) { return s["mode"] == "teach"; }));
  ASSERT_TRUE(pedal(false));
  EXPECT_TRUE(api_->wait_state(
      [](const json& s) { return s["teach_failed"] == 1 && s["pending_teach"] == 0; },
      std::chrono::seconds(15)));
  EXPECT_EQ(state()["taught"], 1);

  // It comes back (same database): the editor sees it and the taught touch works again.
  start_interpreter();
  ASSERT_TRUE(api_->wait_state([](const json& s) { return s["health"]["interpreter"] == true; },
                               std::chrono::seconds(20)));
  ASSERT_TRUE(
      tbt::testing::step_until_interpreter_ready(*client_, *diagnostics_, interpreter_->pid()));
  auto again = press(sensor);
  ASSERT_TRUE(again);
  // (At the taught posture again: the taught change, in proportion to the pressure read.)
  const double ratio = again->touch()[sensor] / first->touch()[sensor];
  EXPECT_NEAR(ratio, 1.0, 0.35) << "the same press should read about the same";
  EXPECT_NEAR(again->change()[neck], 0.3 * ratio, 0.03) << "the example survived the crash";
  ASSERT_TRUE(client_->step(300));
  EXPECT_NEAR(joint(neck), again->change()[neck], 0.07) << "and the editor applies it";
}

}  // namespace
