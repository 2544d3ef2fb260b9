// tbt-editor with tbt-sim, as processes, driven through the editor's control API exactly as the
// page or a script drives it.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"

// Last: it pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace {

using json = nlohmann::json;
using tbt::testing::Process;

class EditorProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    // A port of this test's own, derived from its DDS domain (unique per test executable).
    port_ = 18000 + std::atoi(std::getenv("TBT_DOMAIN_ID") ? std::getenv("TBT_DOMAIN_ID") : "0");
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{},
                                     tbt::testing::log_path("editor_sim_" + name_));
    editor_ = std::make_unique<Process>(TBT_EDITOR_EXE,
                                        std::vector<std::string>{"--http-port", std::to_string(port_)},
                                        tbt::testing::log_path("editor_" + name_));
    client_ = std::make_unique<tbt::testing::SimClient>();
    ASSERT_TRUE(client_->wait_ready()) << "tbt-sim was not discovered";
    http_ = std::make_unique<httplib::Client>("127.0.0.1", port_);
    http_->set_connection_timeout(2);
    // The API is up when /api/state answers (bounded retries while the process starts).
    bool up = false;
    for (int i = 0; i < 100 && !up; ++i) {
      auto r = http_->Get("/api/state");
      up = r && r->status == 200;
      if (!up) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_TRUE(up) << "the editor's API did not come up on port " << port_;
  }
  void TearDown() override {
    client_.reset();
    if (editor_) EXPECT_EQ(editor_->stop(), 0);
    if (sim_) EXPECT_EQ(sim_->stop(), 0);
  }
  json state() {
    auto r = http_->Get("/api/state");
    return r && r->status == 200 ? json::parse(r->body) : json();
  }

  std::string name_;
  int port_ = 0;
  std::unique_ptr<Process> sim_, editor_;
  std::unique_ptr<tbt::testing::SimClient> client_;
  std::unique_ptr<httplib::Client> http_;
};

TEST_F(EditorProcess, PlayedMotionIsFollowedByTheSimulatedJoints) {
  // The neck turns to 0.6 rad over a second, holds a second.
  const json motion = {{"format", "tbt-motion"}, {"version", 1}, {"name", "look"}, {"joints", {"m00.neckY"}},
                       {"interpolation", "linear"},
                       {"keyframes", {{{"time", 0.0}, {"position", {0.0}}},
                                      {{"time", 1.0}, {"position", {0.6}}},
                                      {{"time", 2.0}, {"position", {0.6}}}}}};
  auto put = http_->Put("/api/motion", motion.dump(), "application/json");
  ASSERT_TRUE(put);
  ASSERT_EQ(put->status, 200) << put->body;
  EXPECT_EQ(json::parse(put->body)["duration"], 2.0);
  auto play = http_->Post("/api/play", "", "application/json");
  ASSERT_TRUE(play);
  ASSERT_EQ(play->status, 200) << play->body;
  // Follow the joint: it passes through the ramp (not a jump) and ends at the last keyframe.
  bool saw_ramp = false;
  double last = 0.0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    auto j = client_->joint_probe().wait_any(std::chrono::seconds(1));
    ASSERT_TRUE(j);
    last = j->position()[0];
    if (last > 0.2 && last < 0.4) saw_ramp = true;
    if (state()["mode"] == "pause" && last > 0.55) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(saw_ramp) << "the joint should follow the interpolated ramp";
  EXPECT_NEAR(last, 0.6, 0.03);
  auto s = state();
  EXPECT_EQ(s["mode"], "pause") << "playback stops at the end of a motion that does not loop";
  EXPECT_DOUBLE_EQ(s["playhead"].get<double>(), 2.0);
}

TEST_F(EditorProcess, InvalidRequestsGetA4xxWithAReasonAndChangeNothing) {
  auto bad_json = http_->Put("/api/motion", "{not json", "application/json");
  ASSERT_TRUE(bad_json);
  EXPECT_EQ(bad_json->status, 400);
  EXPECT_TRUE(json::parse(bad_json->body).contains("error"));
  const json foreign = {{"format", "tbt-motion"}, {"version", 1}, {"name", "x"}, {"joints", {"m99.tail"}},
                        {"interpolation", "linear"}, {"keyframes", {{{"time", 0.0}, {"position", {0.1}}}}}};
  auto unknown_joint = http_->Put("/api/motion", foreign.dump(), "application/json");
  ASSERT_TRUE(unknown_joint);
  EXPECT_EQ(unknown_joint->status, 422);
  EXPECT_NE(unknown_joint->body.find("m99.tail"), std::string::npos) << unknown_joint->body;
  auto no_time = http_->Post("/api/seek", "{}", "application/json");
  ASSERT_TRUE(no_time);
  EXPECT_EQ(no_time->status, 400);
  auto nothing_to_play = http_->Post("/api/play", "", "application/json");
  ASSERT_TRUE(nothing_to_play);
  EXPECT_EQ(nothing_to_play->status, 409);
  EXPECT_EQ(state()["motion"], "untitled") << "a refused motion must not replace the current one";
}

TEST_F(EditorProcess, KeyframeEditsUndoAndRedo) {
  auto nothing = http_->Post("/api/undo", "", "application/json");
  ASSERT_TRUE(nothing);
  EXPECT_EQ(nothing->status, 409) << "nothing to undo yet";
  std::vector<double> zero(22, 0.0);
  auto add = http_->Post("/api/keyframes", json{{"time", 0.5}, {"position", zero}}.dump(), "application/json");
  ASSERT_TRUE(add);
  ASSERT_EQ(add->status, 200) << add->body;
  EXPECT_EQ(state()["keyframes"], 1);
  ASSERT_EQ(http_->Post("/api/undo", "", "application/json")->status, 200);
  EXPECT_EQ(state()["keyframes"], 0);
  ASSERT_EQ(http_->Post("/api/redo", "", "application/json")->status, 200);
  EXPECT_EQ(state()["keyframes"], 1);
  auto bad = http_->Post("/api/keyframes", json{{"time", 1.0}, {"position", {0.1}}}.dump(), "application/json");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 422) << "a keyframe with 1 of 22 joints";
  EXPECT_EQ(state()["keyframes"], 1);
}

}  // namespace
