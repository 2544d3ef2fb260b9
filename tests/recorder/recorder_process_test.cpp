// tbt-recorder as a process, against tbt-sim on the bus: record, kill -9, info, play, bad files,
// and an independent reader (@mcap/core + @foxglove/omgidl-serialization) of what it wrote.
#include <gtest/gtest.h>

#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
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

// A recorded tactile frame decoded by Fast DDS's own type support; nullopt when it does not decode.
std::optional<tmsg::TactileFrame_> tactile_frame(const tbt::mcap::MessageView& m) {
  tmsg::TactileFrame_PubSubType ps;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<std::uint32_t>(m.data.size()));
  std::memcpy(payload.data, m.data.data(), m.data.size());
  payload.length = static_cast<std::uint32_t>(m.data.size());
  tmsg::TactileFrame_ f;
  if (!ps.deserialize(&payload, &f)) return std::nullopt;
  return f;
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
  bool record(const fs::path& file, std::uint64_t written,
              const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args{"record", "--out", file.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    recorder_ = std::make_unique<Process>(TBT_RECORDER_EXE, args,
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

  // The independent reader (tests/recorder/mcap_check): its JSON for `file`, null (and a test
  // failure) when it failed.
  static constexpr const char* kNoChecker =
      "the MCAP checker's npm packages are not installed (deploy/web_setup.sh installs them)";
  static fs::path checker() { return fs::path(TBT_SOURCE_ROOT) / "tests/recorder/mcap_check"; }
  static bool checker_installed() {
    return fs::exists(checker() / "node_modules/@mcap/core") &&
           fs::exists(checker() / "node_modules/@foxglove/rosmsg2-serialization");
  }
  json check_independently(const fs::path& file) {
    const auto log = dir_ / "check.out";
    Process node("/usr/bin/env", {"node", (checker() / "check.mjs").string(), file.string()},
                 log.string());
    int status = -1;
    const bool ended = node.wait_exit(std::chrono::seconds(60), &status);
    const std::string text = slurp(log);
    EXPECT_TRUE(ended && status == 0) << text;
    if (!ended || status != 0 || text.find('{') == std::string::npos) return {};
    return json::parse(text.substr(text.find('{')));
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
    const auto decoded = tactile_frame(m);
    if (!decoded) return;
    const tmsg::TactileFrame_& f = *decoded;
    seqs.push_back(f.seq());
    pressures = f.pressure().size();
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
  if (!checker_installed()) GTEST_SKIP() << kNoChecker;
  const json j = check_independently(file);
  ASSERT_FALSE(j.is_null());
  EXPECT_EQ(j["total"].get<std::uint64_t>(), scan->messages);
  EXPECT_EQ(j["topics"]["rt/tbt/tactile"]["count"].get<std::size_t>(), seqs.size());
  EXPECT_EQ(j["topics"]["rt/tbt/tactile"]["first"]["pressure"].size(), 90U);
  EXPECT_EQ(j["topics"]["rt/tbt/tactile"]["first"]["seq"].get<std::uint64_t>(), seqs.front());
  EXPECT_EQ(j["topics"]["rt/joint_states"]["first"]["name"].size(), 22U);
}

TEST_F(RecorderProcess, AsARos2BagFoxglovesRos2DecodersReadEveryMessage) {
  const auto file = dir_ / "bag.mcap";
  ASSERT_TRUE(record(file, 1000, {"--profile", "ros2"}));
  ASSERT_EQ(recorder_->stop(), 0);
  recorder_.reset();
  auto scan = tbt::mcap::scan(file);
  ASSERT_TRUE(scan) << scan.error().message;
  EXPECT_EQ(scan->profile, "ros2");
  auto [status, out] = run({"info", file.string()}, "info");
  EXPECT_EQ(status, 0) << out;  // TbT's own tools read it too, by the ROS names
  EXPECT_NE(out.find("/tbt/tactile"), std::string::npos) << out;
  if (!checker_installed()) GTEST_SKIP() << kNoChecker;
  const json j = check_independently(file);
  ASSERT_FALSE(j.is_null());
  EXPECT_EQ(j["profile"], "ros2");
  EXPECT_EQ(j["total"].get<std::uint64_t>(), scan->messages);
  const auto& js = j["topics"]["/joint_states"];
  EXPECT_EQ(js["schema"], "sensor_msgs/msg/JointState");
  EXPECT_EQ(js["first"]["name"].size(), 22U);
  EXPECT_EQ(js["first"]["name"][0], "m00.neckY");
  EXPECT_NE(js["qos"].get<std::string>().find("reliability: 2"), std::string::npos)
      << "best effort, as rosbag2 records it";
  const auto& tactile = j["topics"]["/tbt/tactile"];
  EXPECT_EQ(tactile["schema"], "tbt_msgs/msg/TactileFrame");
  EXPECT_EQ(tactile["first"]["pressure"].size(), 90U);
  EXPECT_TRUE(tactile["first"]["header"]["stamp"].contains("nanosec"));
  EXPECT_EQ(j["topics"]["/tbt/skin_description"]["first"]["patches"].size(), 90U);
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
    const auto decoded = tactile_frame(m);
    if (!decoded) return;
    const tmsg::TactileFrame_& f = *decoded;
    recorded.insert(f.seq());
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

// The tactile frames' sequence numbers in a file, and its lost.rt/tbt/tactile metadata.
std::pair<std::vector<std::uint64_t>, std::uint64_t> tactile_seqs(const fs::path& file) {
  std::vector<std::uint64_t> seqs;
  auto scan = tbt::mcap::scan(file, [&](const tbt::mcap::MessageView& m) {
    if (m.channel->topic != "rt/tbt/tactile") return;
    const auto decoded = tactile_frame(m);
    if (!decoded) return;
    const tmsg::TactileFrame_& f = *decoded;
    seqs.push_back(f.seq());
  });
  EXPECT_TRUE(scan) << file << ": " << scan.error().message;
  if (!scan) return {};
  EXPECT_TRUE(scan->complete) << file;
  const auto& meta = scan->metadata["tbt.recorder"];
  return {seqs, meta.contains("lost.rt/tbt/tactile") ? std::stoull(meta.at("lost.rt/tbt/tactile"))
                                                     : ~0ull};
}

TEST_F(RecorderProcess, SplitsByDurationIntoWholeFilesAndDeletesTheOldestPastTheKeepLimit) {
  // A file someone else wrote in the same directory: retention must never touch it.
  const auto foreign = dir_ / "someone_elses.mcap";
  {
    auto w = tbt::mcap::Writer::open(foreign, {});
    ASSERT_TRUE(w) << w.error().message;
    ASSERT_TRUE((*w)->close());
  }
  const auto file = dir_ / "run.mcap";
  // About 275 kB a second uncompressed at tbt-sim's default rates (its CoG truth included): a
  // split a second, two kept.
  ASSERT_TRUE(
      record(file, 0, {"--split-duration", "1", "--compression", "none", "--keep", "800K"}));
  auto fifth = [&](const tmsg::Diagnostics_& d) {
    auto v = tbt::testing::diagnostics_value(d, "file");
    return d.process() == "tbt-recorder" && v && v->ends_with("run_5.mcap");
  };
  ASSERT_TRUE(diagnostics_->wait(fifth, std::chrono::seconds(60))) << "no sixth file";
  ASSERT_EQ(recorder_->stop(), 0);
  recorder_.reset();
  EXPECT_TRUE(fs::exists(foreign));
  EXPECT_FALSE(fs::exists(dir_ / "run_0.mcap")) << "the oldest is past the keep limit";
  EXPECT_FALSE(fs::exists(file)) << "split files only";
  // The newest files are whole and continue one another: every tactile frame that is not in one
  // of them is a loss the recorder counted, none fell between two files.
  std::vector<fs::path> kept;
  for (int i = 0; i < 12; ++i) {
    const auto split = dir_ / ("run_" + std::to_string(i) + ".mcap");
    if (fs::exists(split)) kept.push_back(split);
  }
  ASSERT_GE(kept.size(), 2u);
  std::uint64_t counted = 0, gaps = 0, last = 0;
  for (std::size_t k = 0; k < kept.size(); ++k) {
    auto [seqs, lost] = tactile_seqs(kept[k]);
    ASSERT_GT(seqs.size(), 20u) << kept[k];
    ASSERT_NE(lost, ~0ull) << kept[k] << " has no statistics";
    if (k > 0) counted += lost;  // the first kept file's losses may be before its first frame
    for (std::size_t i = 0; i < seqs.size(); ++i) {
      const std::uint64_t prev = i > 0 ? seqs[i - 1] : last;
      if ((i > 0 || k > 0) && seqs[i] > prev + 1) gaps += seqs[i] - prev - 1;
    }
    last = seqs.back();
  }
  EXPECT_EQ(gaps, counted) << "frames went missing between files";
}

TEST_F(RecorderProcess, RefusesToStartBelowTheFreeSpaceFloor) {
  const auto file = dir_ / "never.mcap";
  auto [status, out] = run({"record", "--out", file.string(), "--min-free", "4096T"}, "floor");
  EXPECT_EQ(status, 1) << out;
  EXPECT_NE(out.find("below the floor of"), std::string::npos) << out;
  EXPECT_NE(out.find("--min-free"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(file));
  auto [bad, text] = run({"record", "--out", file.string(), "--min-free", "lots"}, "bad_floor");
  EXPECT_EQ(bad, 2) << text;
  EXPECT_NE(text.find("--min-free 'lots'"), std::string::npos) << text;
}

TEST_F(RecorderProcess, StopsWithTheFileWholeWhenTheDiskFillsPastTheFloor) {
  // A 16 MiB file system of its own (a tmpfs in a private mount namespace): the recorder starts
  // above its 8 MiB floor, then another program fills the disk past it.
  Process probe("/usr/bin/unshare", {"-m", "true"}, (dir_ / "probe.out").string());
  int can = -1;
  ASSERT_TRUE(probe.wait_exit(std::chrono::seconds(10), &can));
  if (can != 0) GTEST_SKIP() << "no private mount namespace here (unshare -m needs root)";
  const auto mnt = dir_ / "small";
  fs::create_directories(mnt);
  const std::string rec = TBT_RECORDER_EXE;
  const std::string script =
      "set -u; mount -t tmpfs -o size=16m tmpfs '" + mnt.string() + "' || exit 77; cd '" +
      mnt.string() + "'; '" + rec +
      "' record --out x.mcap --min-free 8M --compression none & pid=$!; "
      "i=0; while [ ! -s x.mcap ] && [ $i -lt 300 ]; do sleep 0.1; i=$((i+1)); done; "
      "dd if=/dev/zero of=fill bs=1M count=9 2>/dev/null; wait $pid; echo \"rc=$?\"; '" +
      rec + "' info x.mcap; echo \"info=$?\"";
  const auto log = dir_ / "small.out";
  Process sh("/usr/bin/unshare", {"-m", "/bin/sh", "-c", script}, log.string());
  int status = -1;
  ASSERT_TRUE(sh.wait_exit(std::chrono::seconds(60), &status));
  const std::string out = slurp(log);
  if (status == 77) GTEST_SKIP() << "cannot mount a tmpfs here: " << out;
  EXPECT_NE(out.find("rc=1"), std::string::npos) << out;
  EXPECT_NE(out.find("stopped recording:"), std::string::npos) << out;
  EXPECT_NE(out.find("below the floor of 8.0 MiB"), std::string::npos) << out;
  EXPECT_NE(out.find("closed whole"), std::string::npos) << out;
  EXPECT_NE(out.find("status:    complete"), std::string::npos) << out;
  EXPECT_NE(out.find("info=0"), std::string::npos) << out;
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

// ---- Playing a file that holds bad messages (no simulator: only the test reads the bus) -----

// The bytes Fast DDS would record for `sample` (encapsulation header first).
template <class PubSub, class T>
std::vector<std::uint8_t> cdr(const T& sample) {
  PubSub ps;
  auto* data = const_cast<T*>(&sample);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(ps.getSerializedSizeProvider(data)());
  EXPECT_TRUE(ps.serialize(data, &payload));
  return {payload.data, payload.data + payload.length};
}

tmsg::Interpretation_ interpretation(std::uint64_t episode, bool is_final) {
  tmsg::Interpretation_ s;
  s.episode_id(episode);
  s.is_final(is_final);
  s.touch({0.5f, 0.25f, 0.0f});
  s.change({0.01, -0.02});
  return s;
}

tmsg::JointCommand_ command(const std::vector<std::string>& names, std::vector<double> positions) {
  tmsg::JointCommand_ c;
  c.name(names);
  c.position(std::move(positions));
  return c;
}

// Collects every sample a reader gets; waits, with a bound, for one that satisfies a condition.
template <class Spec>
class Collector {
 public:
  using Type = typename Spec::Type;
  Collector(tbt::dds::Participant& p, const Spec& spec) {
    auto r = p.make_reader(spec, [this](const Type& s, const auto&) {
      std::lock_guard<std::mutex> l(mutex_);
      all_.push_back(s);
      cv_.notify_all();
    });
    if (!r) throw std::runtime_error(r.error().message);
    reader_ = std::move(*r);
  }
  bool wait_for(const std::function<bool(const Type&)>& pred, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> l(mutex_);
    return cv_.wait_for(l, timeout, [&] { return std::any_of(all_.begin(), all_.end(), pred); });
  }
  std::vector<Type> all() {
    std::lock_guard<std::mutex> l(mutex_);
    return all_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<Type> all_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<Spec>>> reader_;
};

class RecorderPlayback : public ::testing::Test {
 protected:
  void SetUp() override {
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::path(tbt::testing::log_path("recorder_" + name_ + "_files")).replace_extension();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    tbt::dds::ParticipantOptions o;
    o.name = "tbt-test";
    auto p = tbt::dds::Participant::create(o);
    ASSERT_TRUE(p) << p.error().message;
    participant_ = std::move(*p);
  }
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
  std::unique_ptr<tbt::dds::Participant> participant_;
};

TEST_F(RecorderPlayback, PlayingAFileWithBadCdrPublishesNothingInvalid) {
  // A valid MCAP file, written by the project's own writer, whose messages include CDR that Fast
  // CDR refuses (some by throwing) and values no robot should get.
  const std::vector<std::string> joints = {"m0.joint", "m1.joint"};
  std::vector<std::uint8_t> bool_two =
      cdr<tmsg::Interpretation_PubSubType>(interpretation(2, true));
  {
    // The is_final byte is where the serialization of `false` differs from that of `true`.
    const auto as_false = cdr<tmsg::Interpretation_PubSubType>(interpretation(2, false));
    ASSERT_EQ(as_false.size(), bool_two.size());
    std::size_t at = 0;
    while (at < bool_two.size() && bool_two[at] == as_false[at]) ++at;
    ASSERT_LT(at, bool_two.size());
    bool_two[at] = 2;
  }
  auto xcdr2 = cdr<tmsg::Interpretation_PubSubType>(interpretation(3, true));
  xcdr2[1] = 0x07;  // encapsulation 00 07: XCDR2 little endian
  auto too_long = cdr<tmsg::Interpretation_PubSubType>(interpretation(4, true));
  {
    // The touch sequence's length (3), right after is_final: now longer than the message.
    const std::uint8_t three[4] = {3, 0, 0, 0};
    auto it = std::search(too_long.begin() + 4, too_long.end(), three, three + 4);
    ASSERT_NE(it, too_long.end());
    it[2] = 0xFF;
  }
  auto nan_change = interpretation(5, true);
  nan_change.change({0.01, std::numeric_limits<double>::quiet_NaN()});

  const auto file = dir_ / "bad_cdr.mcap";
  {
    auto w = tbt::mcap::Writer::open(file, {tbt::mcap::Compression::kZstd, 1 << 20, "", "test"});
    ASSERT_TRUE(w) << w.error().message;
    const auto si = (*w)->add_schema("tbt_msgs::msg::dds_::Interpretation_", "omgidl", "");
    const auto sc = (*w)->add_schema("tbt_msgs::msg::dds_::JointCommand_", "omgidl", "");
    const auto interp = (*w)->add_channel(si, "rt/tbt/interpretation", "cdr");
    const auto cmd = (*w)->add_channel(sc, "rt/tbt/joint_command", "cdr");
    std::uint64_t t = 1'000'000'000;
    std::uint32_t seq = 0;
    auto put = [&](std::uint16_t channel, const std::vector<std::uint8_t>& bytes) {
      t += 20'000'000;  // 20 ms apart: each command is taken before the next replaces it
      ASSERT_TRUE((*w)->write(channel, ++seq, t, t, bytes));
    };
    put(interp, cdr<tmsg::Interpretation_PubSubType>(interpretation(1, true)));
    put(interp, bool_two);
    put(interp, xcdr2);
    put(interp, too_long);
    put(interp, cdr<tmsg::Interpretation_PubSubType>(nan_change));
    put(cmd, cdr<tmsg::JointCommand_PubSubType>(command(joints, {0.1, 0.2})));
    put(cmd, cdr<tmsg::JointCommand_PubSubType>(
                 command(joints, {0.1, std::numeric_limits<double>::infinity()})));
    put(cmd, cdr<tmsg::JointCommand_PubSubType>(command({"m0.joint", "m0.joint"}, {0.1, 0.3})));
    put(interp, cdr<tmsg::Interpretation_PubSubType>(interpretation(6, true)));
    put(cmd, cdr<tmsg::JointCommand_PubSubType>(command(joints, {0.3, 0.4})));
    ASSERT_TRUE((*w)->close());
  }

  // info describes the file (it used to abort on such messages only when playing) and counts them.
  auto [info_status, info] = run({"info", file.string()}, "info");
  EXPECT_EQ(info_status, 3) << info;
  EXPECT_NE(info.find("invalid:   6 messages"), std::string::npos) << info;
  EXPECT_NE(info.find("rt/tbt/interpretation: 4 (the first in the chunk at offset"),
            std::string::npos)
      << info;
  EXPECT_NE(info.find("rt/tbt/joint_command: 2"), std::string::npos) << info;

  Collector interpretations(*participant_, tbt::topics::kInterpretation);
  Collector commands(*participant_, tbt::topics::kJointCommand);
  auto [status, out] = run({"play", file.string()}, "play");
  EXPECT_EQ(status, 3) << "a file with bad messages says so: " << out;
  EXPECT_NE(out.find("played 4 messages"), std::string::npos) << out;
  EXPECT_NE(out.find("holds 6 invalid messages"), std::string::npos) << out;
  EXPECT_NE(out.find("rt/tbt/interpretation: 4"), std::string::npos) << out;
  EXPECT_NE(out.find("does not decode"), std::string::npos) << "names Fast CDR's refusal: " << out;
  EXPECT_NE(out.find("rt/tbt/joint_command: 2"), std::string::npos) << out;
  EXPECT_NE(out.find("not finite"), std::string::npos) << "names the robot side's rule: " << out;

  // The valid messages after the bad ones arrive; nothing else ever does.
  ASSERT_TRUE(interpretations.wait_for([](const auto& s) { return s.episode_id() == 6; },
                                       std::chrono::seconds(10)));
  ASSERT_TRUE(commands.wait_for(
      [](const auto& c) { return c.position().size() == 2 && c.position()[0] == 0.3; },
      std::chrono::seconds(10)));
  std::vector<std::uint64_t> episodes;
  for (const auto& s : interpretations.all()) {
    episodes.push_back(s.episode_id());
    for (double c : s.change()) EXPECT_TRUE(std::isfinite(c));
  }
  EXPECT_EQ(episodes, (std::vector<std::uint64_t>{1, 6})) << "reliable: both valid ones, in order";
  for (const auto& c : commands.all()) {
    EXPECT_EQ(c.name(), joints);
    for (double p : c.position()) EXPECT_TRUE(std::isfinite(p));
  }
}

}  // namespace
