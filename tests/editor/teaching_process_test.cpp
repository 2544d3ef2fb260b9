// The teaching loop end to end on the simulator, as processes: tbt-sim (lock-step),
// tbt-interpreter and tbt-editor; the test plays the teacher through the virtual finger, the pedal
// topic and the editor's API.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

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
        // The interpreter's own defaults, as the main job runs it.
        std::vector<std::string>{"--data-dir", data_.string(), "--user", "teacher", "--verbose"},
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
  // The final interpretation `is_it` picks, stepping the lock-step simulator on (bounded: 2 s
  // more of sim time) while the episode has not ended yet: on a busy machine (tests in parallel)
  // it was seen to end later in sim time than the 0.8 s a press steps first.
  std::optional<tmsg::Interpretation_> final_stepping(
      const std::function<bool(const tmsg::Interpretation_&)>& is_it) {
    std::optional<tmsg::Interpretation_> f;
    for (int more = 0; more <= 10 && !f; ++more) {
      if (more > 0 && !client_->step(200)) return std::nullopt;
      f = interpretations_->wait(
          [&](const tmsg::Interpretation_& i) { return i.is_final() && is_it(i); },
          std::chrono::seconds(more == 0 ? 5 : 1));
    }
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
  // The robot follows at the soft speed (1 rad/s): step on until it is there, at most 2 s.
  for (int i = 0; i < 20 && std::abs(joint(neck) - 0.3) > 0.03; ++i) {
    ASSERT_TRUE(client_->step(100));
  }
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

  // The counters are the user's, not the process's: a restarted editor goes on from them.
  ASSERT_EQ(editor_->stop(), 0);
  const auto file = data_ / "motions" / "counters.teacher.json";
  ASSERT_TRUE(std::filesystem::exists(file)) << "the counters are not on disk";
  editor_ = std::make_unique<Process>(
      TBT_EDITOR_EXE,
      std::vector<std::string>{"--http-port", std::to_string(port_), "--data-dir", data_.string()},
      tbt::testing::log_path("teach_editor_restarted"));
  ASSERT_TRUE(api_->wait_up());
  // Loaded once the interpreter (the editor has no --user) says whose examples it keeps.
  ASSERT_TRUE(api_->wait_state([&](const json&) {
    const auto c = api_->get("/api/counters").body;
    return c["touches"] == 2 && c["taught"] == 1;
  })) << api_->get("/api/counters").text;
}

TEST_F(TeachingLoop, AnUnreadableCountersFileIsKeptAsideAndSaid) {
  ASSERT_EQ(editor_->stop(), 0);
  const auto dir = data_ / "motions";
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir / "counters.teacher.json");
    f << "{\"format\": \"tbt-counters\", \"version\": 1, \"touches\": -3}";
  }
  editor_ = std::make_unique<Process>(
      TBT_EDITOR_EXE,
      std::vector<std::string>{"--http-port", std::to_string(port_), "--data-dir", data_.string()},
      tbt::testing::log_path("teach_editor_unreadable"));
  ASSERT_TRUE(api_->wait_up());
  ASSERT_TRUE(api_->wait_state([](const json& s) {
    return s["last_error"].get<std::string>().find("is not a tbt-counters v1 file") !=
           std::string::npos;
  })) << state().dump();
  EXPECT_TRUE(std::filesystem::exists(dir / "counters.teacher.json.unreadable"));
  EXPECT_EQ(api_->get("/api/counters").body["touches"], 0);
}

// A taught touch moves the robot when the finger lifts: the interpreter's "released" sample is
// applied as a preview while the episode's release hold still runs (the lock-step simulator is
// not stepped, so the hold cannot end meanwhile), and the final interpretation then counts the
// touch without another edit.
TEST_F(TeachingLoop, ATaughtTouchIsAppliedWhenTheFingerLifts) {
  const int sensor = head_top();
  const int neck = *robot_->motor_index("m01.neckP");
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 2.0}}).status, 200);
  auto first = press(sensor);
  ASSERT_TRUE(first);
  teach_neck(first->episode_id(), 0.3);
  ASSERT_EQ(api_->post("/api/seek", {{"time", 1.0}}).status, 200);
  ASSERT_TRUE(client_->step(600));
  const double neck_at_1 = state()["posture"][neck];
  const auto touches = state()["touches"].get<int>();
  const auto edits = state()["revision"].get<int>();
  ASSERT_TRUE(client_->touch_sensor(sensor, 0.5 * robot_->sensors()[sensor].full_scale, 0.3));
  std::optional<tmsg::Interpretation_> released;
  for (int i = 0; i < 100 && !released; ++i) {
    ASSERT_TRUE(client_->step(10));
    released = interpretations_->wait(
        [&](const tmsg::Interpretation_& x) {
          return !x.is_final() && x.episode_id() > first->episode_id() &&
                 x.end_reason() == tbt::topics::kReleasedReason;
        },
        std::chrono::milliseconds(0));
  }
  ASSERT_TRUE(released) << "no released interpretation within 1 s of the press";
  EXPECT_GT(released->change()[neck], 0.1);
  ASSERT_TRUE(wait_state([&](const json& s) {
    return std::abs(s["posture"][neck].get<double>() - (neck_at_1 + released->change()[neck])) <
           1e-6;
  })) << "the preview was not applied: "
      << state()["posture"][neck];
  EXPECT_EQ(state()["touches"], touches) << "counted only once final";
  EXPECT_EQ(state()["latest_episode"]["final"], false) << "applied before the final";
  ASSERT_TRUE(client_->step(400));  // the hold ends
  auto final = interpretations_->wait(
      [&](const tmsg::Interpretation_& x) {
        return x.is_final() && x.episode_id() == released->episode_id();
      },
      std::chrono::seconds(10));
  ASSERT_TRUE(final);
  ASSERT_TRUE(wait_state([&](const json& s) { return s["touches"] == touches + 1; }));
  EXPECT_EQ(state()["revision"].get<int>(), edits + 1) << "one edit for the touch, not two";
  EXPECT_NEAR(state()["posture"][neck].get<double>(), neck_at_1 + final->change()[neck], 1e-6);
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
  // The editor's stiff command comes over the bus on its own time: step until the arm holds the
  // keyframe (there and still), at most 5 s of simulated time, then push.
  const int shoulder = *robot_->motor_index(arm[0]);
  double held = joint(shoulder);
  bool holding = false;
  for (int i = 0; i < 50 && !holding; ++i) {
    ASSERT_TRUE(client_->step(100));
    const double now = joint(shoulder);
    holding = std::abs(now - held) < 0.003 && std::abs(now - by_hand[0]) < 0.03;
    held = now;
  }
  ASSERT_TRUE(holding) << "the arm does not hold the taught keyframe: at " << held << ", keyframe "
                       << by_hand[0];
  ASSERT_TRUE(client_->touch_sensor(forearm, 2.0, 0.5));
  ASSERT_TRUE(client_->step(700));
  EXPECT_NEAR(joint(shoulder), held, 0.05);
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
  const std::size_t writers = interpretations_->reader().matched_total();
  start_interpreter();
  ASSERT_TRUE(api_->wait_state([](const json& s) { return s["health"]["interpreter"] == true; },
                               std::chrono::seconds(20)));
  ASSERT_TRUE(interpretations_->wait_for_new_writer(writers));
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

// The page sends the episode it shows with the pedal: that episode is taught, and one that is not
// the pedal's (unknown, stale since a newer touch, or still live) is refused with the reason and
// sends nothing. Without an episode the state says which touch the pedal will teach.
TEST_F(TeachingLoop, PedalTeachesTheShownEpisodeAndRefusesOthers) {
  const int sensor = head_top();
  const int neck = *robot_->motor_index("m01.neckP");
  tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kTeach)>> teaches(
      client_->participant(), tbt::topics::kTeach);
  teaches.keep_all(true);
  ASSERT_TRUE(teaches.reader().wait_for_matched(1, std::chrono::seconds(20)));
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  auto teach_episode_is = [&](std::uint64_t id) {
    return wait_state([id](const json& s) {
      return s["teach_episode"].is_object() && s["teach_episode"]["episode"] == id;
    });
  };
  auto pedal_for = [&](std::uint64_t id) {
    return api_->post("/api/pedal", {{"pressed", true}, {"episode", id}});
  };
  auto says = [](const tbt::testing::ApiReply& r, const std::string& what) {
    return r.body.is_object() && r.body["error"].is_string() &&
           r.body["error"].get<std::string>().find(what) != std::string::npos;
  };

  auto first = press(sensor);
  ASSERT_TRUE(first);
  const std::string e1 = "episode " + std::to_string(first->episode_id());
  ASSERT_TRUE(teach_episode_is(first->episode_id())) << state().dump();
  const json te = state()["teach_episode"];
  ASSERT_FALSE(te["touch"].empty()) << te.dump();
  EXPECT_EQ(te["touch"][0]["name"], robot_->sensors()[sensor].name) << "strongest first";
  EXPECT_NEAR(te["touch"][0]["intensity"].get<double>(), first->touch()[sensor], 1e-6);

  // An episode the editor never saw.
  auto unknown = pedal_for(first->episode_id() + 1000);
  EXPECT_EQ(unknown.status, 409) << unknown.text;
  EXPECT_TRUE(says(unknown, "the pedal would teach " + e1)) << unknown.text;
  EXPECT_EQ(api_->post("/api/pedal", {{"pressed", true}, {"episode", "12"}}).status, 400);
  EXPECT_EQ(api_->post("/api/pedal", {{"pressed", true}, {"episode", 0}}).status, 400);

  // A newer touch since: the first one, still on the page, is stale.
  auto second = press(sensor);
  ASSERT_TRUE(second);
  const std::string e2 = "episode " + std::to_string(second->episode_id());
  ASSERT_TRUE(teach_episode_is(second->episode_id()));
  auto stale = pedal_for(first->episode_id());
  EXPECT_EQ(stale.status, 409) << stale.text;
  EXPECT_TRUE(says(stale, "the page shows " + e1)) << stale.text;
  EXPECT_TRUE(says(stale, "the pedal would teach " + e2)) << stale.text;
  EXPECT_EQ(state()["mode"], "pause");

  // A touch still going on (live) cannot be taught.
  const std::uint64_t before_live = second->episode_id();
  ASSERT_TRUE(client_->touch_sensor(sensor, 0.5 * robot_->sensors()[sensor].full_scale, 1.5));
  ASSERT_TRUE(client_->step(400));
  auto live = interpretations_->wait(
      [&](const tmsg::Interpretation_& i) { return !i.is_final() && i.episode_id() > before_live; },
      std::chrono::seconds(10));
  ASSERT_TRUE(live) << "no live interpretation while the finger presses";
  ASSERT_TRUE(wait_state([&](const json& s) {
    return s["latest_episode"].is_object() &&
           s["latest_episode"]["episode"] == live->episode_id() &&
           s["latest_episode"]["final"] == false;
  }));
  auto during = pedal_for(live->episode_id());
  EXPECT_EQ(during.status, 409) << during.text;
  EXPECT_TRUE(says(during, "is still live")) << during.text;
  EXPECT_TRUE(says(during, "would now teach " + e2)) << during.text;
  auto stale_during = pedal_for(second->episode_id());
  EXPECT_EQ(stale_during.status, 409) << "a newer touch has started: " << stale_during.text;
  ASSERT_TRUE(client_->step(1800));
  auto third = interpretations_->wait(
      [&](const tmsg::Interpretation_& i) {
        return i.is_final() && i.episode_id() == live->episode_id();
      },
      std::chrono::seconds(10));
  ASSERT_TRUE(third) << "the long touch did not end";
  last_episode_ = third->episode_id();
  ASSERT_TRUE(teach_episode_is(third->episode_id()));

  // The shown (latest, final) episode is taught: the TeachRequest names it.
  auto ok = pedal_for(third->episode_id());
  ASSERT_EQ(ok.status, 200) << ok.text;
  EXPECT_EQ(ok.body["mode"], "teach");
  EXPECT_EQ(ok.body["teach_episode"]["episode"], third->episode_id());
  auto stand = api_->post("/api/stand_up");
  EXPECT_EQ(stand.status, 409) << "no reset while teaching: " << stand.text;
  ASSERT_EQ(api_->post("/api/joints", {{"m01.neckP", 0.3}}).status, 200);
  ASSERT_TRUE(client_->step(300));
  ASSERT_EQ(api_->post("/api/pedal", {{"pressed", false}}).status, 200);
  auto request = teaches.wait([](const tmsg::TeachRequest_&) { return true; });
  ASSERT_TRUE(request) << "no TeachRequest after the release";
  auto ack = examples_->wait(
      [&](const tmsg::TeachingExample_& e) { return e.episode_id() == third->episode_id(); },
      std::chrono::seconds(10));
  ASSERT_TRUE(ack);
  EXPECT_NEAR(ack->shown_change()[neck], 0.3, 0.03) << "shown = slider posture - keyframe's";
  // Exactly one request went out, for the shown episode: the refusals sent nothing (a request
  // they had sent would have arrived before this one: one writer, reliable, in order).
  const auto sent = teaches.all();
  ASSERT_EQ(sent.size(), 1U);
  EXPECT_EQ(sent[0].episode_id(), third->episode_id());
}

// The user's examples are listed (GET /api/examples) and can be disabled (the same touch then
// gives no taught change, also after the interpreter restarts), enabled, and deleted (gone from
// the list and from the export); an edit nobody acknowledges is a 504.
TEST_F(TeachingLoop, TaughtExamplesAreListedAndCanBeDisabledEnabledAndDeleted) {
  const int sensor = head_top();
  const int neck = *robot_->motor_index("m01.neckP");
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  auto first = press(sensor);
  ASSERT_TRUE(first);
  teach_neck(first->episode_id(), 0.3);
  ASSERT_EQ(api_->post("/api/joints", {{"m01.neckP", 0.0}}).status, 200);  // the posture taught at
  ASSERT_TRUE(client_->step(300));

  // A press after `since` (wall clock; episode ids start again after the last taught one when
  // the interpreter restarts), its final interpretation; a change it applied is undone.
  auto press_now = [&]() -> std::optional<tmsg::Interpretation_> {
    const double since = tbt::dds::to_seconds(tbt::dds::stamp_now());
    const auto touches = state()["touches"].get<int>();
    if (!client_->touch_sensor(sensor, 0.5 * robot_->sensors()[sensor].full_scale, 0.3))
      return std::nullopt;
    if (!client_->step(800)) return std::nullopt;
    const auto f = final_stepping([&](const tmsg::Interpretation_& i) {
      return tbt::dds::to_seconds(i.header().stamp()) > since;
    });
    if (!f || !wait_state([&](const json& s) { return s["touches"] == touches + 1; })) return f;
    if (state()["can_undo"] == true && std::abs(f->change()[neck]) > 1e-9) {
      EXPECT_EQ(api_->post("/api/undo").status, 200);
      EXPECT_TRUE(client_->step(600));
    }
    return f;
  };
  auto listed = [&](std::size_t n) {
    json list;
    const bool ok = wait_state([&](const json&) {
      list = api_->get("/api/examples").body;
      return list.is_object() && list["examples"].size() == n;
    });
    return ok ? list : json();
  };
  // Back when the probe is matched with the new process's writer (a volatile interpretation
  // written before that never arrives) and the new process says its skin is ready.
  auto restart_interpreter = [&](bool hard) {
    const std::size_t writers = interpretations_->reader().matched_total();
    if (hard) {
      interpreter_->kill_hard();
    } else {
      EXPECT_EQ(interpreter_->stop(), 0);
    }
    start_interpreter();
    return api_->wait_state([](const json& s) { return s["health"]["interpreter"] == true; },
                            std::chrono::seconds(20)) &&
           interpretations_->wait_for_new_writer(writers) &&
           tbt::testing::step_until_interpreter_ready(*client_, *diagnostics_, interpreter_->pid());
  };
  auto edit = [&](std::uint64_t id, const std::string& action) {
    return api_->post("/api/examples/" + std::to_string(id) + "/" + action);
  };
  auto republished = [&](std::uint64_t id, std::uint8_t state) {
    return examples_
        ->wait([&](const tmsg::TeachingExample_& e) { return e.id() == id && e.state() == state; },
               std::chrono::seconds(10))
        .has_value();
  };

  const json list = listed(1);
  ASSERT_TRUE(list.is_object()) << api_->get("/api/examples").text;
  EXPECT_EQ(list["user"], "teacher");
  const json ex = list["examples"][0];
  const std::uint64_t id = ex["id"].get<std::uint64_t>();
  EXPECT_EQ(ex["episode"], first->episode_id());
  EXPECT_EQ(ex["state"], "active");
  EXPECT_EQ(ex["user"], "teacher");
  EXPECT_GT(ex["time"].get<double>(), 1.7e9);
  ASSERT_FALSE(ex["touch"].empty());
  EXPECT_EQ(ex["touch"][0]["name"], robot_->sensors()[sensor].name);
  ASSERT_FALSE(ex["change"].empty()) << ex.dump();
  EXPECT_EQ(ex["change"][0]["joint"], "m01.neckP") << "the largest change first";
  EXPECT_NEAR(ex["change"][0]["deg"].get<double>(), 0.3 * 180.0 / M_PI, 2.0);
  EXPECT_EQ(ex["keyframe"], 0);

  auto taught = press_now();
  ASSERT_TRUE(taught);
  EXPECT_GT(taught->change()[neck], 0.15) << "the taught touch moves the neck";

  // Disabled: acknowledged once durable, and the same touch gives no taught change.
  auto off = edit(id, "disable");
  ASSERT_EQ(off.status, 200) << off.text;
  EXPECT_EQ(off.body["state"], "disabled");
  EXPECT_TRUE(republished(id, tbt_msgs::msg::EXAMPLE_DISABLED));
  EXPECT_EQ(listed(1)["examples"][0]["state"], "disabled");
  auto disabled = press_now();
  ASSERT_TRUE(disabled);
  EXPECT_NEAR(disabled->change()[neck], 0.0, 1e-9) << "a disabled example is not used";
  EXPECT_TRUE(disabled->example_ids().empty());
  // Unknown ids and actions are 404 and send nothing.
  EXPECT_EQ(edit(id + 100, "disable").status, 404);
  EXPECT_EQ(edit(id, "forget").status, 404);
  EXPECT_EQ(api_->post("/api/examples/x/disable").status, 404);
  EXPECT_EQ(api_->post("/api/examples/99999999999999999999/disable").status, 404);

  // The interpreter restarted on the same database: still disabled.
  ASSERT_TRUE(restart_interpreter(false));
  EXPECT_TRUE(republished(id, tbt_msgs::msg::EXAMPLE_DISABLED)) << "republished with its state";
  auto still = press_now();
  ASSERT_TRUE(still);
  EXPECT_NEAR(still->change()[neck], 0.0, 1e-9) << "still disabled after a restart";

  // Enabled again: the taught change comes back.
  auto on = edit(id, "enable");
  ASSERT_EQ(on.status, 200) << on.text;
  EXPECT_EQ(on.body["state"], "active");
  auto again = press_now();
  ASSERT_TRUE(again);
  EXPECT_GT(again->change()[neck], 0.15);

  // Nobody to acknowledge: 504, and the editor's list is unchanged.
  interpreter_->kill_hard();
  auto lost = edit(id, "disable");
  EXPECT_EQ(lost.status, 504) << lost.text;
  EXPECT_EQ(listed(1)["examples"][0]["state"], "active");
  ASSERT_TRUE(restart_interpreter(true));

  // Deleted: gone from the list, from the kernel and from the export, for good.
  auto gone = edit(id, "delete");
  ASSERT_EQ(gone.status, 200) << gone.text;
  EXPECT_EQ(gone.body["state"], "deleted");
  EXPECT_TRUE(republished(id, tbt_msgs::msg::EXAMPLE_DELETED));
  const json after = listed(0);
  ASSERT_TRUE(after.is_object());
  EXPECT_EQ(after["deleted"], 1);
  EXPECT_EQ(edit(id, "enable").status, 404) << "a deleted example does not come back";
  EXPECT_EQ(edit(id, "delete").status, 200) << "deleting twice is deleting";
  auto forgotten = press_now();
  ASSERT_TRUE(forgotten);
  EXPECT_NEAR(forgotten->change()[neck], 0.0, 1e-9);
  const auto file = data_ / "export.jsonl";
  Process exporter(TBT_INTERPRETER_EXE,
                   {"--data-dir", data_.string(), "--user", "teacher", "--export", file.string()},
                   tbt::testing::log_path("teach_export_TaughtExamples"));
  int status = -1;
  ASSERT_TRUE(exporter.wait_exit(std::chrono::seconds(30), &status));
  ASSERT_EQ(status, 0);
  std::ifstream in(file);
  std::string header, line;
  ASSERT_TRUE(std::getline(in, header));
  EXPECT_EQ(json::parse(header)["count"], 0) << header;
  EXPECT_FALSE(std::getline(in, line)) << "the deleted example is not exported: " << line;
}

// An inferred response the teacher lets stand is kept: a pair of patches taught together, one of
// them pressed alone answers by its share of the pair (a split guess), and the next touch tells
// the interpreter that the guess stood; it is then an example of its own, listed as accepted,
// not counted as taught. One taken back by undo is not kept. (The shoulders' tops: a lone push
// on the side of an upper arm rocks the robot, and the soles then join the touch.)
TEST_F(TeachingLoop, AnInferredResponseLeftStandingBecomesAnExample) {
  const int left = *robot_->sensor_index("s52.lShoulder");
  const int right = *robot_->sensor_index("s53.rShoulder");
  const int l_shoulder = *robot_->motor_index("m16.lShP");
  const int r_shoulder = *robot_->motor_index("m19.rShP");
  // The robot at the posture at the playhead before the next press (a press while it still
  // moves ends without a meaning): stepped on until both shoulders are there, at most 2 s.
  const auto settled = [&] {
    for (int i = 0; i < 20; ++i) {
      const json posture = state()["posture"];
      if (std::abs(joint(l_shoulder) - posture[l_shoulder].get<double>()) < 0.01 &&
          std::abs(joint(r_shoulder) - posture[r_shoulder].get<double>()) < 0.01)
        return true;
      if (!client_->step(100)) return false;
    }
    return false;
  };
  // The sensors pressed together and the final interpretation, if it has a meaning.
  const auto press_together =
      [&](std::vector<int> sensors) -> std::optional<tmsg::Interpretation_> {
    const std::uint64_t last = last_episode_;
    for (int s : sensors) {
      if (!client_->touch_sensor(s, 0.5 * robot_->sensors()[s].full_scale, 0.3))
        return std::nullopt;
    }
    if (!client_->step(800)) return std::nullopt;
    const auto f =
        final_stepping([&](const tmsg::Interpretation_& i) { return i.episode_id() > last; });
    if (f) last_episode_ = f->episode_id();
    if (f && !f->end_reason().empty()) {
      ADD_FAILURE() << "the press ended without a meaning: " << f->end_reason();
      return std::nullopt;
    }
    return f;
  };
  // The role of the heaviest example answering (-1: none answered).
  const auto first_role = [](const tmsg::Interpretation_& i) {
    return i.example_roles().empty() ? -1 : static_cast<int>(i.example_roles()[0]);
  };
  const int split = tbt_msgs::msg::EXAMPLE_ROLE_SPLIT;
  const int taught = tbt_msgs::msg::EXAMPLE_ROLE_TAUGHT;
  const auto touches = [&](int n) {
    return wait_state([n](const json& s) { return s["touches"] == n; });
  };
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);

  // Both at once (two virtual fingers), taught: both shoulders back.
  auto pair = press_together({left, right});
  ASSERT_TRUE(pair);
  ASSERT_GT(pair->touch()[left], 0.0f);
  ASSERT_GT(pair->touch()[right], 0.0f);
  ASSERT_TRUE(touches(1));
  ASSERT_TRUE(pedal(true));
  ASSERT_TRUE(wait_state([](const json& s) { return s["mode"] == "teach"; }));
  ASSERT_EQ(api_->post("/api/joints", {{"m16.lShP", -0.2}, {"m19.rShP", -0.2}}).status, 200);
  ASSERT_TRUE(client_->step(300));
  ASSERT_TRUE(pedal(false));
  ASSERT_TRUE(examples_->wait(
      [&](const tmsg::TeachingExample_& e) { return e.episode_id() == pair->episode_id(); },
      std::chrono::seconds(10)));
  ASSERT_TRUE(wait_state([](const json& s) { return s["taught"] == 1; }));
  ASSERT_EQ(api_->post("/api/joints", {{"m16.lShP", 0.0}, {"m19.rShP", 0.0}}).status, 200);
  ASSERT_TRUE(settled());

  // The left alone: its share of the pair, applied; undone, so not kept.
  auto undone = press_together({left});
  ASSERT_TRUE(undone);
  EXPECT_EQ(first_role(*undone), split);
  EXPECT_LT(undone->change()[l_shoulder], -0.05);
  ASSERT_TRUE(touches(2));
  ASSERT_EQ(api_->post("/api/undo").status, 200);
  ASSERT_TRUE(settled());
  // Again, left standing; the next touch (the right alone) tells the interpreter.
  auto kept = press_together({left});
  ASSERT_TRUE(kept);
  EXPECT_EQ(first_role(*kept), split);
  ASSERT_TRUE(touches(3));
  ASSERT_TRUE(settled());
  ASSERT_TRUE(press_together({right}));
  auto example = examples_->wait(
      [&](const tmsg::TeachingExample_& e) { return e.episode_id() == kept->episode_id(); },
      std::chrono::seconds(10));
  ASSERT_TRUE(example) << "the guess that stood was not kept";
  EXPECT_EQ(example->shown_change(), kept->change()) << "kept as it answered";
  EXPECT_EQ(example->keyframe(), 0) << "in the keyframe it was applied in";
  EXPECT_FALSE(examples_->wait(
      [&](const tmsg::TeachingExample_& e) { return e.episode_id() == undone->episode_id(); },
      std::chrono::milliseconds(0)))
      << "the guess that was undone was kept";
  json list;
  ASSERT_TRUE(wait_state([&](const json&) {
    list = api_->get("/api/examples").body;
    return list.is_object() && list["examples"].size() == 2;
  })) << list.dump();
  for (const json& e : list["examples"]) {
    EXPECT_EQ(e["accepted"], e["episode"] == kept->episode_id()) << e.dump();
  }
  EXPECT_EQ(api_->get("/api/counters").body["taught"], 1) << "accepted is not taught";
  // The left alone now answers as taught.
  ASSERT_TRUE(touches(4));
  ASSERT_TRUE(settled());
  auto again = press_together({left});
  ASSERT_TRUE(again);
  EXPECT_EQ(first_role(*again), taught) << api_->get("/api/examples").text;
}

}  // namespace
