// Faults survived: a teaching session on the simulator (tbt-sim real time, tbt-interpreter,
// tbt-editor, tbt-recorder), and each process in turn killed with SIGKILL and restarted. The
// others keep running and re-discover it, the simulator holds the robot while the editor is
// gone, no acknowledged example and no saved motion is lost, and every recording still opens.
// The fault table in tests/README.md comes from this test (its log prints one line per fault).
// Last, the test harness's own fault: a process that ignores SIGTERM is described, then killed.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "tbt/mcap/mcap.hpp"
#include "tbt/testing/editor_client.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"
#include "tbt/testing/topic_probe.hpp"

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using tbt::testing::Process;
namespace tmsg = tbt_msgs::msg::dds_;

class Faults : public ::testing::Test {
 protected:
  void SetUp() override {
    port_ = 18800 + std::atoi(std::getenv("TBT_DOMAIN_ID") ? std::getenv("TBT_DOMAIN_ID") : "0");
    data_ = fs::path(tbt::testing::log_path("faults_data")).replace_extension();
    fs::remove_all(data_);
    fs::create_directories(data_ / "recordings");
    start("sim");
    start("interpreter");
    start("editor");
    start("recorder");
    client_ = std::make_unique<tbt::testing::SimClient>();
    examples_ = std::make_unique<
        tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kExamples)>>>(
        client_->participant(), tbt::topics::kExamples);
    ASSERT_TRUE(client_->wait_ready());
    api_ = std::make_unique<tbt::testing::EditorClient>(port_);
    ASSERT_TRUE(api_->wait_up());
    ASSERT_TRUE(all_up()) << api_->state().dump();
  }
  void TearDown() override {
    examples_.reset();
    client_.reset();
    for (auto& [name, p] : processes_) {
      if (p) p->stop();
    }
  }

  void start(const std::string& name) {
    const std::string log = tbt::testing::log_path("faults_" + name);
    if (name == "sim") {
      processes_[name] = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{}, log);
    } else if (name == "interpreter") {
      processes_[name] = std::make_unique<Process>(
          TBT_INTERPRETER_EXE,
          std::vector<std::string>{"--data-dir", data_.string(), "--user", "teacher", "--verbose"},
          log);
    } else if (name == "editor") {
      processes_[name] =
          std::make_unique<Process>(TBT_EDITOR_EXE,
                                    std::vector<std::string>{"--http-port", std::to_string(port_),
                                                             "--data-dir", data_.string()},
                                    log);
    } else {
      const auto file =
          data_ / "recordings" / ("session" + std::to_string(++recordings_) + ".mcap");
      processes_[name] = std::make_unique<Process>(
          TBT_RECORDER_EXE, std::vector<std::string>{"record", "--out", file.string()}, log);
    }
  }
  bool all_up(std::chrono::seconds timeout = std::chrono::seconds(60)) {
    return api_->wait_state(
        [](const json& s) {
          return s["health"]["robot"] == true && s["health"]["interpreter"] == true &&
                 s["health"]["interpreter_ready"] == true;
        },
        timeout);
  }
  bool others_running(const std::string& killed) {
    for (auto& [name, p] : processes_) {
      if (name != killed && !p->running()) return false;
    }
    return true;
  }
  int head_top() {
    const json robot = api_->get("/api/robot").body;  // kept: the loop must not outlive it
    for (const auto& s : robot["sensors"]) {
      if (s["name"] == "s80.headTopF") return s["id"];
    }
    return -1;
  }
  // One teaching round at the playhead: touch the head, pedal, neck slider, release, acked.
  bool teach_round(double pitch) {
    const auto before = api_->state();
    const auto touches = before["touches"].get<int>(), taught = before["taught"].get<int>();
    // As a teacher does: touch once the robot has arrived (the interpreter re-tares, and takes
    // no touch, while joints move).
    const double target = before["posture"][1];
    auto still = [&](const sensor_msgs::msg::dds_::JointState_& j) {
      if (std::abs(j.position()[1] - target) >= 0.02) return false;
      for (double v : j.velocity()) {
        if (std::abs(v) > 0.1) return false;
      }
      return true;
    };
    if (!client_->joint_probe().wait(still, std::chrono::seconds(10))) {
      ADD_FAILURE() << "the robot did not reach the paused posture";
      return false;
    }
    auto touch =
        api_->post("/api/touch", {{"sensor", head_top()}, {"force", 5.0}, {"duration", 0.3}});
    if (touch.status != 200) {
      ADD_FAILURE() << "touch refused: " << touch.status << " " << touch.text;
      return false;
    }
    if (!api_->wait_state([&](const json& s) { return s["touches"] == touches + 1; },
                          std::chrono::seconds(20))) {
      ADD_FAILURE() << "the touch was not interpreted";
      return false;
    }
    if (api_->post("/api/pedal", {{"pressed", true}}).status != 200) return false;
    if (api_->post("/api/joints", {{"m01.neckP", pitch}}).status != 200) return false;
    if (api_->post("/api/pedal", {{"pressed", false}}).status != 200) return false;
    return api_->wait_state([&](const json& s) { return s["taught"] == taught + 1; },
                            std::chrono::seconds(20));
  }
  std::size_t exported_examples() {
    const auto file = data_ / "export.jsonl";
    Process p(TBT_INTERPRETER_EXE,
              {"--data-dir", data_.string(), "--user", "teacher", "--export", file.string()},
              tbt::testing::log_path("faults_export"));
    int status = -1;
    if (!p.wait_exit(std::chrono::seconds(30), &status) || status != 0) return 0;
    // A header line (format, robot, count), then one example per line.
    std::ifstream in(file);
    std::string header;
    std::getline(in, header);
    std::size_t n = 0;
    for (std::string line; std::getline(in, line);) n += !line.empty();
    EXPECT_EQ(json::parse(header)["count"].get<std::size_t>(), n);
    return n;
  }

  int port_ = 0;
  int recordings_ = 0;
  fs::path data_;
  std::map<std::string, std::unique_ptr<Process>> processes_;
  std::unique_ptr<tbt::testing::SimClient> client_;
  std::unique_ptr<tbt::testing::TopicProbe<std::remove_cvref_t<decltype(tbt::topics::kExamples)>>>
      examples_;
  std::unique_ptr<tbt::testing::EditorClient> api_;
};

TEST_F(Faults, KillEachProcessInTurnDuringATeachingSession) {
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 0.0}}).status, 200);
  ASSERT_EQ(api_->post("/api/keyframes", {{"time", 2.0}}).status, 200);
  ASSERT_TRUE(teach_round(0.3)) << api_->state().dump();
  ASSERT_EQ(api_->post("/api/save", {{"name", "session"}}).status, 200);
  int taught = 1;
  const int neck = 1;  // m01.neckP, robot motor order

  for (const std::string victim : {"interpreter", "editor", "recorder", "sim"}) {
    SCOPED_TRACE("kill -9 " + victim);
    const auto motion = json::parse(api_->get("/api/motion").text);
    // The robot has arrived at the editor's posture before the fault (bounded wait).
    const double target = api_->state()["posture"][neck];
    ASSERT_TRUE(client_->joint_probe().wait(
        [&](const auto& j) { return std::abs(j.position()[neck] - target) < 0.02; },
        std::chrono::seconds(10)));
    const double held = client_->joints().position()[neck];
    processes_[victim]->kill_hard();
    EXPECT_TRUE(others_running(victim)) << "the others keep running";
    std::string seen;
    if (victim == "editor") {
      // The simulator holds the last commanded posture while no editor commands it.
      double drift = 0.0;
      for (int i = 0; i < 100; ++i) {
        auto j = client_->joint_probe().wait_any(std::chrono::seconds(1));
        ASSERT_TRUE(j);
        drift = std::max(drift, std::abs(j->position()[neck] - held));
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      EXPECT_LT(drift, 0.05) << "the robot held its posture";
      seen = "robot held (neck drift " + std::to_string(drift) + " rad over ~1 s)";
    } else if (victim == "interpreter") {
      EXPECT_TRUE(
          api_->wait_state([](const json& s) { return s["health"]["interpreter"] == false; },
                           std::chrono::seconds(15)));
      seen = "editor reported the interpreter lost";
    } else if (victim == "sim") {
      // And the interpreter says its skin has no frames: its "ready" must come from the new
      // simulator's frames, or the next touch could come before it sees them.
      EXPECT_TRUE(api_->wait_state(
          [](const json& s) {
            return s["health"]["robot"] == false && s["health"]["interpreter_ready"] == false;
          },
          std::chrono::seconds(15)));
      seen = "editor reported the robot lost, the interpreter its skin silent";
    } else {
      seen = "nothing else noticed";
    }
    start(victim);
    if (victim == "editor") {
      api_ = std::make_unique<tbt::testing::EditorClient>(port_);
      ASSERT_TRUE(api_->wait_up());
      EXPECT_EQ(json::parse(api_->get("/api/motion").text)["keyframes"], motion["keyframes"])
          << "the autosaved motion came back";
    }
    if (victim == "sim") {
      ASSERT_TRUE(client_->wait_ready()) << "our own client re-discovers the restarted simulator";
    }
    ASSERT_TRUE(all_up()) << "re-discovered: " << api_->state().dump();
    EXPECT_EQ(json::parse(api_->get("/api/motion").text)["keyframes"], motion["keyframes"])
        << "the motion is kept";
    // The loop works again: teach one more at another instant.
    ASSERT_EQ(api_->post("/api/seek", {{"time", 0.5 + 0.25 * taught}}).status, 200);
    ASSERT_TRUE(teach_round(0.3)) << api_->state().dump();
    ++taught;
    std::fprintf(
        stderr, "FAULT | kill -9 %s | %s; restarted, re-discovered, taught again | lost: nothing\n",
        victim.c_str(), seen.c_str());
  }
  // No acknowledged example lost (the editor's counter restarts with it, so count the rounds).
  EXPECT_EQ(exported_examples(), static_cast<std::size_t>(taught));
  // The saved motion is intact.
  ASSERT_EQ(api_->post("/api/load", {{"name", "session"}}).status, 200);
  // Every recording opens (the killed one is cut short, the others complete once stopped).
  processes_["recorder"]->stop();
  int files = 0;
  for (const auto& f : fs::directory_iterator(data_ / "recordings")) {
    auto r = tbt::mcap::scan(f.path());
    EXPECT_TRUE(r) << f.path() << ": " << (r ? "" : r.error().message);
    if (r) {
      EXPECT_GT(r->messages, 0U) << f.path();
    }
    ++files;
  }
  EXPECT_EQ(files, 2);
}

}  // namespace

namespace {

// A process that ignores SIGTERM is a hang: stop() says which, what each thread was doing (a
// backtrace where gdb is installed) and how its log ends, before SIGKILL, so a hang seen once in
// a long run can be found from that run's output alone.
TEST(ProcessStop, AProcessThatIgnoresSigtermIsDescribedBeforeItIsKilled) {
  const std::string log = tbt::testing::log_path("ignores_sigterm");
  std::filesystem::remove(log);
  Process p("/bin/sh", {"-c", "trap '' TERM; echo 'about to hang'; while :; do sleep 1; done"},
            log);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  auto log_text = [&] {
    std::ifstream in(log);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  while (log_text().find("about to hang") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // polled, bounded by deadline
  ASSERT_NE(log_text().find("about to hang"), std::string::npos) << "the shell did not start";
  ::testing::internal::CaptureStderr();
  const int status = p.stop(std::chrono::milliseconds(300));
  const std::string said = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(status, -SIGKILL);
  EXPECT_NE(said.find("/bin/sh (pid " + std::to_string(p.pid()) + ") did not exit within 0.3 s"),
            std::string::npos)
      << said;
  EXPECT_NE(said.find("thread " + std::to_string(p.pid()) + ": state"), std::string::npos) << said;
  EXPECT_NE(said.find("about to hang"), std::string::npos) << "the log's tail: " << said;
  if (::access("/usr/bin/gdb", X_OK) == 0) {
    EXPECT_NE(said.find("#0 "), std::string::npos) << "no backtrace: " << said;
  }
}

}  // namespace
