// tbt-foxglove against tbt-sim (lock-step) on this test's own domain, through a real Foxglove
// client: client/client.mjs (@foxglove/ws-protocol's FoxgloveClient, the @foxglove decoders)
// subscribes and decodes with the schemas the server advertises, and this test compares every
// decoded sample with the same sample read from the bus here. It also checks that bad client
// messages get an error status while the server keeps serving, that client publishing is refused
// when off, and that when on every message is checked before it reaches the bus.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <sstream>
#include <thread>

#include "tbt/robot/description.hpp"
#include "tbt/testing/process.hpp"
#include "tbt/testing/sim_client.hpp"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using tbt::testing::Process;
using tbt::testing::SimClient;
using Clock = std::chrono::steady_clock;

const fs::path kClientDir = fs::path(TBT_SOURCE_ROOT) / "tests/foxglove/client";

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<Json> read_lines(const fs::path& p) {
  std::vector<Json> out;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) out.push_back(Json::parse(line));
  }
  return out;
}

// What the bus carried, as this test's own readers got it.
struct BusLog {
  std::mutex mutex;
  // By the writer's source timestamp, which messageData carries: one per sample written.
  std::map<std::uint64_t, sensor_msgs::msg::dds_::JointState_> joints;
  std::map<std::uint64_t, tbt_msgs::msg::dds_::TactileFrame_> tactile;
  std::vector<tbt_msgs::msg::dds_::JointCommand_> commands;
};

std::uint64_t source_ns(const eprosima::fastdds::dds::SampleInfo& info) {
  return static_cast<std::uint64_t>(info.source_timestamp.seconds()) * 1000000000ULL +
         info.source_timestamp.nanosec();
}

class FoxgloveProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::string(TBT_NODE).empty()) GTEST_SKIP() << "node is not installed";
    if (!fs::exists(kClientDir / "node_modules/@foxglove/ws-protocol")) {
      GTEST_SKIP() << "the client's npm packages are missing: run deploy/web_setup.sh (npm ci in "
                   << kClientDir << ")";
    }
    auto d = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
    ASSERT_TRUE(d) << d.error().message;
    robot_ = std::make_unique<tbt::robot::Description>(std::move(*d));
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    out_dir_ = fs::path(tbt::testing::log_path("foxglove_" + name_)).parent_path();
    sim_ = std::make_unique<Process>(TBT_SIM_EXE, std::vector<std::string>{"--lockstep", "--quiet"},
                                     tbt::testing::log_path("foxglove_sim_" + name_));
    sim_client_ = std::make_unique<SimClient>();
    ASSERT_TRUE(sim_client_->wait_ready()) << "tbt-sim was not discovered";
    auto& p = sim_client_->participant();
    auto j = p.make_reader(tbt::topics::kJointStates, [this](const auto& s, const auto& info) {
      std::lock_guard<std::mutex> l(bus_.mutex);
      bus_.joints[source_ns(info)] = s;
    });
    ASSERT_TRUE(j) << j.error().message;
    joints_reader_ = std::move(*j);
    auto t = p.make_reader(tbt::topics::kTactile, [this](const auto& s, const auto& info) {
      std::lock_guard<std::mutex> l(bus_.mutex);
      bus_.tactile[source_ns(info)] = s;
    });
    ASSERT_TRUE(t) << t.error().message;
    tactile_reader_ = std::move(*t);
    auto c = p.make_reader(tbt::topics::kJointCommand, [this](const auto& s, const auto&) {
      std::lock_guard<std::mutex> l(bus_.mutex);
      bus_.commands.push_back(s);
    });
    ASSERT_TRUE(c) << c.error().message;
    commands_reader_ = std::move(*c);
  }

  void TearDown() override {
    if (client_) client_->stop();
    if (foxglove_) {
      EXPECT_EQ(foxglove_->stop(), 0) << "tbt-foxglove did not stop cleanly";
    }
    joints_reader_.reset();
    tactile_reader_.reset();
    commands_reader_.reset();
    sim_client_.reset();
    if (sim_) {
      EXPECT_EQ(sim_->stop(), 0);
    }
  }

  // Starts tbt-foxglove on a free port and returns its address, read from its first line.
  std::string start_foxglove(std::vector<std::string> extra = {}) {
    const std::string log = tbt::testing::log_path("foxglove_" + name_);
    std::error_code ec;
    fs::remove(log, ec);
    std::vector<std::string> args{"--port", "0"};
    args.insert(args.end(), extra.begin(), extra.end());
    foxglove_ = std::make_unique<Process>(TBT_FOXGLOVE_EXE, args, log);
    const std::regex serving("serving \\S+ on (ws://127\\.0\\.0\\.1:[0-9]+)");
    const auto end = Clock::now() + std::chrono::seconds(20);
    while (Clock::now() < end && foxglove_->running()) {
      std::smatch m;
      const std::string text = read_text(log);
      if (std::regex_search(text, m, serving)) return m[1];
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    ADD_FAILURE() << "tbt-foxglove did not say where it serves: " << read_text(log);
    return {};
  }

  // Runs the client in `mode`; `while_running` is called until it exits (at most 60 s).
  // Returns its output lines; a client that failed fails the test with its reason.
  std::vector<Json> run_client(const std::string& url, const std::string& mode,
                               const std::string& topics,
                               const std::function<void()>& while_running = {}) {
    const fs::path out = out_dir_ / ("foxglove_client_" + name_ + ".jsonl");
    client_ = std::make_unique<Process>(
        TBT_NODE,
        std::vector<std::string>{(kClientDir / "client.mjs").string(), "--url", url, "--mode", mode,
                                 "--out", out.string(), "--topics", topics, "--samples", "20"},
        tbt::testing::log_path("foxglove_client_" + name_));
    int status = -1;
    const auto end = Clock::now() + std::chrono::seconds(70);
    bool exited = false;
    while (!exited && Clock::now() < end) {
      if (while_running) while_running();
      exited = client_->wait_exit(std::chrono::milliseconds(while_running ? 1 : 200), &status);
    }
    EXPECT_TRUE(exited) << "the client did not finish";
    auto lines = read_lines(out);
    for (const auto& l : lines) {
      if (l.contains("failed")) ADD_FAILURE() << "client: " << l["failed"].get<std::string>();
    }
    EXPECT_EQ(status, 0) << "client log: "
                         << read_text(tbt::testing::log_path("foxglove_client_" + name_));
    client_.reset();
    return lines;
  }

  std::vector<std::string> motor_names() const {
    std::vector<std::string> names;
    for (std::size_t m = 0; m < robot_->motor_count(); ++m)
      names.push_back(robot_->motor_joint(m).name);
    return names;
  }

  std::unique_ptr<tbt::robot::Description> robot_;
  std::string name_;
  fs::path out_dir_;
  std::unique_ptr<Process> sim_, foxglove_, client_;
  std::unique_ptr<SimClient> sim_client_;
  BusLog bus_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kJointStates)>>>
      joints_reader_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kTactile)>>>
      tactile_reader_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kJointCommand)>>>
      commands_reader_;
};

TEST_F(FoxgloveProcess, ClientDecodesTheBusWithTheAdvertisedSchemasAndSurvivesBadMessages) {
  const std::string url = start_foxglove();
  ASSERT_FALSE(url.empty());
  // The neck commanded away from 0, so the positions compared below are not all the start pose.
  ASSERT_TRUE(sim_client_->command({"m00.neckY"}, {0.4}));
  const auto lines = run_client(url, "stream", "rt/joint_states,rt/tbt/tactile",
                                [&] { ASSERT_TRUE(sim_client_->step(10)); });
  ASSERT_FALSE(lines.empty());

  // Every topic of the table is advertised as CDR with its IDL type; the robot's channels too.
  std::set<std::string> advertised;
  for (const auto& c : lines[0]["channels"]) {
    advertised.insert(c["topic"].get<std::string>());
    if (c["topic"].get<std::string>().rfind("rt/", 0) == 0) {
      EXPECT_EQ(c["encoding"], "cdr");
      EXPECT_EQ(c["schemaEncoding"], "omgidl");
    }
  }
  for (const char* t : {"rt/joint_states",
                        "rt/imu",
                        "rt/tbt/tactile",
                        "rt/tbt/pedal",
                        "rt/tbt/joint_command",
                        "rt/tbt/interpretation",
                        "rt/tbt/teach",
                        "rt/tbt/examples",
                        "rt/tbt/example_edit",
                        "rt/tbt/motion",
                        "rt/tbt/editor_state",
                        "rt/tbt/sim/touch",
                        "rt/tbt/sim/control",
                        "rt/tbt/diagnostics",
                        "rt/tbt/bridge/estop",
                        "rt/robot_description",
                        "rt/tbt/skin_description",
                        "/robot_description",
                        "/tbt/skin_map",
                        "/tf",
                        "/tbt/skin"}) {
    EXPECT_TRUE(advertised.count(t)) << t << " is not advertised";
  }
  EXPECT_EQ(lines[0]["info"]["metadata"]["robot"], robot_->name());

  std::lock_guard<std::mutex> l(bus_.mutex);
  int joint_samples = 0, tactile_samples = 0, refusals = 0;
  double last_neck = NAN;
  bool oversized = false, description = false, skin_map = false, tf = false;
  for (const auto& line : lines) {
    if (line.contains("refused")) ++refusals;
    if (line.contains("oversized"))
      oversized = line["oversized"]["code"] == 1009 || line["oversized"]["code"] == 1006;
    if (!line.contains("topic")) continue;
    const std::string topic = line["topic"];
    const auto timestamp = std::stoull(line["timestamp"].get<std::string>());
    if (topic == "rt/joint_states") {
      // The same sample as on the bus (by its writer's source timestamp), decoded bit for bit.
      const auto it = bus_.joints.find(timestamp);
      ASSERT_NE(it, bus_.joints.end()) << "a joint state the bus never carried, at " << timestamp;
      const auto& bus = it->second;
      EXPECT_EQ(line["stamp"]["sec"].get<std::int64_t>(), bus.header().stamp().sec());
      EXPECT_EQ(line["stamp"]["nanosec"].get<std::uint64_t>(), bus.header().stamp().nanosec());
      EXPECT_EQ(line["name"].get<std::vector<std::string>>(), bus.name());
      EXPECT_EQ(line["name"].get<std::vector<std::string>>(), motor_names());
      EXPECT_EQ(line["position"].get<std::vector<double>>(), bus.position());
      last_neck = line["position"][0].get<double>();
      ++joint_samples;
    } else if (topic == "rt/tbt/tactile") {
      const auto it = bus_.tactile.find(timestamp);
      ASSERT_NE(it, bus_.tactile.end())
          << "a tactile frame the bus never carried, at " << timestamp;
      EXPECT_EQ(std::stoull(line["seq"].get<std::string>()), it->second.seq());
      const auto decoded = line["pressure"].get<std::vector<double>>();
      ASSERT_EQ(decoded.size(), robot_->sensor_count());
      ASSERT_EQ(decoded.size(), it->second.pressure().size());
      for (std::size_t i = 0; i < decoded.size(); ++i) {
        EXPECT_EQ(static_cast<float>(decoded[i]), it->second.pressure()[i]) << "sensor " << i;
      }
      ++tactile_samples;
    } else if (topic == "/robot_description") {
      EXPECT_EQ(line["data"].get<std::string>(), read_text(robot_->urdf_path()));
      description = true;
    } else if (topic == "/tbt/skin_map") {
      ASSERT_EQ(line["sensors"].size(), robot_->sensor_count());
      for (std::size_t i = 0; i < robot_->sensor_count(); ++i) {
        EXPECT_EQ(line["sensors"][i]["name"], robot_->sensors()[i].name);
        EXPECT_EQ(line["sensors"][i]["link"], robot_->links()[robot_->sensors()[i].link].name);
      }
      skin_map = true;
    } else if (topic == "/tf") {
      // One transform per joint and world -> root: every link is a frame.
      const auto frames = line["frames"].get<std::vector<std::string>>();
      for (const auto& link : robot_->links()) {
        EXPECT_NE(std::find(frames.begin(), frames.end(), link.name), frames.end()) << link.name;
      }
      tf = true;
    }
  }
  EXPECT_GE(joint_samples, 20);
  EXPECT_GE(tactile_samples, 20);
  EXPECT_NEAR(last_neck, 0.4, 0.02) << "the commanded neck's position, seen through Foxglove";
  EXPECT_TRUE(description);
  EXPECT_TRUE(skin_map);
  EXPECT_TRUE(tf);
  EXPECT_EQ(refusals, 7) << "each bad message got its error status";
  EXPECT_TRUE(oversized) << "an oversized frame closed its connection (1009, or 1006 when reset)";
}

TEST_F(FoxgloveProcess, ClientPublishingIsRefusedWhenOff) {
  const std::string url = start_foxglove();
  ASSERT_FALSE(url.empty());
  const auto lines = run_client(url, "publish-off", "m00.neckY");
  int refusals = 0;
  for (const auto& line : lines) refusals += line.contains("refused");
  EXPECT_EQ(refusals, 2);
  // The refusal was answered after the message was handled: had it been published, it would
  // have been written before the answer.
  std::lock_guard<std::mutex> l(bus_.mutex);
  EXPECT_TRUE(bus_.commands.empty()) << "a refused message reached the bus";
}

TEST_F(FoxgloveProcess, PublishedCommandsAreCheckedAndReachTheRobot) {
  const std::string url = start_foxglove({"--allow-publish"});
  ASSERT_FALSE(url.empty());
  const auto lines = run_client(url, "publish", "m00.neckY,0.3");
  int refusals = 0;
  for (const auto& line : lines) refusals += line.contains("refused");
  EXPECT_EQ(refusals, 5);  // 4 bad messages, then the unknown op that follows the good one

  // The good command is on the bus, and only good ones are.
  const auto end = Clock::now() + std::chrono::seconds(10);
  auto seen = [&] {
    std::lock_guard<std::mutex> l(bus_.mutex);
    for (const auto& c : bus_.commands) {
      if (c.name() == std::vector<std::string>{"m00.neckY"} &&
          c.position() == std::vector<double>{0.3})
        return true;
    }
    return false;
  };
  while (!seen() && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(seen()) << "the published joint_command never reached the bus";
  {
    std::lock_guard<std::mutex> l(bus_.mutex);
    for (const auto& c : bus_.commands) {
      for (std::size_t i = 0; i < c.name().size(); ++i) {
        EXPECT_TRUE(robot_->motor_index(c.name()[i])) << c.name()[i] << " reached the bus";
        EXPECT_TRUE(std::isfinite(c.position()[i]))
            << "a position that is not finite reached the bus";
      }
    }
  }
  // The simulator takes it: the neck moves towards 0.3.
  const auto moved_until = Clock::now() + std::chrono::seconds(30);
  while (sim_client_->joints().position()[0] < 0.05 && Clock::now() < moved_until) {
    ASSERT_TRUE(sim_client_->step(20));
  }
  EXPECT_GE(sim_client_->joints().position()[0], 0.05) << "the robot did not follow the command";
}

}  // namespace
