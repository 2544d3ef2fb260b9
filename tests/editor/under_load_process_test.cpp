// The safety bounds a user relies on, with every core of the machine busy (stress-ng): the soft
// start and the teaching loop move the robot no faster than the soft speed, because the command
// itself carries the bound (nothing relies on the editor's timing). The stack runs as the main job
// runs it: tbt-sim in real time, tbt-interpreter and tbt-editor at their defaults.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "tbt/dds/topics.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/editor_client.hpp"
#include "tbt/testing/interpreter_helpers.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"

namespace {

using json = nlohmann::json;
using tbt::testing::Process;

constexpr double kSoftSpeed = 0.5;  // rad/s, given to the editor
// Measured from joint_states' own stamps over 20 ms windows: the servo's approach to a bound
// velocity overshoots it a little (the existing soft-start test's margin).
constexpr double kMargin = 1.3;

std::optional<std::string> find_program(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const auto p = std::filesystem::path(dir) / name;
    if (::access(p.c_str(), X_OK) == 0) return p.string();
  }
  return std::nullopt;
}

class UnderLoad : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto stress = find_program("stress-ng");
    if (!stress)
      GTEST_SKIP() << "SKIPPED: stress-ng is not installed (deploy/bootstrap.sh installs it)";
    auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
    ASSERT_TRUE(d);
    robot_ = std::make_unique<tbt::robot::Description>(std::move(*d));
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    port_ = 18700 + std::atoi(std::getenv("TBT_DOMAIN_ID") ? std::getenv("TBT_DOMAIN_ID") : "0");
    data_ = std::filesystem::path(tbt::testing::log_path("load_" + name_ + "_data"))
                .replace_extension();
    std::filesystem::remove_all(data_);
    // One CPU hog per core (0 = as many as there are), bounded in case this test dies.
    load_ = std::make_unique<Process>(
        *stress, std::vector<std::string>{"--cpu", "0", "--timeout", "300s", "--quiet"},
        tbt::testing::log_path("load_stress_" + name_));
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{},
                                     tbt::testing::log_path("load_sim_" + name_));
    interpreter_ = std::make_unique<Process>(TBT_INTERPRETER_EXE,
                                             std::vector<std::string>{"--data-dir", data_.string()},
                                             tbt::testing::log_path("load_interpreter_" + name_));
    editor_ = std::make_unique<Process>(
        TBT_EDITOR_EXE,
        std::vector<std::string>{"--http-port", std::to_string(port_), "--data-dir", data_.string(),
                                 "--soft-speed", std::to_string(kSoftSpeed)},
        tbt::testing::log_path("load_editor_" + name_));
    client_ = std::make_unique<tbt::testing::SimClient>();
    api_ = std::make_unique<tbt::testing::EditorClient>(port_);
    // Bounds for a loaded machine: what matters here is speed, not how soon things start.
    ASSERT_TRUE(client_->wait_ready(std::chrono::seconds(60))) << "tbt-sim was not discovered";
    ASSERT_TRUE(api_->wait_up()) << "the editor's API did not come up on port " << port_;
    ASSERT_TRUE(api_->wait_state(
        [](const json& s) {
          return s["health"]["robot"] == true && s["health"]["interpreter_ready"] == true;
        },
        std::chrono::seconds(90)))
        << "the editor does not see the robot and a ready interpreter";
  }
  void TearDown() override {
    client_.reset();
    for (auto* p : {&editor_, &interpreter_, &sim_}) {
      if (*p) {
        EXPECT_EQ((*p)->stop(), 0);
      }
    }
    load_.reset();  // stops stress-ng
  }
  json state() { return api_->state(); }
  bool wait_state(const std::function<bool(const json&)>& pred) {
    return api_->wait_state(pred, std::chrono::seconds(30));
  }
  double joint(int motor) { return client_->joints().position()[motor]; }

  std::unique_ptr<tbt::robot::Description> robot_;
  std::string name_;
  int port_ = 0;
  std::filesystem::path data_;
  std::unique_ptr<Process> load_, sim_, interpreter_, editor_;
  std::unique_ptr<tbt::testing::SimClient> client_;
  std::unique_ptr<tbt::testing::EditorClient> api_;
};

TEST_F(UnderLoad, TheSoftStartKeepsItsSpeedBoundWithEveryCoreBusy) {
  const int neck = *robot_->motor_index("m00.neckY");
  // The first frame is 0.8 rad away; the servo could turn at 6 rad/s.
  json k =
      json::array({{{"time", 0.0}, {"position", {0.8}}}, {{"time", 0.5}, {"position", {0.8}}}});
  const json motion = {
      {"format", "tbt-motion"},    {"version", 1},  {"name", "far"}, {"joints", {"m00.neckY"}},
      {"interpolation", "linear"}, {"keyframes", k}};
  ASSERT_EQ(api_->put("/api/motion", motion.dump()).status, 200);
  ASSERT_TRUE(client_->joint_probe().wait(
      [&](const auto& j) { return std::abs(j.position()[neck]) < 0.02; }));
  ASSERT_EQ(api_->post("/api/play").status, 200);
  const auto run = client_->follow_joint(neck, 0.78, std::chrono::seconds(30));
  ASSERT_TRUE(run.states) << "joint_states stopped under load";
  EXPECT_GT(run.last, 0.78) << "the robot reaches the first frame";
  EXPECT_LT(run.peak_speed, kSoftSpeed * kMargin) << "at the soft speed, not the servo's";
  EXPECT_TRUE(wait_state([](const json& s) { return s["mode"] == "pause"; }))
      << "then the motion plays to its end";
}

TEST_F(UnderLoad, TheTeachingLoopKeepsItsSpeedBoundWithEveryCoreBusy) {
  const int sensor = tbt::testing::head_top_sensor(*robot_);
  const int neck = *robot_->motor_index("m01.neckP");
  const double force = 0.5 * robot_->sensors()[sensor].full_scale;
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 2.0}}).status, 200);
  // An untaught touch, shown through the pedal as the page does it: the slider's move is at the
  // soft speed.
  ASSERT_TRUE(client_->touch_sensor(sensor, force, 0.3));
  ASSERT_TRUE(wait_state([](const json& s) { return s["touches"] == 1; }))
      << "the first touch was not interpreted";
  const json shown = state()["teach_episode"];
  ASSERT_TRUE(shown.is_object()) << "no episode to teach";
  const double before = joint(neck);
  ASSERT_EQ(api_->post("/api/pedal", {{"pressed", true}, {"episode", shown["episode"]}}).status,
            200);
  ASSERT_TRUE(wait_state([](const json& s) { return s["mode"] == "teach"; }));
  ASSERT_EQ(api_->post("/api/joints", {{"m01.neckP", before + 0.4}}).status, 200);
  const auto shown_run = client_->follow_joint(neck, before + 0.38, std::chrono::seconds(30));
  ASSERT_TRUE(shown_run.states);
  EXPECT_GT(shown_run.last, before + 0.38) << "the slider moves the robot";
  EXPECT_LT(shown_run.peak_speed, kSoftSpeed * kMargin) << "the shown change, faster than soft";
  ASSERT_EQ(api_->post("/api/pedal", {{"pressed", false}}).status, 200);
  ASSERT_TRUE(wait_state([](const json& s) { return s["taught"] == 1; }))
      << "the interpreter did not acknowledge the example";
  // At the other keyframe (the neck as it was), the same touch: the taught change is applied at
  // the soft speed.
  ASSERT_TRUE(wait_state([](const json& s) { return s["mode"] == "pause"; }));
  ASSERT_EQ(api_->post("/api/seek", {{"time", 2.0}}).status, 200);
  ASSERT_TRUE(client_->joint_probe().wait(
      [&](const auto& j) { return std::abs(j.position()[neck] - before) < 0.03; },
      std::chrono::seconds(30)))
      << "the robot did not go to the keyframe at 2 s";
  ASSERT_TRUE(client_->touch_sensor(sensor, force, 0.3));
  ASSERT_TRUE(wait_state([](const json& s) { return s["touches"] == 2; }))
      << "the taught touch was not interpreted";
  const auto applied = client_->follow_joint(neck, before + 0.2, std::chrono::seconds(30));
  ASSERT_TRUE(applied.states);
  EXPECT_GT(applied.last, before + 0.2) << "the taught touch moves the neck as taught";
  EXPECT_LT(applied.peak_speed, kSoftSpeed * kMargin) << "the applied change, faster than soft";
}

}  // namespace
