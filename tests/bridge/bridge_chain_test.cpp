// The chain sim-as-board -> tbt-bridge -> tbt-interpreter / tbt-editor, as processes: neither
// can tell the bridge from the simulator on the bus. An untaught press is interpreted as no
// change, a taught one then as the taught change; the editor's soft start (one slow command,
// seconds long) reaches its first frame through the bridge's hold timeout, and a motion plays.
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "bridge_fixture.hpp"
#include "tbt/testing/editor_client.hpp"

namespace {

using namespace tbt::testing::bridge;
using tbt::testing::Process;
using InterpretationProbe =
    tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kInterpretation)>>;
using ExamplesProbe =
    tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kExamples)>>;

class BridgeChain : public SimBoardBridge {
 protected:
  void SetUp() override {
    start();
    if (HasFatalFailure()) return;
    data_dir_ = std::filesystem::path(tbt::testing::log_path("bridge_chain_" + name_ + "_data"))
                    .replace_extension();
    std::filesystem::remove_all(data_dir_);
    std::filesystem::create_directories(data_dir_);
    interpreter_ = std::make_unique<Process>(
        TBT_INTERPRETER_EXE,
        std::vector<std::string>{"--data-dir", data_dir_.string(), "--user", "tester", "--verbose"},
        tbt::testing::log_path("bridge_chain_interpreter_" + name_));
    interpretations_ =
        std::make_unique<InterpretationProbe>(client_->participant(), tbt::topics::kInterpretation);
    examples_ = std::make_unique<ExamplesProbe>(client_->participant(), tbt::topics::kExamples);
    auto w = client_->participant().make_writer(tbt::topics::kTeach);
    ASSERT_TRUE(w) << w.error().message;
    teach_ = std::move(*w);
    ASSERT_TRUE(teach_->wait_for_matched(1, scaled(std::chrono::seconds(20))))
        << "tbt-interpreter was not discovered";
    ASSERT_TRUE(interpretations_->reader().wait_for_matched(1, scaled(std::chrono::seconds(20))));
    ASSERT_TRUE(tbt::testing::step_until_interpreter_ready(*client_, *diagnostics_))
        << "the interpreter never reported its skin baseline ready (through the bridge)";
  }
  void TearDown() override {
    teach_.reset();
    interpretations_.reset();
    examples_.reset();
    if (interpreter_) {
      EXPECT_EQ(interpreter_->stop(), 0) << "tbt-interpreter did not stop cleanly";
    }
    SimBoardBridge::TearDown();
  }

  std::optional<tmsg::Interpretation_> press(int sensor, double fraction) {
    const std::uint64_t last = last_episode_;
    if (!client_->touch_sensor(sensor, fraction * robot_->sensors()[sensor].full_scale, 0.3))
      return std::nullopt;
    if (!step(800)) return std::nullopt;  // 0.3 s press + 0.25 s hold + margin
    auto final = interpretations_->wait(
        [&](const tmsg::Interpretation_& i) { return i.is_final() && i.episode_id() > last; },
        scaled(std::chrono::seconds(10)));
    if (final) last_episode_ = final->episode_id();
    return final;
  }

  std::filesystem::path data_dir_;
  std::uint64_t last_episode_ = 0;
  std::unique_ptr<Process> interpreter_;
  std::unique_ptr<InterpretationProbe> interpretations_;
  std::unique_ptr<ExamplesProbe> examples_;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kTeach)>>> teach_;
};

TEST_F(BridgeChain, AnUntaughtPressMeansNoChangeAndATaughtOneMeansWhatWasTaught) {
  const int sensor = tbt::testing::head_top_sensor(*robot_);
  ASSERT_GE(sensor, 0);
  auto first = press(sensor, 0.5);
  ASSERT_TRUE(first) << "no final interpretation of a press made through the bridge";
  ASSERT_EQ(first->touch().size(), robot_->sensor_count());
  EXPECT_GT(first->touch()[sensor], 0.3f) << "the episode's intensity did not see the press";
  ASSERT_EQ(first->change().size(), robot_->motor_count());
  for (double c : first->change()) EXPECT_EQ(c, 0.0) << "nothing taught yet, yet something moves";
  EXPECT_TRUE(first->example_ids().empty());

  const int neck_pitch = motor("m01.neckP");
  std::vector<double> shown(robot_->motor_count(), 0.0);
  shown[neck_pitch] = 0.3;
  tmsg::TeachRequest_ r;
  r.header().stamp(tbt::dds::stamp_now());
  r.episode_id(first->episode_id());
  r.shown_change(shown);
  r.user("tester");
  r.keyframe(-1);
  ASSERT_TRUE(teach_->write(r));
  ASSERT_TRUE(examples_->wait(
      [&](const tmsg::TeachingExample_& e) { return e.episode_id() == first->episode_id(); },
      scaled(std::chrono::seconds(10))))
      << "the example was not acknowledged";
  auto second = press(sensor, 0.5);
  ASSERT_TRUE(second);
  EXPECT_NEAR(second->change()[neck_pitch], 0.3, 0.06)
      << "the same press should now mean the taught change";
}

// The editor through the bridge, all in real time (the editor plays on the wall clock).
class BridgeEditorChain : public SimBoardBridge {
 protected:
  BridgeEditorChain() { lockstep_ = false; }
  void SetUp() override {
    start();
    if (HasFatalFailure()) return;
    port_ = bridge_port_ + 10;  // TCP, next to this test's UDP pair
    data_ = std::filesystem::path(tbt::testing::log_path("bridge_editor_" + name_ + "_data"))
                .replace_extension();
    std::filesystem::remove_all(data_);
    std::filesystem::create_directories(data_);
    editor_ = std::make_unique<Process>(
        TBT_EDITOR_EXE,
        std::vector<std::string>{"--http-port", std::to_string(port_), "--data-dir", data_.string(),
                                 "--soft-speed", "0.5"},
        tbt::testing::log_path("bridge_editor_" + name_));
    api_ = std::make_unique<tbt::testing::EditorClient>(port_);
    ASSERT_TRUE(api_->wait_up()) << "the editor's API did not come up on port " << port_;
    ASSERT_TRUE(api_->wait_state([](const nlohmann::json& s) {
      return s["health"]["robot"] == true && s["health"]["robot_source"] == "tbt-bridge";
    })) << "the editor does not see the robot through the bridge";
  }
  void TearDown() override {
    api_.reset();
    if (editor_) {
      EXPECT_EQ(editor_->stop(), 0) << "tbt-editor did not stop cleanly";
    }
    SimBoardBridge::TearDown();
  }

  int port_ = 0;
  std::filesystem::path data_;
  std::unique_ptr<Process> editor_;
  std::unique_ptr<tbt::testing::EditorClient> api_;
};

nlohmann::json neck_motion(const std::vector<std::pair<double, double>>& frames) {
  nlohmann::json k = nlohmann::json::array();
  for (auto [t, v] : frames) k.push_back({{"time", t}, {"position", {v}}});
  return {{"format", "tbt-motion"},    {"version", 1},
          {"name", "bridge"},          {"joints", {"m00.neckY"}},
          {"interpolation", "linear"}, {"keyframes", k}};
}

TEST_F(BridgeEditorChain, TheSoftStartAndAPlayedMotionGoThroughTheBridge) {
  // The first frame 0.8 rad away at the soft speed 0.5 rad/s: 1.6 s for one command, three times
  // the bridge's hold timeout.
  ASSERT_EQ(
      api_->put("/api/motion", neck_motion({{0.0, 0.8}, {1.0, 0.8}, {2.0, 0.2}}).dump()).status,
      200);
  const int neck = motor("m00.neckY");
  ASSERT_EQ(api_->post("/api/play").status, 200);
  const auto run = client_->follow_joint(neck, 0.78, std::chrono::seconds(15));
  ASSERT_TRUE(run.states);
  const double last = run.last, peak = run.peak_speed;
  EXPECT_GT(last, 0.78) << "the soft start must reach its first frame through the bridge";
  EXPECT_LT(peak, 0.5 * 1.3) << "at the soft speed";
  // Then the motion plays to its end, and the robot follows to the last keyframe.
  EXPECT_TRUE(api_->wait_state(
      [](const nlohmann::json& s) { return s["mode"] == "pause" && s["playhead"] == 2.0; },
      std::chrono::seconds(15)));
  EXPECT_TRUE(client_->joint_probe().wait(
      [&](const auto& j) { return std::abs(j.position()[neck] - 0.2) < 0.03; },
      std::chrono::seconds(10)))
      << "the played motion did not reach its last keyframe";
  // Paused: the commands stopped, and the bridge holds what it measures.
  EXPECT_TRUE(bridge_says("safety", "holding"));
}

}  // namespace
