// tbt-recorder as a process, against tbt-sim on the bus: record, kill -9, info, play, bad files,
// and an independent reader (@mcap/core + @foxglove/omgidl-serialization) of what it wrote.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tbt/mcap/mcap.hpp"
#include "tbt/testing/diagnostics.hpp"
#include "tbt/testing/interpreter_helpers.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"

namespace {

namespace fs = std::filesystem;
using tbt::testing::Process;
using json = nlohmann::json;
namespace tmsg = tbt_msgs::msg::dds_;

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class RecorderProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::path(tbt::testing::log_path("recorder_" + name_ + "_files")).replace_extension();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{},
                                     tbt::testing::log_path("recorder_sim_" + name_));
    client_ = std::make_unique<tbt::testing::SimClient>();
    diagnostics_ = std::make_unique<tbt::testing::DiagnosticsProbe>(client_->participant(),
                                                                    tbt::topics::kDiagnostics);
    ASSERT_TRUE(client_->wait_ready());
  }
  void TearDown() override {
    diagnostics_.reset();
    client_.reset();
    if (recorder_) {
      recorder_->stop();
    }
    if (sim_) {
      EXPECT_EQ(sim_->stop(), 0);
    }
  }
  // Starts recording into `file` and waits (bounded) until the recorder reports `written` messages.
  bool record(const fs::path& file, std::uint64_t written) {
    recorder_ = std::make_unique<Process>(
        TBT_RECORDER_EXE, std::vector<std::string>{"record", "--out", file.string()},
        tbt::testing::log_path("recorder_" + name_));
    auto enough = [written](const tmsg::Diagnostics_& d) {
      if (d.process() != "tbt-recorder") return false;
      auto v = tbt::testing::diagnostics_value(d, "written");
      return v && std::stoull(*v) >= written;
    };
    return diagnostics_->wait(enough, std::chrono::seconds(30)).has_value();
  }
  // Runs the recorder (info/play) to its end; returns its exit status and what it printed.
  std::pair<int, std::string> run(const std::vector<std::string>& args, const std::string& tag) {
    const auto log = dir_ / (tag + ".out");
    Process p(TBT_RECORDER_EXE, args, log.string());
    int status = -999;
    EXPECT_TRUE(p.wait_exit(std::chrono::seconds(60), &status))
        << "tbt-recorder " << args[0] << " did not end";
    return {status, slurp(log)};
  }

  std::string name_;
  fs::path dir_;
  std::unique_ptr<Process> sim_, recorder_;
  std::unique_ptr<tbt::testing::SimClient> client_;
  std::unique_ptr<tbt::testing::DiagnosticsProbe> diagnostics_;
};

TEST_F(RecorderProcess, RecordsTheBusAndAnIndependentReaderDecodesEveryMessage) {
  const auto file = dir_ / "session.mcap";
  ASSERT_TRUE(record(file, 1500));
  ASSERT_EQ(recorder_->stop(), 0) << "SIGTERM closes the file cleanly";
  recorder_.reset();

  // Our reader: complete, the sensor streams are there, tactile frames decode with 90 values, and
  // the losses the recorder reported are exactly the gaps in the frames' own sequence numbers.
  std::vector<std::uint64_t> seqs;
  std::size_t pressures = 0;
  auto scan = tbt::mcap::scan(file, [&](const tbt::mcap::MessageView& m) {
    if (m.channel->topic != "rt/tbt/tactile") return;
    tmsg::TactileFrame_PubSubType ps;
    eprosima::fastrtps::rtps::SerializedPayload_t payload(
        static_cast<std::uint32_t>(m.data.size()));
    std::memcpy(payload.data, m.data.data(), m.data.size());
    payload.length = static_cast<std::uint32_t>(m.data.size());
    tmsg::TactileFrame_ f;
    if (ps.deserialize(&payload, &f)) {
      seqs.push_back(f.seq());
      pressures = f.pressure().size();
    }
  });
  ASSERT_TRUE(scan) << scan.error().message;
  EXPECT_TRUE(scan->complete);
  ASSERT_GT(seqs.size(), 100U);
  EXPECT_EQ(pressures, 90U);
  std::uint64_t gaps = 0;
  for (std::size_t i = 1; i < seqs.size(); ++i) {
    if (seqs[i] > seqs[i - 1] + 1) gaps += seqs[i] - seqs[i - 1] - 1;
  }
  ASSERT_TRUE(scan->metadata.contains("tbt.recorder"));
  EXPECT_EQ(scan->metadata.at("tbt.recorder").at("lost.rt/tbt/tactile"), std::to_string(gaps));
  std::set<std::string> topics;
  for (const auto& [id, ch] : scan->channels) topics.insert(ch.topic);
  for (const char* t : {"rt/joint_states", "rt/imu", "rt/tbt/tactile", "rt/tbt/diagnostics"})
    EXPECT_TRUE(topics.contains(t)) << t;

  auto [status, out] = run({"info", file.string()}, "info");
  EXPECT_EQ(status, 0) << out;
  EXPECT_NE(out.find("status:    complete"), std::string::npos) << out;
  EXPECT_NE(out.find("rt/tbt/tactile"), std::string::npos) << out;

  // The independent reader: @mcap/core (indexed, CRCs validated) + omgidl decoding from the file.
  const fs::path checker = fs::path(TBT_SOURCE_ROOT) / "tests/recorder/mcap_check";
  if (!fs::exists(checker / "node_modules/@mcap/core")) {
    GTEST_SKIP()
        << "the MCAP checker's npm packages are not installed (deploy/web_setup.sh installs them)";
  }
  const auto log = dir_ / "check.out";
  Process node("/usr/bin/env", {"node", (checker / "check.mjs").string(), file.string()},
               log.string());
  int node_status = -1;
  ASSERT_TRUE(node.wait_exit(std::chrono::seconds(60), &node_status));
  const std::string text = slurp(log);
  ASSERT_EQ(node_status, 0) << text;
  const json j = json::parse(text.substr(text.find('{')));
  EXPECT_EQ(j["total"].get<std::uint64_t>(), scan->messages);
  EXPECT_EQ(j["topics"]["rt/tbt/tactile"]["count"].get<std::size_t>(), seqs.size());
  EXPECT_EQ(j["topics"]["rt/tbt/tactile"]["first"]["pressure"].size(), 90U);
  EXPECT_EQ(j["topics"]["rt/tbt/tactile"]["first"]["seq"].get<std::uint64_t>(), seqs.front());
  EXPECT_EQ(j["topics"]["rt/joint_states"]["first"]["name"].size(), 22U);
}

TEST_F(RecorderProcess, KillDashNineLeavesAFileThatStillOpens) {
  const auto file = dir_ / "killed.mcap";
  ASSERT_TRUE(record(file, 3000));  // chunks close at least every second
  recorder_->kill_hard();
  recorder_.reset();
  auto scan = tbt::mcap::scan(file);
  ASSERT_TRUE(scan) << scan.error().message;
  EXPECT_FALSE(scan->complete);
  EXPECT_FALSE(scan->cut_short.empty());
  EXPECT_GT(scan->messages, 500U) << "everything up to the last complete chunk";
  auto [status, out] = run({"info", file.string()}, "info");
  EXPECT_EQ(status, 0) << out;
  EXPECT_NE(out.find("CUT SHORT"), std::string::npos) << out;
  EXPECT_NE(out.find("messages recovered"), std::string::npos) << out;
}

TEST_F(RecorderProcess, PlayPutsTheRecordingBackOnTheBus) {
  const auto file = dir_ / "replay.mcap";
  ASSERT_TRUE(record(file, 1500));
  ASSERT_EQ(recorder_->stop(), 0);
  recorder_.reset();
  std::set<std::uint64_t> recorded;
  ASSERT_TRUE(tbt::mcap::scan(file, [&](const tbt::mcap::MessageView& m) {
    if (m.channel->topic != "rt/tbt/tactile") return;
    tmsg::TactileFrame_PubSubType ps;
    eprosima::fastrtps::rtps::SerializedPayload_t payload(
        static_cast<std::uint32_t>(m.data.size()));
    std::memcpy(payload.data, m.data.data(), m.data.size());
    payload.length = static_cast<std::uint32_t>(m.data.size());
    tmsg::TactileFrame_ f;
    if (ps.deserialize(&payload, &f)) recorded.insert(f.seq());
  }));
  ASSERT_EQ(sim_->stop(), 0);  // from now on only the player publishes tactile frames
  sim_.reset();
  std::mutex m;
  std::vector<std::uint64_t> received;
  auto reader = client_->participant().make_reader(tbt::topics::kTactile,
                                                   [&](const tmsg::TactileFrame_& f, const auto&) {
                                                     std::lock_guard<std::mutex> l(m);
                                                     received.push_back(f.seq());
                                                   });
  ASSERT_TRUE(reader);
  auto [status, out] =
      run({"play", file.string(), "--rate", "4", "--topics", "rt/tbt/tactile"}, "play");
  EXPECT_EQ(status, 0) << out;
  std::lock_guard<std::mutex> l(m);
  ASSERT_GT(received.size(), recorded.size() / 2) << "best effort, but on one machine most arrive";
  for (std::size_t i = 0; i < received.size(); ++i) {
    ASSERT_TRUE(recorded.contains(received[i])) << "frame " << received[i] << " was not recorded";
    if (i > 0) {
      ASSERT_GT(received[i], received[i - 1]) << "in the recorded order";
    }
  }
}

TEST_F(RecorderProcess, BadFilesGetAClearErrorNeverACrash) {
  const auto text = dir_ / "text.mcap";
  std::ofstream(text) << "this is not a recording\n";
  for (const char* cmd : {"info", "play"}) {
    auto [status, out] = run({cmd, text.string()}, std::string("text_") + cmd);
    EXPECT_EQ(status, 1) << cmd << ": " << out;
    EXPECT_NE(out.find("not an MCAP file"), std::string::npos) << out;
  }
  // A real recording with one byte of its first chunk changed.
  const auto file = dir_ / "good.mcap";
  ASSERT_TRUE(record(file, 500));
  ASSERT_EQ(recorder_->stop(), 0);
  recorder_.reset();
  const auto bad = dir_ / "corrupt.mcap";
  fs::copy_file(file, bad);
  {
    std::fstream f(bad, std::ios::binary | std::ios::in | std::ios::out);
    f.seekg(400);
    const char c = static_cast<char>(f.get());
    f.seekp(400);
    f.put(static_cast<char>(c ^ 0x55));
  }
  auto [status, out] = run({"info", bad.string()}, "corrupt_info");
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("offset"), std::string::npos) << "says where: " << out;
  auto [missing_status, missing_out] = run({"info", (dir_ / "nothing.mcap").string()}, "missing");
  EXPECT_EQ(missing_status, 1) << missing_out;
  auto [usage_status, usage_out] = run({"play"}, "usage");
  EXPECT_EQ(usage_status, 2) << usage_out;
}

}  // namespace
