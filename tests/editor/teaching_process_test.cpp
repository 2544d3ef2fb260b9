// The teaching loop end to end on the simulator, as processes: tbt-sim (lock-step),
// tbt-interpreter and tbt-editor; the test plays the teacher through the virtual finger, the pedal
// topic and the editor's API.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "tbt/dds/time.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/interpreter_helpers.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"

// Last: it pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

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
    data_ = std::filesystem::path(tbt::testing::log_path("teach_" + name + "_data")).replace_extension();
    std::filesystem::remove_all(data_);
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{"--lockstep"},
                                     tbt::testing::log_path("teach_sim_" + name));
    interpreter_ = std::make_unique<Process>(
        TBT_INTERPRETER_EXE, // This test is about the editor-interpreter loop; the simulated robot sways after a posture
        // change (weight moving between sole sensors by up to ~0.3 FS), which the default
        // --support-margin 0.2 does not absorb: see the README's known limits.
        std::vector<std::string>{"--data-dir", data_.string(), "--user", "teacher", "--verbose",
                                 "--support-margin", "0.6"},
        tbt::testing::log_path("teach_interpreter_" + name));
    editor_ = std::make_unique<Process>(TBT_EDITOR_EXE, std::vector<std::string>{"--http-port", std::to_string(port_)},
                                        tbt::testing::log_path("teach_editor_" + name));
    client_ = std::make_unique<tbt::testing::SimClient>();
    interpretations_ = std::make_unique<tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kInterpretation)>>>(
        client_->participant(), tbt::topics::kInterpretation);
    examples_ = std::make_unique<tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kExamples)>>>(
        client_->participant(), tbt::topics::kExamples);
    diagnostics_ = std::make_unique<tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kDiagnostics)>>>(
        client_->participant(), tbt::topics::kDiagnostics);
    auto pw = client_->participant().make_writer(tbt::topics::kPedal);
    ASSERT_TRUE(pw);
    pedal_ = std::move(*pw);
    ASSERT_TRUE(client_->wait_ready());
    ASSERT_TRUE(pedal_->wait_for_matched(1, std::chrono::seconds(20))) << "the editor did not subscribe the pedal";
    ASSERT_TRUE(interpretations_->reader().wait_for_matched(1, std::chrono::seconds(20)));
    http_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
    bool up = false;
    for (int i = 0; i < 100 && !up; ++i) {
      auto r = http_->Get("/api/state");
      up = r && r->status == 200;
      if (!up) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_TRUE(up);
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
      if (*p) EXPECT_EQ((*p)->stop(), 0);
    }
  }

  int head_top() const { return tbt::testing::head_top_sensor(*robot_); }
  std::optional<tmsg::Interpretation_> press(int sensor) {
    const std::uint64_t last = last_episode_;
    if (!client_->touch_sensor(sensor, 0.5 * robot_->sensors()[sensor].full_scale, 0.3)) return std::nullopt;
    if (!client_->step(800)) return std::nullopt;
    auto f = interpretations_->wait([&](const tmsg::Interpretation_& i) { return i.is_final() && i.episode_id() > last; },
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
  json state() {
    auto r = http_->Get("/api/state");
    return r && r->status == 200 ? json::parse(r->body) : json();
  }
  // Waits (bounded) until the editor's state satisfies `pred`.
  bool wait_state(const std::function<bool(const json&)>& pred) {
    for (int i = 0; i < 200; ++i) {
      if (pred(state())) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return false;
  }

  std::unique_ptr<tbt::robot::Description> robot_;
  int port_ = 0;
  std::uint64_t last_episode_ = 0;
  std::filesystem::path data_;
  std::unique_ptr<Process> sim_, interpreter_, editor_;
  std::unique_ptr<tbt::testing::SimClient> client_;
  std::unique_ptr<tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kInterpretation)>>> interpretations_;
  std::unique_ptr<tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kExamples)>>> examples_;
  std::unique_ptr<tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kDiagnostics)>>> diagnostics_;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kPedal)>>> pedal_;
  std::unique_ptr<httplib::Client> http_;
};

TEST_F(TeachingLoop, UntaughtTouchMovesNothingTeachThenTheSameTouchMovesAsTaught) {
  const int sensor = head_top();
  const int neck = *robot_->motor_index("m01.neckP");
  // Before anything is taught, a press moves nothing and adds no keyframe.
  auto first = press(sensor);
  ASSERT_TRUE(first);
  ASSERT_TRUE(wait_state([](const json& s) { return s["touches"] == 1; }));
  EXPECT_EQ(state()["keyframes"], 0);
  const double before = client_->joints().position()[neck];

  // Pedal: the sliders take over; show "look down" and release.
  ASSERT_TRUE(pedal(true));
  ASSERT_TRUE(wait_state([](const json& s) { return s["mode"] == "teach"; }));
  auto slide = http_->Post("/api/joints", json{{"m01.neckP", 0.3}}.dump(), "application/json");
  ASSERT_TRUE(slide);
  ASSERT_EQ(slide->status, 200) << slide->body;
  ASSERT_TRUE(client_->step(300));
  EXPECT_NEAR(client_->joints().position()[neck], 0.3, 0.03) << "the slider moves the robot";
  ASSERT_TRUE(pedal(false));
  auto ack = examples_->wait([](const tmsg::TeachingExample_&) { return true; }, std::chrono::seconds(10));
  ASSERT_TRUE(ack) << "the interpreter did not acknowledge the taught example";
  EXPECT_NEAR(ack->shown_change()[neck], 0.3 - before, 0.03) << "shown = slider posture - posture before";
  EXPECT_EQ(ack->episode_id(), first->episode_id());

  // Back to where it was, the same press now means "look down" and the robot goes there.
  ASSERT_EQ(http_->Post("/api/joints", json{{"m01.neckP", 0.0}}.dump(), "application/json")->status, 200);
  ASSERT_TRUE(client_->step(300));
  ASSERT_NEAR(client_->joints().position()[neck], 0.0, 0.03);
  auto second = press(sensor);
  ASSERT_TRUE(second);
  EXPECT_NEAR(second->change()[neck], 0.3, 0.06);
  ASSERT_TRUE(wait_state([](const json& s) { return s["touches"] == 2; }));
  ASSERT_TRUE(client_->step(300));
  EXPECT_NEAR(client_->joints().position()[neck], 0.3, 0.07) << "the interpretation is applied at the paused instant";
  EXPECT_EQ(state()["keyframes"], 1);
}

}  // namespace
