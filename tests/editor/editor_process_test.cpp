// tbt-editor with tbt-sim, as processes, driven through the editor's control API exactly as the
// page or a script drives it.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "tbt/dds/time.hpp"
#include "tbt/dds/topics.hpp"
#include "tbt/motion/motion.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/testing/editor_client.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"
#include "tbt/testing/topic_probe.hpp"

namespace {

using json = nlohmann::json;
using tbt::testing::Process;

class EditorProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    // A port of this test's own, derived from its DDS domain (unique per test executable).
    port_ = 18000 + std::atoi(std::getenv("TBT_DOMAIN_ID") ? std::getenv("TBT_DOMAIN_ID") : "0");
    data_ = std::filesystem::path(tbt::testing::log_path("editor_" + name_ + "_data"))
                .replace_extension();
    std::filesystem::remove_all(data_);
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{},
                                     tbt::testing::log_path("editor_sim_" + name_));
    start_editor();
    client_ = std::make_unique<tbt::testing::SimClient>();
    ASSERT_TRUE(client_->wait_ready()) << "tbt-sim was not discovered";
    ASSERT_TRUE(api_->wait_up()) << "the editor's API did not come up on port " << port_;
    ASSERT_TRUE(api_->wait_state([](const json& s) { return s["health"]["robot"] == true; }))
        << "the editor does not see the simulated robot";
  }
  void TearDown() override {
    client_.reset();
    if (editor_) {
      EXPECT_EQ(editor_->stop(), 0);
    }
    if (sim_) {
      EXPECT_EQ(sim_->stop(), 0);
    }
  }
  void start_editor() {
    api_.reset();
    editor_ = std::make_unique<Process>(
        TBT_EDITOR_EXE,
        std::vector<std::string>{"--http-port", std::to_string(port_), "--data-dir", data_.string(),
                                 "--soft-speed", "0.5"},
        tbt::testing::log_path("editor_" + name_));
    api_ = std::make_unique<tbt::testing::EditorClient>(port_);
  }
  json state() { return api_->state(); }
  std::vector<json> keyframes() {
    return json::parse(api_->get("/api/motion").text)["keyframes"].get<std::vector<json>>();
  }

  std::string name_;
  int port_ = 0;
  std::filesystem::path data_;
  std::unique_ptr<Process> sim_, editor_;
  std::unique_ptr<tbt::testing::SimClient> client_;
  std::unique_ptr<tbt::testing::EditorClient> api_;
};

json one_joint_motion(const std::string& name,
                      const std::vector<std::pair<double, double>>& frames) {
  json k = json::array();
  for (auto [t, v] : frames) k.push_back({{"time", t}, {"position", {v}}});
  return {{"format", "tbt-motion"},    {"version", 1},  {"name", name}, {"joints", {"m00.neckY"}},
          {"interpolation", "linear"}, {"keyframes", k}};
}

TEST_F(EditorProcess, PlayedMotionIsFollowedByTheSimulatedJoints) {
  // The neck turns to 0.6 rad over a second, holds a second.
  auto put = api_->put("/api/motion",
                       one_joint_motion("look", {{0.0, 0.0}, {1.0, 0.6}, {2.0, 0.6}}).dump());
  ASSERT_EQ(put.status, 200) << put.text;
  EXPECT_EQ(put.body["duration"], 2.0);
  auto play = api_->post("/api/play");
  ASSERT_EQ(play.status, 200) << play.text;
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

// Playback is on the clock: each command is the motion at the instant it is sent, even across a
// stalled editor (stopped with SIGSTOP, as a busy machine or a swap storm would), and a stall is
// skipped, never caught up in a burst of commands.
TEST_F(EditorProcess, PlaybackStaysOnTheClockAcrossAStall) {
  constexpr double kRate = 0.3;  // rad/s: the neck turns 0.6 rad in 2 s
  auto put = api_->put("/api/motion", one_joint_motion("turn", {{0.0, 0.0}, {2.0, 0.6}}).dump());
  ASSERT_EQ(put.status, 200) << put.text;
  ASSERT_EQ(api_->post("/api/seek", {{"time", 0.0}}).status, 200);
  // At the first posture already (a soft start would begin later than the first command).
  ASSERT_TRUE(client_->joint_probe().wait(
      [](const auto& j) { return std::abs(j.position()[0]) < 0.01; }, std::chrono::seconds(10)));
  tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kJointCommand)>> commands(
      client_->participant(), tbt::topics::kJointCommand);
  commands.keep_all(true);
  ASSERT_EQ(api_->post("/api/play").status, 200);
  ASSERT_EQ(state()["mode"], "play");
  const auto stall = [&](std::chrono::milliseconds how_long) {
    ASSERT_EQ(::kill(editor_->pid(), SIGSTOP), 0);
    std::this_thread::sleep_for(how_long);  // the stall itself, not a wait for an event
    ASSERT_EQ(::kill(editor_->pid(), SIGCONT), 0);
  };
  ASSERT_TRUE(commands.wait_count(commands.count() + 15));
  stall(std::chrono::milliseconds(150));
  ASSERT_TRUE(commands.wait_count(commands.count() + 20));
  stall(std::chrono::milliseconds(600));
  ASSERT_TRUE(api_->wait_state([](const json& st) { return st["mode"] == "pause"; },
                               std::chrono::seconds(10)));
  std::vector<std::pair<double, double>> played;  // (stamp, neck position) while moving
  for (const auto& c : commands.all()) {
    if (c.name().size() != 1 || c.position().empty()) continue;
    const double p = c.position()[0];
    if (p > 0.005 && p < 0.595) played.emplace_back(tbt::dds::to_seconds(c.header().stamp()), p);
  }
  ASSERT_GT(played.size(), 40u);
  // Where each command says the motion began: one instant for all of them (within the tick's
  // jitter), where a motion slowed by the stalls would begin 0.75 s later after them.
  double earliest = 1e300, latest = -1e300;
  for (auto [t, p] : played) {
    earliest = std::min(earliest, t - p / kRate);
    latest = std::max(latest, t - p / kRate);
  }
  EXPECT_LT(latest - earliest, 0.3) << "the motion slowed down across the stalls";
  // No burst: however late a tick, consecutive commands are never closer than half a period
  // (50 Hz: 20 ms) save for the sender's own jitter; a catch-up would send them back to back.
  std::size_t back_to_back = 0;
  for (std::size_t i = 1; i < played.size(); ++i)
    back_to_back += played[i].first - played[i - 1].first < 0.005 ? 1 : 0;
  EXPECT_LE(back_to_back, 2u) << "the stalled ticks were sent in a burst";
  EXPECT_GT(state()["skipped_ticks"].get<std::uint64_t>(), 30u) << "the 0.75 s of stalls";
}

TEST_F(EditorProcess, SoftStartGoesToTheFirstFrameAtTheSoftSpeed) {
  // The first frame is 0.8 rad away; the servo could turn at 6 rad/s, the soft start at 0.5.
  ASSERT_EQ(
      api_->put("/api/motion", one_joint_motion("far", {{0.0, 0.8}, {0.5, 0.8}}).dump()).status,
      200);
  ASSERT_TRUE(
      client_->joint_probe().wait([](const auto& j) { return std::abs(j.position()[0]) < 0.02; }));
  ASSERT_EQ(api_->post("/api/play").status, 200);
  EXPECT_EQ(state()["mode"], "soft_start");
  // Joint speed from consecutive samples' own stamps (simulated time), 20 ms apart at least.
  const auto run = client_->follow_joint(0, 0.78, std::chrono::seconds(15));
  ASSERT_TRUE(run.states);
  const double last = run.last, peak = run.peak_speed;
  EXPECT_GT(last, 0.78) << "the robot reaches the first frame";
  EXPECT_LT(peak, 0.5 * 1.3) << "at the soft speed, not the servo's 6 rad/s";
  EXPECT_GT(peak, 0.5 * 0.5);
  EXPECT_TRUE(api_->wait_state([](const json& s) {
    return s["mode"] == "pause" && s["playhead"] == 0.5;
  })) << "then the motion plays to its end";
}

TEST_F(EditorProcess, InvalidRequestsGetA4xxWithAReasonAndChangeNothing) {
  auto bad_json = api_->put("/api/motion", "{not json");
  EXPECT_EQ(bad_json.status, 400);
  EXPECT_TRUE(bad_json.body.contains("error"));
  auto foreign = one_joint_motion("x", {{0.0, 0.1}});
  foreign["joints"] = {"m99.tail"};
  auto unknown_joint = api_->put("/api/motion", foreign.dump());
  EXPECT_EQ(unknown_joint.status, 422);
  EXPECT_NE(unknown_joint.text.find("m99.tail"), std::string::npos) << unknown_joint.text;
  auto newer = one_joint_motion("x", {{0.0, 0.1}});
  newer["version"] = 99;
  auto r = api_->put("/api/motion", newer.dump());
  EXPECT_EQ(r.status, 400);
  EXPECT_NE(r.text.find("version"), std::string::npos) << r.text;
  EXPECT_EQ(api_->post("/api/seek", json::object()).status, 400);
  EXPECT_EQ(api_->post("/api/seek", {{"time", "soon"}}).status, 400);
  EXPECT_EQ(api_->post("/api/play").status, 409) << "nothing to play";
  EXPECT_EQ(api_->post("/api/joints", {{"m00.neckY", 9.0}}).status, 422)
      << "outside the joint's limits";
  EXPECT_EQ(api_->post("/api/keyframes/delete", {{"index", 3}}).status, 422);
  EXPECT_EQ(api_->post("/api/keyframes/move", {{"index", -1}, {"time", 1.0}}).status, 400);
  EXPECT_EQ(api_->post("/api/touch", {{"sensor", 9999}, {"force", 1.0}}).status, 422);
  EXPECT_EQ(api_->post("/api/pedal", {{"pressed", "yes"}}).status, 400);
  auto nowhere = api_->get("/api/nowhere");
  EXPECT_EQ(nowhere.status, 404);
  EXPECT_TRUE(nowhere.body.contains("error"));
  auto s = state();
  EXPECT_EQ(s["motion"], "untitled") << "a refused motion must not replace the current one";
  EXPECT_EQ(s["keyframes"], 0);
}

TEST_F(EditorProcess, KeyframeEditsUndoAndRedo) {
  EXPECT_EQ(api_->post("/api/undo").status, 409) << "nothing to undo yet";
  std::vector<double> zero(22, 0.0);
  auto add = api_->post("/api/keyframes", {{"time", 0.5}, {"position", zero}});
  ASSERT_EQ(add.status, 200) << add.text;
  EXPECT_EQ(state()["keyframes"], 1);
  ASSERT_EQ(api_->post("/api/undo").status, 200);
  EXPECT_EQ(state()["keyframes"], 0);
  ASSERT_EQ(api_->post("/api/redo").status, 200);
  EXPECT_EQ(state()["keyframes"], 1);
  auto bad = api_->post("/api/keyframes", {{"time", 1.0}, {"position", {0.1}}});
  EXPECT_EQ(bad.status, 422) << "a keyframe with 1 of 22 joints";
  EXPECT_EQ(state()["keyframes"], 1);
}

TEST_F(EditorProcess, KeyframesMoveDeleteAndMirrorLeftRight) {
  // A keyframe at 0.5 s with the left shoulder raised (via the sliders at the playhead).
  ASSERT_EQ(api_->post("/api/seek", {{"time", 0.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.5}}).status, 200);
  ASSERT_EQ(api_->post("/api/seek", {{"time", 0.5}}).status, 200);
  ASSERT_EQ(api_->post("/api/joints", {{"m16.lShP", 0.7}, {"m17.lShR", 0.3}}).status, 200);
  const auto before = keyframes();
  ASSERT_EQ(before.size(), 2U);
  auto mirror = api_->post("/api/keyframes/mirror", {{"index", 1}});
  ASSERT_EQ(mirror.status, 200) << mirror.text;
  auto k = keyframes()[1]["position"];
  // The right shoulder takes the left's pose (with the sign the geometry gives), and vice versa.
  auto robot = api_->get("/api/robot").body;
  double sign_p = 0, sign_r = 0;
  for (const auto& p : robot["mirror_pairs"]) {
    if ((p[0] == "m16.lShP" && p[1] == "m19.rShP") || (p[1] == "m16.lShP" && p[0] == "m19.rShP"))
      sign_p = p[2];
    if ((p[0] == "m17.lShR" && p[1] == "m20.rShR") || (p[1] == "m17.lShR" && p[0] == "m20.rShR"))
      sign_r = p[2];
  }
  ASSERT_NE(sign_p, 0.0) << "the shoulders are mirror partners";
  ASSERT_NE(sign_r, 0.0);
  EXPECT_NEAR(k[19].get<double>(), sign_p * 0.7, 1e-9);
  EXPECT_NEAR(k[20].get<double>(), sign_r * 0.3, 1e-9);
  EXPECT_NEAR(k[16].get<double>(), 0.0, 1e-9);
  auto moved = api_->post("/api/keyframes/move", {{"index", 1}, {"time", 1.25}});
  ASSERT_EQ(moved.status, 200) << moved.text;
  EXPECT_DOUBLE_EQ(keyframes()[1]["time"].get<double>(), 1.25);
  EXPECT_EQ(api_->post("/api/keyframes/move", {{"index", 1}, {"time", 0.0}}).status, 422)
      << "time taken";
  ASSERT_EQ(api_->post("/api/keyframes/delete", {{"index", 0}}).status, 200);
  EXPECT_EQ(keyframes().size(), 1U);
  // Every edit undoes, back to the keyframes exactly as they were before the mirror.
  for (int i = 0; i < 3; ++i) ASSERT_EQ(api_->post("/api/undo").status, 200);
  EXPECT_EQ(keyframes(), before);
}

// A paste of several keyframes is one request, applied whole or not at all, and one undo step
// (POST /api/keyframes/paste): a new keyframe where none is (partial with a mask), else into the
// one there.
TEST_F(EditorProcess, APasteOfSeveralKeyframesIsOneRequestAndOneUndoStep) {
  const auto motors = api_->get("/api/robot").body["motors"];
  const std::size_t n = motors.size();
  auto column = [&](const std::string& name) {
    for (std::size_t j = 0; j < n; ++j)
      if (motors[j]["name"] == name) return j;
    ADD_FAILURE() << "no joint " << name;
    return std::size_t{0};
  };
  const std::size_t arm = column("m16.lShP"), knee = column("m07.lKnee");
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}, {"position", std::vector<double>(n, 0.0)}})
                .status,
            200);
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 1.0}, {"position", std::vector<double>(n, 0.0)}})
                .status,
            200);
  const auto before = keyframes();
  const auto revision = state()["revision"].get<std::uint32_t>();
  std::vector<double> raised(n, 0.0), bent(n, 0.0);
  raised[arm] = -1.0;
  bent[knee] = 0.8;
  std::vector<bool> arm_only(n, false);
  arm_only[arm] = true;
  const json batch = {{"keyframes",
                       {{{"time", 1.0}, {"position", bent}},  // replaces the keyframe at 1 s
                        {{"time", 2.0}, {"position", raised}, {"mask", arm_only}},  // partial
                        {{"time", 1.5}, {"position", raised}}}}};
  auto pasted = api_->post("/api/keyframes/paste", batch);
  ASSERT_EQ(pasted.status, 200) << pasted.text;
  EXPECT_EQ(pasted.body["indices"], json::array({1, 3, 2}));
  EXPECT_EQ(state()["revision"].get<std::uint32_t>(), revision + 1) << "one edit";
  const auto after = keyframes();
  ASSERT_EQ(after.size(), 4U);
  EXPECT_EQ(after[1]["position"], json(bent));
  EXPECT_FALSE(after[1].contains("mask"));
  EXPECT_EQ(after[2]["position"], json(raised));
  EXPECT_EQ(after[3]["mask"], json(arm_only)) << "a partial keyframe where none was";
  // On disk before the answer, as every edit.
  auto saved = tbt::motion::Motion::load(data_ / "motions" / "autosave.motion.json");
  ASSERT_TRUE(saved) << saved.error().message;
  EXPECT_EQ(json::parse(saved->to_json_text())["keyframes"], json(after));
  // One undo takes the whole paste back, one redo puts it all back.
  ASSERT_EQ(api_->post("/api/undo").status, 200);
  EXPECT_EQ(keyframes(), before);
  ASSERT_EQ(api_->post("/api/redo").status, 200);
  EXPECT_EQ(keyframes(), after);
  ASSERT_EQ(api_->post("/api/undo").status, 200);
  ASSERT_EQ(api_->post("/api/undo").status, 200);
  EXPECT_EQ(keyframes().size(), 1U) << "the undo before the paste is the second insert";
  ASSERT_EQ(api_->post("/api/redo").status, 200);
  ASSERT_EQ(api_->post("/api/redo").status, 200);
  ASSERT_EQ(keyframes(), after);

  // A bad keyframe refuses the whole batch, naming it; nothing is applied.
  std::vector<double> wild(n, 0.0);
  wild[knee] = 9.0;  // past the knee's limit
  const auto at = state()["revision"];
  auto refused =
      api_->post("/api/keyframes/paste",
                 {{"keyframes",
                   {{{"time", 3.0}, {"position", raised}}, {{"time", 4.0}, {"position", wild}}}}});
  EXPECT_EQ(refused.status, 422) << refused.text;
  EXPECT_NE(refused.text.find("keyframes[1] at 4 s: joint 'm07.lKnee'"), std::string::npos)
      << refused.text;
  auto short_one =
      api_->post("/api/keyframes/paste",
                 {{"keyframes",
                   {{{"time", 3.0}, {"position", raised}}, {{"time", 4.0}, {"position", {0.1}}}}}});
  EXPECT_EQ(short_one.status, 422) << short_one.text;
  EXPECT_NE(short_one.text.find("keyframes[1] at 4 s"), std::string::npos) << short_one.text;
  auto twice =
      api_->post("/api/keyframes/paste",
                 {{"keyframes",
                   {{{"time", 3.0}, {"position", raised}}, {{"time", 3.0}, {"position", bent}}}}});
  EXPECT_EQ(twice.status, 422) << twice.text;
  EXPECT_NE(twice.text.find("same instant as keyframes[0]"), std::string::npos) << twice.text;
  auto malformed = api_->post("/api/keyframes/paste",
                              {{"keyframes",
                                {{{"time", 3.0}, {"position", raised}},
                                 {{"time", 4.0}, {"position", raised}, {"mask", {"yes"}}}}}});
  EXPECT_EQ(malformed.status, 400) << malformed.text;
  EXPECT_NE(malformed.text.find("keyframes[1].mask[0]"), std::string::npos) << malformed.text;
  EXPECT_EQ(api_->post("/api/keyframes/paste", {{"keyframes", json::array()}}).status, 400);
  EXPECT_EQ(api_->post("/api/keyframes/paste", json::object()).status, 400);
  EXPECT_EQ(state()["revision"], at) << "no refused batch is an edit";
  EXPECT_EQ(keyframes(), after) << "nothing of a refused batch applied";
  ASSERT_EQ(api_->post("/api/play").status, 200);
  EXPECT_EQ(api_->post("/api/keyframes/paste", batch).status, 409) << "not while playing";
  api_->post("/api/pause");
  EXPECT_EQ(keyframes(), after);
}

// A selection deleted or moved is one request, one edit and one undo step, whole or nothing
// (POST /api/keyframes/delete_selection, /api/keyframes/shift).
TEST_F(EditorProcess, ASelectionDeletedOrMovedIsOneRequestAndOneUndoStep) {
  for (double t : {0.0, 1.0, 2.0, 3.0})
    ASSERT_EQ(api_->post("/api/keyframes", {{"time", t}}).status, 200);
  const auto before = keyframes();
  const auto revision = state()["revision"].get<std::uint32_t>();
  auto shifted = api_->post("/api/keyframes/shift", {{"indices", {2, 1}}, {"shift", 1.25}});
  ASSERT_EQ(shifted.status, 200) << shifted.text;
  EXPECT_EQ(shifted.body["indices"], json::array({3, 1})) << "0, 2.25, 3, 3.25";
  EXPECT_EQ(state()["revision"].get<std::uint32_t>(), revision + 1) << "one edit";
  auto times = [&] {
    std::vector<double> t;
    for (const auto& k : keyframes()) t.push_back(k["time"].get<double>());
    return t;
  };
  EXPECT_EQ(times(), (std::vector<double>{0.0, 2.25, 3.0, 3.25}));
  auto saved = tbt::motion::Motion::load(data_ / "motions" / "autosave.motion.json");
  ASSERT_TRUE(saved) << saved.error().message;
  EXPECT_EQ(json::parse(saved->to_json_text())["keyframes"], json(keyframes()))
      << "on disk before the answer";
  ASSERT_EQ(api_->post("/api/undo").status, 200);
  EXPECT_EQ(keyframes(), before) << "one undo moves both back";
  ASSERT_EQ(api_->post("/api/keyframes/delete_selection", {{"indices", {3, 0, 1}}}).status, 200);
  EXPECT_EQ(times(), (std::vector<double>{2.0}));
  ASSERT_EQ(api_->post("/api/undo").status, 200);
  EXPECT_EQ(keyframes(), before) << "one undo brings all three back";

  const auto at = state()["revision"];
  auto onto = api_->post("/api/keyframes/shift", {{"indices", {0, 1}}, {"shift", 2.0}});
  EXPECT_EQ(onto.status, 422) << onto.text;
  EXPECT_NE(onto.text.find("indices[0] (the keyframe at 0 s): would land on the keyframe at 2 s"),
            std::string::npos)
      << onto.text;
  auto twice = api_->post("/api/keyframes/delete_selection", {{"indices", {1, 1}}});
  EXPECT_EQ(twice.status, 422) << twice.text;
  EXPECT_NE(twice.text.find("indices[1]: keyframe 1 given twice"), std::string::npos) << twice.text;
  auto missing = api_->post("/api/keyframes/delete_selection", {{"indices", {0, 9}}});
  EXPECT_EQ(missing.status, 422) << missing.text;
  EXPECT_EQ(api_->post("/api/keyframes/delete_selection", {{"indices", json::array()}}).status,
            400);
  auto negative = api_->post("/api/keyframes/shift", {{"indices", {-1}}, {"shift", 1.0}});
  EXPECT_EQ(negative.status, 400) << negative.text;
  EXPECT_NE(negative.text.find("indices[0]"), std::string::npos) << negative.text;
  EXPECT_EQ(api_->post("/api/keyframes/shift", {{"indices", {0}}}).status, 400) << "no shift";
  EXPECT_EQ(state()["revision"], at) << "no refused selection edit is an edit";
  EXPECT_EQ(keyframes(), before);
  ASSERT_EQ(api_->post("/api/play").status, 200);
  EXPECT_EQ(api_->post("/api/keyframes/delete_selection", {{"indices", {0}}}).status, 409)
      << "not while playing";
  api_->post("/api/pause");
  EXPECT_EQ(keyframes(), before);
}

TEST_F(EditorProcess, SaveLoadExportAndAutosaveRecovery) {
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 1.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/seek", {{"time", 1.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/joints", {{"m00.neckY", 0.4}}).status, 200);
  auto saved = api_->post("/api/save", {{"name", "turn"}});
  ASSERT_EQ(saved.status, 200) << saved.text;
  const auto turn = keyframes();
  EXPECT_EQ(state()["saved"], true);
  EXPECT_EQ(state()["file"], "turn");
  EXPECT_EQ(api_->get("/api/motions").body["motions"], json::array({"turn"}));
  // A further edit, then load: the saved motion comes back exactly.
  ASSERT_EQ(api_->post("/api/joints", {{"m00.neckY", -0.4}}).status, 200);
  EXPECT_EQ(state()["saved"], false);
  ASSERT_EQ(api_->post("/api/load", {{"name", "turn"}}).status, 200);
  EXPECT_EQ(keyframes(), turn);
  // Export: a CSV trajectory at 10 Hz, header then 11 rows for one second.
  auto csv = api_->post("/api/export", {{"name", "turn"}, {"rate", 10}});
  ASSERT_EQ(csv.status, 200) << csv.text;
  std::ifstream in(csv.body["path"].get<std::string>());
  std::string line;
  int rows = 0;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("time,m00.neckY,", 0), 0U) << line;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, 11);
  // Names are names, not paths; missing and malformed files are refused, the motion untouched.
  EXPECT_EQ(api_->post("/api/save", {{"name", "../escape"}}).status, 400);
  EXPECT_EQ(api_->post("/api/save", {{"name", "autosave"}}).status, 400)
      << "the autosave's name would be overwritten by the next edit";
  EXPECT_EQ(api_->post("/api/export", {{"name", "huge"}, {"rate", 10000}}).status, 200)
      << "1 s at 10 kHz is within the bound";
  EXPECT_EQ(api_->post("/api/keyframes", {{"time", 1e12}}).status, 422) << "past a day";
  EXPECT_EQ(
      api_->post("/api/keyframes", {{"time", 0.5}, {"position", json::array({1e300})}}).status, 422)
      << "a posture the robot cannot take";
  EXPECT_EQ(api_->post("/api/load", {{"name", "missing"}}).status, 404);
  {
    std::ofstream bad(data_ / "motions" / "broken.motion.json");
    bad << R"({"format": "tbt-motion", "version": 1, "name": "broken", "joints": ["m00.neckY"], "keyframes": [{"time": "x"}]})";
  }
  auto broken = api_->post("/api/load", {{"name", "broken"}});
  EXPECT_EQ(broken.status, 422);
  EXPECT_NE(broken.text.find("time"), std::string::npos) << "names the field: " << broken.text;
  EXPECT_EQ(keyframes(), turn);
  // New: one keyframe at 0, standing straight, nothing to save or undo yet.
  auto fresh = api_->post("/api/new", json::object());
  ASSERT_EQ(fresh.status, 200) << fresh.text;
  EXPECT_EQ(fresh.body["motion"], "untitled");
  EXPECT_EQ(fresh.body["saved"], true);
  EXPECT_EQ(fresh.body["can_undo"], false);
  EXPECT_TRUE(fresh.body["file"].is_null()) << "a new motion is no file's: " << fresh.text;
  const auto started = keyframes();
  ASSERT_EQ(started.size(), 1u) << json(started);
  EXPECT_EQ(started[0]["time"], 0.0);
  EXPECT_EQ(started[0]["position"], json(std::vector<double>(started[0]["position"].size(), 0.0)));
  EXPECT_EQ(started[0]["position"].size(), 22u) << "every joint of the robot";
  // Autosave: the edit is on disk without saving; a restarted editor recovers it.
  ASSERT_EQ(api_->post("/api/joints", {{"m00.neckY", 0.25}}).status, 200);
  const auto edited = keyframes();
  const auto autosave = data_ / "motions" / "autosave.motion.json";
  bool on_disk = false;
  for (int i = 0; i < 200 && !on_disk; ++i) {
    auto m = tbt::motion::Motion::load(autosave);
    on_disk = m && json::parse(m->to_json_text())["keyframes"] == json(edited);
    if (!on_disk) std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ASSERT_TRUE(on_disk) << "the autosave holds the last edit";
  editor_->kill_hard();
  start_editor();
  ASSERT_TRUE(api_->wait_up());
  EXPECT_EQ(keyframes(), edited) << "recovered after kill -9";
  // An export is bounded (it runs beside playback): 200 s at 10 kHz is 2 million rows.
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 200.0}}).status, 200);
  auto huge = api_->post("/api/export", {{"name", "huge"}, {"rate", 10000}});
  EXPECT_EQ(huge.status, 422) << huge.text;
  EXPECT_NE(huge.text.find("rows"), std::string::npos) << huge.text;
}

// A fallen simulated robot is in the editor's health (the page shows a banner, tbt-teach stops).
TEST_F(EditorProcess, AFallenRobotIsInTheHealth) {
  ASSERT_TRUE(api_->wait_state([](const json& s) { return s["health"]["simulator"] == true; }));
  EXPECT_EQ(state()["health"]["fallen"], false);
  Eigen::Isometry3d lying = Eigen::Isometry3d::Identity();
  lying.linear() = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  lying.translation() = Eigen::Vector3d(0, 0, 0.12);
  ASSERT_TRUE(client_->reset(&lying));
  EXPECT_TRUE(api_->wait_state([](const json& s) { return s["health"]["fallen"] == true; },
                               std::chrono::seconds(10)))
      << "the editor did not report the fallen robot: " << state()["health"].dump();
  ASSERT_TRUE(client_->reset());
  EXPECT_TRUE(api_->wait_state([](const json& s) { return s["health"]["fallen"] == false; },
                               std::chrono::seconds(10)))
      << "standing again, the robot is not fallen: " << state()["health"].dump();
}

// POST /api/hold puts a steady hand on the simulated robot's trunk (tbt-sim's SIM_HOLD) and the
// health says so; held, a push that throws the free robot over (15 N on the upper back for
// 0.4 s) leaves it standing; {"held": false} lets go. A body that is not {"held": bool} is
// refused, saying what it wants.
TEST_F(EditorProcess, HoldingTheRobotKeepsItStandingThroughAPush) {
  ASSERT_TRUE(api_->wait_state([](const json& s) { return s["health"]["simulator"] == true; }));
  EXPECT_EQ(state()["health"]["held"], false);
  auto bad = api_->post("/api/hold", {{"held", "yes"}});
  EXPECT_EQ(bad.status, 400) << bad.text;
  EXPECT_NE(bad.text.find("held"), std::string::npos) << bad.text;
  auto on = api_->post("/api/hold", {{"held", true}});
  ASSERT_EQ(on.status, 200) << on.text;
  ASSERT_TRUE(api_->wait_state([](const json& s) { return s["health"]["held"] == true; },
                               std::chrono::seconds(10)))
      << "the health does not say the robot is held: " << state()["health"].dump();
  const int back = *tbt::robot::Description::shipped().sensor_index("s43.upBack");
  auto push = api_->post("/api/touch", {{"sensor", back}, {"force", 15.0}, {"duration", 0.4}});
  ASSERT_EQ(push.status, 200) << push.text;
  // Two seconds of the simulator's time after the push, the trunk's tilt from its IMU.
  const double from = client_->state_time();
  EXPECT_TRUE(client_->joint_probe().wait(
      [&](const auto& j) {
        return j.header().stamp().sec() + 1e-9 * j.header().stamp().nanosec() > from + 2.0;
      },
      std::chrono::seconds(20)));
  const auto q = client_->imu().orientation();  // the trunk's z axis from the world's
  const double tilt = std::acos(std::clamp(1.0 - 2.0 * (q.x() * q.x() + q.y() * q.y()), -1.0, 1.0));
  EXPECT_LT(tilt * 180.0 / M_PI, 5.0) << "held, the push threw the robot over";
  EXPECT_EQ(state()["health"]["fallen"], false);
  auto off = api_->post("/api/hold", {{"held", false}});
  ASSERT_EQ(off.status, 200) << off.text;
  EXPECT_TRUE(api_->wait_state([](const json& s) { return s["health"]["held"] == false; },
                               std::chrono::seconds(10)))
      << "the health still says held: " << state()["health"].dump();
}

// The base pose on the event stream follows the robot (from its IMU, the lowest collision-box
// corner on the floor), and POST /api/stand_up puts a fallen simulated robot back on its feet:
// the simulator's reset (upright, joints at 0), then the posture at the playhead.
// A simulator below real time stretches every hold and motion in wall time: the health says how
// far behind it runs, so the page can say so. 100 kHz physics cannot keep up on any machine this
// runs on (tbt-sim's own benchmark: under 5000 steps per second), so it runs at a few hundredths.
TEST_F(EditorProcess, ASimulatorBehindRealTimeIsInTheHealth) {
  ASSERT_EQ(sim_->stop(), 0);
  ASSERT_TRUE(api_->wait_state([](const json& s) { return s["health"]["simulator"] == false; },
                               std::chrono::seconds(10)))
      << "the stopped simulator is still in the health";
  EXPECT_TRUE(state()["health"]["simulator_real_time_factor"].is_null())
      << "no simulator, no factor";
  sim_ = std::make_unique<Process>(
      TBT_SIM_EXE, std::vector<std::string>{"--physics-rate", "10000", "--iterations", "1000"},
      tbt::testing::log_path("editor_sim_slow_" + name_));
  ASSERT_TRUE(api_->wait_state(
      [](const json& s) {
        const json& f = s["health"]["simulator_real_time_factor"];
        return f.is_number() && s["health"]["simulator_behind"] == true;
      },
      std::chrono::seconds(30)))
      << "the editor does not say the simulator is behind: " << state()["health"].dump();
  const double factor = state()["health"]["simulator_real_time_factor"].get<double>();
  EXPECT_GT(factor, 0.0);
  EXPECT_LT(factor, 0.5);
  std::cout << "tbt-sim at 10 kHz x 1000 iterations: " << factor << "x real time\n";
  // tbt-sim says it once on its console too.
  ASSERT_EQ(sim_->stop(), 0);
  std::ifstream log(tbt::testing::log_path("editor_sim_slow_" + name_));
  const std::string text((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("x real time (a busy machine"), std::string::npos) << text;
  sim_.reset();
}

TEST_F(EditorProcess, StandUpPutsAFallenRobotBackAtThePostureAtThePlayhead) {
  auto robot = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
  ASSERT_TRUE(robot) << robot.error().message;
  const int neck = *robot->motor_index("m01.neckP");
  ASSERT_TRUE(api_->wait_state([](const json& s) { return s["health"]["simulator"] == true; }));
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/joints", {{"m01.neckP", 0.3}}).status, 200);
  ASSERT_TRUE(client_->joint_probe().wait([&](const auto& j) {
    return std::abs(j.position()[neck] - 0.3) < 0.03;
  })) << "the posture at the playhead";
  // The trunk's tilt from the vertical (degrees) and the root's height of an event's base pose.
  auto tilt = [](const json& base) {
    const double x = base["orientation"][0], y = base["orientation"][1];
    return std::acos(std::clamp(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)) * 180.0 / M_PI;
  };
  auto base_when = [&](const std::function<bool(const json&)>& pred) -> std::optional<json> {
    std::optional<json> found;
    api_->read_events(
        [&](const std::vector<tbt::testing::SseEvent>& ev) {
          const auto& e = ev.back();
          if (e.type == "joints" && e.data.contains("base") && pred(e.data["base"]))
            found = e.data["base"];
          return found.has_value();
        },
        std::chrono::seconds(10));
    return found;
  };
  const double standing = robot->standing_height();
  auto upright = base_when([&](const json& b) { return tilt(b) < 5.0; });
  ASSERT_TRUE(upright) << "no upright base pose on the event stream";
  EXPECT_NEAR((*upright)["position"][2].get<double>(), standing, 0.02) << upright->dump();
  EXPECT_EQ((*upright)["position"][0], 0.0);

  Eigen::Isometry3d lying = Eigen::Isometry3d::Identity();
  lying.linear() = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  lying.translation() = Eigen::Vector3d(0, 0, 0.12);
  ASSERT_TRUE(client_->reset(&lying));
  ASSERT_TRUE(api_->wait_state([](const json& s) { return s["health"]["fallen"] == true; },
                               std::chrono::seconds(10)));
  auto down = base_when([&](const json& b) { return tilt(b) > 70.0; });
  ASSERT_TRUE(down) << "the base pose does not show the robot lying";
  EXPECT_LT((*down)["position"][2].get<double>(), 0.6 * standing)
      << "lying, the root is low: " << down->dump();

  auto up = api_->post("/api/stand_up");
  ASSERT_EQ(up.status, 200) << up.text;
  EXPECT_EQ(up.body["mode"], "pause");
  EXPECT_TRUE(api_->wait_state([](const json& s) { return s["health"]["fallen"] == false; },
                               std::chrono::seconds(10)))
      << "still fallen: " << state()["health"].dump();
  EXPECT_TRUE(client_->joint_probe().wait(
      [&](const auto& j) { return std::abs(j.position()[neck] - 0.3) < 0.03; },
      std::chrono::seconds(10)))
      << "the joints go back to the posture at the playhead";
  auto again = base_when([&](const json& b) {
    return tilt(b) < 5.0 && std::abs(b["position"][2].get<double>() - standing) < 0.02;
  });
  EXPECT_TRUE(again) << "the base pose is upright again at the standing height";
}

TEST_F(EditorProcess, EventStreamCarriesStateJointsSkinAndEdits) {
  std::atomic<bool> edited{false};
  std::thread editor_user([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // after the stream is open
    tbt::testing::EditorClient c(port_);
    edited = c.post("/api/keyframes", {{"time", 0.0}}).status == 200;
  });
  auto has = [](const std::vector<tbt::testing::SseEvent>& ev, const std::string& type) {
    return std::any_of(ev.begin(), ev.end(), [&](const auto& e) { return e.type == type; });
  };
  auto events = api_->read_events([&](const auto& ev) {
    return has(ev, "state") && has(ev, "joints") && has(ev, "tactile") && has(ev, "motion");
  });
  editor_user.join();
  ASSERT_TRUE(edited);
  ASSERT_TRUE(has(events, "state"));
  ASSERT_TRUE(has(events, "joints")) << "joint_states relayed from the simulator";
  ASSERT_TRUE(has(events, "tactile"));
  ASSERT_TRUE(has(events, "motion")) << "the edit was announced";
  for (const auto& e : events) {
    if (e.type == "joints") {
      EXPECT_EQ(e.data["position"].size(), 22U);
    }
    if (e.type == "tactile") {
      EXPECT_EQ(e.data["pressure"].size(), 90U);
    }
    if (e.type == "state") {
      EXPECT_EQ(e.data["health"]["robot"], true);
    }
  }
}

// Hostile input on the HTTP side: invalid UTF-8 in the path or the body is refused with a JSON
// reason, and the editor goes on answering.
TEST_F(EditorProcess, NoRequestEndsTheEditorAndTextThatIsNotUtf8IsRefused) {
  auto path = api_->get("/api/%FF");
  EXPECT_EQ(path.status, 404);
  EXPECT_TRUE(path.body.contains("error")) << path.text;
  auto body = api_->post_text("/api/joints", "{\"m00.neckY\": 0.1, \"\xFF\": 1}");
  EXPECT_EQ(body.status, 400) << body.text;
  EXPECT_TRUE(body.body.contains("error")) << body.text;
  auto motion = api_->put("/api/motion", "{\"format\": \"tbt-motion\", \"name\": \"\xFF\"}");
  EXPECT_EQ(motion.status, 400) << motion.text;
  EXPECT_TRUE(editor_->running());
  auto s = api_->get("/api/state");
  EXPECT_EQ(s.status, 200);
  EXPECT_EQ(s.body["keyframes"], 0) << "nothing refused was applied";
}

// Hostile input on the bus: text that is not UTF-8 (a pedal's source, a process's diagnostics)
// reaches the state and the page's event stream replaced, and never ends the editor.
TEST_F(EditorProcess, BusTextThatIsNotUtf8ReachesThePageReplaced) {
  auto pw = client_->participant().make_writer(tbt::topics::kPedal);
  auto dw = client_->participant().make_writer(tbt::topics::kDiagnostics);
  ASSERT_TRUE(pw && dw);
  ASSERT_TRUE((*pw)->wait_for_matched(1, std::chrono::seconds(10)));
  ASSERT_TRUE((*dw)->wait_for_matched(1, std::chrono::seconds(10)));
  tbt_msgs::msg::dds_::Pedal_ pedal;
  pedal.header().stamp(tbt::dds::stamp_now());
  pedal.pressed(true);  // refused, and last_error names the source
  pedal.source("foot\xFF");
  ASSERT_TRUE((*pw)->write(pedal));
  tbt_msgs::msg::dds_::Diagnostics_ d;
  d.header().stamp(tbt::dds::stamp_now());
  d.process("tbt-interpreter");
  d.roles({"interpreter"});
  d.idl_version(tbt_msgs::msg::IDL_VERSION);
  tbt_msgs::msg::dds_::KeyValue_ kv;
  kv.key("user");
  kv.value(
      "us\xFF"
      "er");
  d.values().push_back(kv);
  ASSERT_TRUE((*dw)->write(d));
  const std::string replaced = "\xEF\xBF\xBD";
  ASSERT_TRUE(api_->wait_state([&](const json& st) {
    return st["user"] == "us" + replaced + "er" &&
           st["last_error"].get<std::string>().find("foot" + replaced) != std::string::npos;
  })) << state().dump(-1, ' ', false, json::error_handler_t::replace);
  auto events = api_->read_events([](const auto& ev) {
    return std::any_of(ev.begin(), ev.end(), [](const auto& e) { return e.type == "state"; });
  });
  auto st =
      std::find_if(events.begin(), events.end(), [](const auto& e) { return e.type == "state"; });
  ASSERT_NE(st, events.end()) << "the event stream carries the state";
  EXPECT_EQ(st->data["user"], "us" + replaced + "er");
  EXPECT_EQ(state()["refused_pedals"], 1) << "a pedal whose source is not UTF-8 is refused whole";
  EXPECT_TRUE(editor_->running());
}

// What each contributing example is to an interpretation (taught, a part of a taught touch, a
// guess split from one) and the sensors the push prior guessed for reach the page by name; roles
// that do not pair with the ids or name no role read "unknown", a sensor the robot lacks is left
// out.
TEST_F(EditorProcess, AnInterpretationsExampleRolesAndGuessedSensorsReachThePage) {
  const auto& robot = tbt::robot::Description::shipped();
  auto iw = client_->participant().make_writer(tbt::topics::kInterpretation);
  ASSERT_TRUE(iw);
  ASSERT_TRUE((*iw)->wait_for_matched(1, std::chrono::seconds(10)));
  const auto sample = [&](std::uint64_t episode, std::vector<std::uint8_t> roles) {
    tbt_msgs::msg::dds_::Interpretation_ i;
    i.header().stamp(tbt::dds::stamp_now());
    i.episode_id(episode);
    i.is_final(false);
    std::vector<float> touch(robot.sensor_count(), 0.0f);
    touch[60] = 0.4f;
    i.touch(touch);
    i.change(std::vector<double>(robot.motor_count(), 0.0));
    i.example_ids({5, 9, 12, 14});
    i.weights({1.0, 0.5, 0.25, 0.125});
    i.example_roles(std::move(roles));
    i.guessed_sensors({60, 60000});
    return i;
  };
  const auto a = sample(7001, {tbt_msgs::msg::EXAMPLE_ROLE_TAUGHT, tbt_msgs::msg::EXAMPLE_ROLE_PART,
                               tbt_msgs::msg::EXAMPLE_ROLE_SPLIT, 9});
  const auto b = sample(7002, {tbt_msgs::msg::EXAMPLE_ROLE_PART});
  std::map<std::uint64_t, json> seen;
  bool sent = false;
  api_->read_events(
      [&](const std::vector<tbt::testing::SseEvent>& ev) {
        if (!sent) {  // the stream is open: what is published now reaches it
          sent = (*iw)->write(a) && (*iw)->write(b);
        }
        const auto& e = ev.back();
        if (e.type == "interpretation") seen[e.data["episode"].get<std::uint64_t>()] = e.data;
        return seen.count(7001) && seen.count(7002);
      },
      std::chrono::seconds(10));
  ASSERT_TRUE(sent);
  ASSERT_TRUE(seen.count(7001) && seen.count(7002)) << "both interpretations on the event stream";
  EXPECT_EQ(seen[7001]["example_roles"], json({"taught", "part", "split", "unknown"}));
  EXPECT_EQ(seen[7001]["example_ids"], json({5, 9, 12, 14}));
  EXPECT_EQ(seen[7001]["guessed"],
            json::array({{{"sensor", 60}, {"name", robot.sensors()[60].name}}}))
      << "the sensor the robot lacks is left out";
  EXPECT_EQ(seen[7002]["example_roles"], json({"unknown", "unknown", "unknown", "unknown"}))
      << "one role for four ids pairs with none of them";
  EXPECT_TRUE(editor_->running());
}

// An edit the editor could not make durable is not acknowledged as saved: the API answers an
// error (the edit stays made, and is written once the disk is back).
TEST_F(EditorProcess, AnEditThatCannotBeMadeDurableIsAnsweredWithAnError) {
  const auto motions = data_ / "motions";
  std::filesystem::remove_all(motions);
  std::filesystem::create_directories(data_);
  { std::ofstream block(motions); }  // a file where the directory should be: nothing can be written
  ASSERT_TRUE(std::filesystem::is_regular_file(motions));
  auto r = api_->post("/api/keyframes", {{"time", 0.0}});
  EXPECT_EQ(r.status, 500) << r.text;
  EXPECT_NE(r.text.find("not on disk"), std::string::npos) << r.text;
  EXPECT_NE(state()["last_error"].get<std::string>().find("autosave failed"), std::string::npos);
  std::filesystem::remove(motions);
  r = api_->post("/api/keyframes", {{"time", 1.0}});
  EXPECT_EQ(r.status, 200) << r.text;
  EXPECT_EQ(state()["last_error"], "") << "the disk is back: the failure no longer holds";
  auto m = tbt::motion::Motion::load(motions / "autosave.motion.json");
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->keyframes().size(), 2U) << "both edits are on disk";
}

// Many clients editing at once: the autosave has one writer, so every read of it is a whole
// motion and the last one is the motion as edited.
TEST_F(EditorProcess, ConcurrentEditsLeaveTheAutosaveWholeAtEveryRead) {
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  const auto autosave = data_ / "motions" / "autosave.motion.json";
  std::atomic<bool> done{false};
  std::atomic<int> reads{0}, unparsable{0}, refused{0};
  std::thread reader([&] {
    while (!done) {
      std::ifstream in(autosave, std::ios::binary);
      std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (!in && text.empty()) continue;
      ++reads;
      if (!tbt::motion::Motion::from_json_text(text, "autosave")) ++unparsable;
    }
  });
  std::vector<std::thread> clients;
  for (int c = 0; c < 6; ++c) {
    clients.emplace_back([&, c] {
      tbt::testing::EditorClient client(port_);
      for (int i = 0; i < 20; ++i) {
        const double v = 0.01 * (c * 20 + i) - 0.5;
        if (client.post("/api/joints", {{"m00.neckY", v}}).status != 200) ++refused;
      }
    });
  }
  for (auto& t : clients) t.join();
  done = true;
  reader.join();
  EXPECT_EQ(refused, 0);
  EXPECT_GT(reads, 0);
  EXPECT_EQ(unparsable, 0) << "of " << reads << " reads";
  auto m = tbt::motion::Motion::load(autosave);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(json::parse(m->to_json_text())["keyframes"], json(keyframes()))
      << "the autosave is the motion as last edited";
}

// Another site's page in the user's browser may send simple requests to the editor: none may
// change anything. A form or text/plain POST is not JSON, a request from another origin is
// refused, and a page rebound to this address by DNS names another host.
TEST_F(EditorProcess, AnotherSitesPageCannotMoveTheRobot) {
  const std::string neck = R"({"m00.neckY": 0.9})";
  auto plain = api_->post_text("/api/joints", neck, "text/plain");
  EXPECT_EQ(plain.status, 403) << plain.text;
  EXPECT_NE(plain.text.find("JSON"), std::string::npos) << plain.text;
  auto form = api_->post_text("/api/joints", "m00.neckY=0.9", "application/x-www-form-urlencoded");
  EXPECT_EQ(form.status, 403);
  auto cross = api_->send("POST", "/api/joints", neck, "application/json",
                          {{"Origin", "http://evil.example"}});
  EXPECT_EQ(cross.status, 403) << cross.text;
  auto rebound =
      api_->send("GET", "/api/state", "", "", {{"Host", "evil.example:" + std::to_string(port_)}});
  EXPECT_EQ(rebound.status, 403) << rebound.text;
  auto s = state();
  EXPECT_EQ(s["keyframes"], 0) << "nothing refused was applied";
  // The page itself, from its own origin, may.
  auto own = api_->send("POST", "/api/joints", neck, "application/json",
                        {{"Origin", "http://127.0.0.1:" + std::to_string(port_)}});
  EXPECT_EQ(own.status, 200) << own.text;
}

// Event streams hold a worker each: beyond the bound they are refused, and requests still pass.
TEST_F(EditorProcess, EventStreamsCannotStarveTheApi) {
  constexpr int kBound = 8;  // the editor's default
  std::atomic<int> streaming{0};
  std::atomic<bool> release{false};
  std::vector<std::thread> pages;
  for (int i = 0; i < kBound; ++i) {
    pages.emplace_back([&] {
      tbt::testing::EditorClient page(port_);
      bool counted = false;
      (void)page.read_events(
          [&](const auto& ev) {
            if (!ev.empty() && !counted) {
              counted = true;
              ++streaming;
            }
            return release.load();
          },
          std::chrono::seconds(30));
    });
  }
  tbt::testing::EditorClient other(port_);
  ASSERT_TRUE(other.wait_state([&](const json&) { return streaming == kBound; }))
      << streaming << " of " << kBound << " streams open";
  auto refused = other.get("/api/events");
  EXPECT_EQ(refused.status, 503) << refused.text;
  EXPECT_EQ(other.get("/api/state").status, 200) << "requests still pass";
  EXPECT_EQ(other.post("/api/keyframes", {{"time", 0.0}}).status, 200);
  release = true;
  for (auto& t : pages) t.join();
  // Closed streams give their places back (the editor notices a closed one at its next write).
  std::vector<tbt::testing::SseEvent> events;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (events.empty() && std::chrono::steady_clock::now() < deadline)
    events = other.read_events([](const auto& ev) { return !ev.empty(); });
  EXPECT_FALSE(events.empty()) << "a stream opens again once the others are closed";
}

// Slow clients (a header a byte at a time, as a slowloris attack sends it) hold a worker each for
// as long as they trickle: forty of them, more than the old fixed pool of 16, and the API still
// answers.
TEST_F(EditorProcess, SlowClientsCannotStarveTheApi) {
  constexpr int kSlow = 40;
  std::vector<int> sockets;
  for (int i = 0; i < kSlow; ++i) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    ASSERT_GE(fd, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port_));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    const std::string start = "GET /api/state HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ";
    ASSERT_EQ(::send(fd, start.data(), start.size(), MSG_NOSIGNAL),
              static_cast<ssize_t>(start.size()));
    sockets.push_back(fd);
  }
  std::atomic<bool> stop{false};
  std::thread trickle([&] {
    while (!stop) {
      for (int fd : sockets) (void)::send(fd, "x", 1, MSG_NOSIGNAL);  // within the read timeout
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  });
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(api_->get("/api/state").status, 200) << "request " << i << " was not answered";
    EXPECT_EQ(api_->post("/api/keyframes", {{"time", 0.5 * i}}).status, 200);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  stop = true;
  trickle.join();
  for (int fd : sockets) ::close(fd);
}

}  // namespace

// A second writer on the robot's topics (another robot, a replay, a hostile peer) is counted and
// named, never blended in: the posture the page shows, teaches and soft-starts from stays the
// simulator's while another participant says the neck is turned.
TEST_F(EditorProcess, ASecondRobotSourceIsIgnoredAndCounted) {
  auto real = client_->joint_probe().wait_any(std::chrono::seconds(5));
  ASSERT_TRUE(real);
  ASSERT_FALSE(real->name().empty());
  ASSERT_EQ(real->name()[0], "m00.neckY");
  const double forged_neck = real->position()[0] + 0.8;
  auto jw = client_->participant().make_writer(tbt::topics::kJointStates);
  ASSERT_TRUE(jw);
  ASSERT_TRUE((*jw)->wait_for_matched(1, std::chrono::seconds(10)));
  std::atomic<bool> stop{false};
  std::thread forger([&] {
    auto forged = *real;
    forged.position()[0] = forged_neck;
    while (!stop) {
      forged.header().stamp(tbt::dds::stamp_now());
      (void)(*jw)->write(forged);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  int joints_seen = 0, forged_seen = 0;
  auto events = api_->read_events(
      [&](const auto& ev) {
        joints_seen = forged_seen = 0;
        for (const auto& e : ev) {
          if (e.type != "joints") continue;
          ++joints_seen;
          if (std::abs(e.data["position"][0].template get<double>() - forged_neck) < 0.2) {
            ++forged_seen;
          }
        }
        return joints_seen >= 40;
      },
      std::chrono::seconds(20));
  const bool counted = api_->wait_state(
      [](const json& s) { return s["ignored_robot_samples"].get<std::uint64_t>() >= 20; });
  stop = true;
  forger.join();
  EXPECT_GE(joints_seen, 40) << "the page's event stream carries the joints";
  EXPECT_EQ(forged_seen, 0) << "the second writer's neck reached the page";
  EXPECT_TRUE(counted) << state().dump();
  auto st = state();
  EXPECT_TRUE(st["health"]["robot"].get<bool>());
}

// The interpreter's CoG estimate (rt/tbt/cog_state) reaches the page's event stream and the state
// checked: a sample check_cog_state refuses, or one in the simulator's truth's frame ("world"),
// is counted and never shown; a second estimator is ignored and counted; an estimate that stops
// is gone from the state after a second. The test is the only estimator here (no interpreter).
TEST_F(EditorProcess, TheCogEstimateIsCheckedShownFromOneSourceAndGoesStale) {
  namespace tmsg = tbt_msgs::msg::dds_;
  auto first = client_->participant().make_writer(tbt::topics::kCogState);
  auto second = client_->participant().make_writer(tbt::topics::kCogState);
  ASSERT_TRUE(first && second);
  ASSERT_TRUE((*first)->wait_for_matched(1, std::chrono::seconds(10)));
  ASSERT_TRUE((*second)->wait_for_matched(1, std::chrono::seconds(10)));
  auto sample = [](double height, const char* frame, std::uint8_t state) {
    tmsg::CogState_ m;
    m.header().stamp(tbt::dds::stamp_now());
    m.header().frame_id(frame);
    m.position().x(0.01);
    m.position().z(height);
    m.velocity().x(0.2);
    m.capture_point().x(0.01 + 0.2 / std::sqrt(9.80665 / height));
    for (auto [x, y] : {std::pair{-0.04, -0.07}, {0.06, -0.07}, {0.06, 0.07}, {-0.04, 0.07}}) {
      geometry_msgs::msg::dds_::Point_ p;
      p.x(x);
      p.y(y);
      m.support().push_back(p);
    }
    m.support_margin(0.05);
    m.capture_margin(0.03);
    m.state(state);
    return m;
  };
  std::atomic<bool> stop{false}, rival{false};
  std::thread estimator([&] {  // 50 Hz from the first writer; the rest is what may not show
    int k = 0;
    while (!stop) {
      (void)(*first)->write(sample(0.26, "odom", tbt_msgs::msg::COG_BALANCED));
      auto bad = sample(0.5, "odom", tbt_msgs::msg::COG_FALLING);
      const int kind = k++ % 4;
      if (kind == 0) bad.position().x(std::nan(""));
      if (kind == 1) bad.header().frame_id("world");  // the simulator's truth
      if (kind == 2) bad.state(7);
      if (kind == 3) bad.support().resize(65);
      (void)(*first)->write(bad);
      if (rival) (void)(*second)->write(sample(0.4, "odom", tbt_msgs::msg::COG_FALLING));
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  // The first writer is listened to once heard; the second speaks from then on, and is ignored.
  const bool heard = api_->wait_state([](const json& s) { return !s["cog"].is_null(); });
  rival = true;
  const bool counted = api_->wait_state([](const json& s) {
    return s["refused_cog_states"].get<std::uint64_t>() >= 20 &&
           s["ignored_cog_samples"].get<std::uint64_t>() >= 10 && !s["cog"].is_null();
  });
  auto events = api_->read_events([](const auto& ev) {
    return std::count_if(ev.begin(), ev.end(), [](const auto& e) { return e.type == "cog"; }) >= 20;
  });
  auto st = state();
  stop = true;
  estimator.join();
  ASSERT_TRUE(heard) << "no cog in the state";
  ASSERT_TRUE(counted) << st.dump();
  EXPECT_EQ(st["cog"]["frame"], "odom");
  EXPECT_EQ(st["cog"]["state"], "balanced");
  EXPECT_NEAR(st["cog"]["position"][2].get<double>(), 0.26, 1e-4);
  EXPECT_EQ(st["cog"]["support"].size(), 4U);
  EXPECT_LT(st["cog"]["age"].get<double>(), 1.0);
  int cog_events = 0;
  for (const auto& e : events) {
    if (e.type == "state") {
      EXPECT_FALSE(e.data.contains("cog")) << "the state event leaves it out";
    }
    if (e.type != "cog") continue;
    ++cog_events;
    EXPECT_NEAR(e.data["position"][2].get<double>(), 0.26, 1e-4)
        << "a refused or ignored sample reached the page: " << e.data.dump();
    EXPECT_EQ(e.data["state"], "balanced");
    EXPECT_EQ(e.data["worst_state"], "balanced");
    EXPECT_NEAR(e.data["velocity"][0].get<double>(), 0.2, 1e-4);
  }
  EXPECT_GE(cog_events, 20);
  EXPECT_TRUE(
      api_->wait_state([](const json& s) { return s["cog"].is_null(); }, std::chrono::seconds(5)))
      << "an estimate that stopped is still shown: " << state()["cog"].dump();
}
