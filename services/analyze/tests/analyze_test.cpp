// tbt-analyze as a process: a small examples database and a small MCAP recording with a known
// structure in, the files and their numbers checked; bad inputs give a message and exit 1 (2 for
// usage errors), never a crash.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "analyze.hpp"
#include "inputs.hpp"
#include "tbt/analysis/pca.hpp"
#include "tbt/analysis/table.hpp"
#include "tbt/examples/database.hpp"
#include "tbt/mcap/mcap.hpp"
#include "tbt/robot/description.hpp"
#include "tbt_msgs.h"
#include "tbt_msgsPubSubTypes.h"

namespace {

namespace fs = std::filesystem;
namespace msg = tbt_msgs::msg::dds_;
constexpr double kDeg = std::numbers::pi / 180.0;

std::string read(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Outcome {
  int code = -1;
  std::string output;  // stdout and stderr
};

// Runs the tool with `args` (each single-quoted for the shell), output captured in a file.
Outcome run_tool(const std::vector<std::string>& args, const fs::path& scratch) {
  std::string command = std::string("'") + TBT_ANALYZE_EXE + "'";
  for (const std::string& a : args) command += " '" + a + "'";
  const fs::path log = scratch / "tool.log";
  command += " > '" + log.string() + "' 2>&1";
  const int status = std::system(command.c_str());
  Outcome o;
  o.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  o.output = read(log);
  return o;
}

class AnalyzeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(::testing::TempDir()) /
           ("tbt_analyze_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    auto robot = tbt::robot::Description::load(TBT_DEFAULT_ROBOT);
    ASSERT_TRUE(robot.has_value()) << robot.error().message;
    robot_ = std::make_unique<tbt::robot::Description>(std::move(*robot));
    n_ = robot_->sensor_count();
    m_ = robot_->motor_count();
    ASSERT_GT(n_, 10u);
    ASSERT_GT(m_, 6u);
  }
  // TBT_ANALYZE_TEST_KEEP=1 leaves the inputs and outputs for a look.
  void TearDown() override {
    if (std::getenv("TBT_ANALYZE_TEST_KEEP") == nullptr) fs::remove_all(dir_);
  }

  // Three kinds of touch, 10 of each: sensor 3 always with motor 5 turning +10 degrees; sensor 7
  // with motor i % 3 at +10; sensor 9 with motor i % 3 at -10. So sensor 3 determines motor 5,
  // and nothing else is that tight. User "bob" taught one example only.
  fs::path make_database() {
    const fs::path file = dir_ / "examples.db";
    tbt::examples::RobotInfo info{robot_->name(), robot_->fingerprint(), m_, n_, m_ + 2};
    auto db = tbt::examples::Database::open(file, info);
    EXPECT_TRUE(db.has_value()) << db.error().message;
    if (!db) return file;
    std::vector<double> posture(m_, 0.0);
    for (int i = 0; i < 31; ++i) {
      tbt::examples::Record r;
      r.episode = static_cast<std::uint64_t>(i + 1);
      r.user = i == 30 ? "bob" : "alice";
      r.time = 1.7e9 + 20.0 * i;
      r.touch.assign(n_, 0.0f);
      r.shown.assign(m_, 0.0);
      const int kind = i % 3;
      if (kind == 0) {
        r.touch[3] = 0.8f;
        r.shown[5] = 10.0 * kDeg;
      } else {
        r.touch[kind == 1 ? 7 : 9] = 0.6f;
        r.shown[static_cast<std::size_t>((i / 3) % 3)] = (kind == 1 ? 10.0 : -10.0) * kDeg;
      }
      // Small noise below the 5 degree threshold, so the changes are not exactly rank 3.
      for (std::size_t k = 0; k < m_; ++k) r.shown[k] += 0.3 * kDeg * std::sin(1.7 * i + k);
      r.context = posture;
      r.context.push_back(0.0);
      r.context.push_back(0.0);
      for (std::size_t k = 0; k < m_; ++k) posture[k] += r.shown[k];
      r.stored = r.shown;
      r.prediction_before.assign(m_, 0.0);
      r.motion = "walk";
      r.keyframe = i % 4;
      auto id = (*db)->insert(r);
      EXPECT_TRUE(id.has_value()) << id.error().message;
    }
    return file;
  }

  fs::path dir_;
  std::unique_ptr<tbt::robot::Description> robot_;
  std::size_t n_ = 0, m_ = 0;
};

TEST_F(AnalyzeTest, DatabaseGivesEveryTableAndFigure) {
  const fs::path db = make_database();
  const fs::path out = dir_ / "out";
  const Outcome o =
      run_tool({"--db", db.string(), "--out", out.string(), "--alphas", "0,0.5,1"}, dir_);
  ASSERT_EQ(o.code, 0) << o.output;
  for (const char* f : {"index.md",
                        "table_I_reconstruction.csv",
                        "table_I_reconstruction.md",
                        "table_1_gini.csv",
                        "table_1_gini.md",
                        "alice/mi_sensor_motor.csv",
                        "alice/mi_sensor_motor.svg",
                        "alice/mi_motor_motor.csv",
                        "alice/mi_motor_motor.svg",
                        "alice/table_I_reconstruction.csv",
                        "alice/table_I_reconstruction.md",
                        "alice/table_1_gini.csv",
                        "alice/table_1_gini.md",
                        "alice/elastic_net_alpha.csv",
                        "alice/elastic_net_gini.svg",
                        "alice/elastic_net_error.svg",
                        "alice/keyframe_projection_gamma.csv",
                        "alice/keyframe_projection_gini.svg",
                        "alice/keyframe_projection_error.svg",
                        "bob/table_1_gini.csv"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  // A database has no touch times: no curve, and the index says why.
  EXPECT_FALSE(fs::exists(out / "alice/learning_curve.csv"));
  const std::string index = read(out / "index.md");
  EXPECT_NE(index.find("needs a recording"), std::string::npos) << index;
  EXPECT_NE(index.find("alice/mi_sensor_motor.svg"), std::string::npos);
  // Bob's single example: no one-step predictor, said so rather than failing.
  EXPECT_NE(index.find("bob: elastic-net sweep"), std::string::npos) << index;

  // Sensor 3 x motor 5 is the largest mutual information of the table.
  auto mi = tbt::analysis::parse_csv(read(out / "alice/mi_sensor_motor.csv"));
  ASSERT_TRUE(mi.has_value()) << mi.error().message;
  ASSERT_EQ(mi->header().size(), n_ + 1);
  ASSERT_EQ(mi->rows().size(), m_);
  EXPECT_EQ(mi->header()[4], robot_->sensors()[3].name);
  EXPECT_EQ(mi->rows()[5][0], robot_->motor_joint(5).name);
  const double target = std::stod(mi->rows()[5][4]);
  EXPECT_GT(target, 0.9);
  for (std::size_t r = 0; r < m_; ++r) {
    for (std::size_t c = 1; c <= n_; ++c) {
      if (r == 5 && c == 4) continue;
      EXPECT_LT(std::stod(mi->rows()[r][c]), target) << "motor " << r << " sensor " << c - 1;
    }
  }

  // Table I: one row per q = 1..m, columns q, P.E., A.E., P.P.
  auto table = tbt::analysis::parse_csv(read(out / "alice/table_I_reconstruction.csv"));
  ASSERT_TRUE(table.has_value());
  EXPECT_EQ(table->rows().size(), m_);
  EXPECT_EQ(table->header(), (std::vector<std::string>{"q", "P.E.", "A.E.", "P.P."}));
  // The changes are nearly rank 4 (motors 0, 1, 2, 5): A.E. from q = 4 is the noise only, < 1 deg.
  EXPECT_LT(std::stod(table->rows()[3][2]), 1.0);
  EXPECT_GT(std::stod(table->rows()[0][2]), 1.0);

  auto alpha = tbt::analysis::parse_csv(read(out / "alice/elastic_net_alpha.csv"));
  ASSERT_TRUE(alpha.has_value());
  EXPECT_EQ(alpha->rows().size(), 3u);
  auto gamma = tbt::analysis::parse_csv(read(out / "alice/keyframe_projection_gamma.csv"));
  ASSERT_TRUE(gamma.has_value());
  EXPECT_EQ(gamma->rows().size(), 9u);  // the default grid
  auto gini = tbt::analysis::parse_csv(read(out / "table_1_gini.csv"));
  ASSERT_TRUE(gini.has_value());
  EXPECT_EQ(gini->header().size(), 3u);  // quantity, alice, bob
}

TEST_F(AnalyzeTest, UserSelection) {
  const fs::path db = make_database();
  const fs::path out = dir_ / "out";
  Outcome o = run_tool({"--db", db.string(), "--out", out.string(), "--user", "bob"}, dir_);
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_TRUE(fs::exists(out / "bob/mi_sensor_motor.csv"));
  EXPECT_FALSE(fs::exists(out / "alice"));
  o = run_tool({"--db", db.string(), "--out", out.string(), "--user", "carol"}, dir_);
  EXPECT_EQ(o.code, 1);
  EXPECT_NE(o.output.find("no examples for user 'carol'"), std::string::npos) << o.output;
}

// What the interpreter does not use is not analysed: a disabled example (bob's only one) and a
// deleted one are left out, and the index says how many disabled ones.
TEST_F(AnalyzeTest, DisabledAndDeletedExamplesAreLeftOut) {
  const fs::path db = make_database();
  {
    tbt::examples::RobotInfo info{robot_->name(), robot_->fingerprint(), m_, n_, m_ + 2};
    auto d = tbt::examples::Database::open(db, info);
    ASSERT_TRUE(d.has_value()) << d.error().message;
    ASSERT_TRUE((*d)->set_state(31, tbt::examples::ExampleState::kDisabled).value().has_value());
    ASSERT_TRUE((*d)->remove(1).value().has_value());
  }
  const fs::path out = dir_ / "out";
  Outcome o = run_tool({"--db", db.string(), "--out", out.string(), "--user", "bob"}, dir_);
  EXPECT_EQ(o.code, 1);
  EXPECT_NE(o.output.find("no examples for user 'bob'"), std::string::npos) << o.output;
  o = run_tool({"--db", db.string(), "--out", out.string()}, dir_);
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_FALSE(fs::exists(out / "bob")) << "bob's disabled example is not analysed";
  const std::string index = read(out / "index.md");
  EXPECT_NE(index.find("1 disabled examples left out"), std::string::npos) << index;
}

TEST_F(AnalyzeTest, BadInputsAreMessagesNotCrashes) {
  const fs::path db = make_database();
  const fs::path out = (dir_ / "out").string();
  const fs::path text = dir_ / "notes.txt";
  std::ofstream(text) << "this is neither a database nor a recording\n";
  const fs::path empty = dir_ / "empty.db";
  std::ofstream(empty).close();
  struct Case {
    std::vector<std::string> args;
    int code;
    std::string message;
  };
  // Exit 1: a run-time failure (a file missing or not what it should be); 2: a bad command line,
  // option values included (the same in every TbT program).
  const std::vector<Case> cases = {
      {{"--db", (dir_ / "missing.db").string(), "--out", out}, 1, "no such file"},
      {{"--recording", (dir_ / "missing.mcap").string(), "--out", out}, 1, "no such file"},
      {{"--db", text.string(), "--out", out}, 1, "notes.txt"},
      {{"--db", empty.string(), "--out", out}, 1, "empty"},
      {{"--recording", text.string(), "--out", out}, 1, "not an MCAP file"},
      {{"--recording", db.string(), "--out", out}, 1, "not an MCAP file"},
      {{"--db", db.string(), "--out", out, "--alphas", "0,2"}, 2, "--alphas"},
      {{"--db", db.string(), "--out", out, "--gammas", "x"}, 2, "--gammas"},
      {{"--db", db.string(), "--out", out, "--window", "0"}, 2, "--window"},
      {{"--db", db.string(), "--out", out, "--robot", (dir_ / "nowhere").string()}, 1, "nowhere"},
      {{}, 2, "usage"},
      {{"--db", db.string()}, 2, "--out"},
      {{"--db", db.string(), "--recording", db.string(), "--out", out}, 2, "exactly one"},
      {{"--db", db.string(), "--out", out, "--frobnicate"}, 2, "--frobnicate"},
  };
  for (const Case& c : cases) {
    const Outcome o = run_tool(c.args, dir_);
    std::string line;
    for (const auto& a : c.args) line += a + " ";
    EXPECT_EQ(o.code, c.code) << line << "\n" << o.output;
    EXPECT_NE(o.output.find(c.message), std::string::npos) << line << "\n" << o.output;
    EXPECT_NE(o.output.find("tbt-analyze: "), std::string::npos) << line;
  }
  // The text file was not turned into a database.
  EXPECT_EQ(read(text), "this is neither a database nor a recording\n");
}

template <class PubSub, class Sample>
std::vector<std::uint8_t> serialize(Sample& sample) {
  PubSub ps;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(ps.getSerializedSizeProvider(&sample)());
  EXPECT_TRUE(ps.serialize(&sample, &payload));
  return {payload.data, payload.data + payload.length};
}

void set_stamp(std_msgs::msg::dds_::Header_& header, double t) {
  header.stamp().sec(static_cast<std::int32_t>(std::floor(t)));
  header.stamp().nanosec(static_cast<std::uint32_t>((t - std::floor(t)) * 1e9));
}

TEST_F(AnalyzeTest, RecordingGivesTheLearningCurve) {
  const fs::path file = dir_ / "session.mcap";
  {
    auto w = tbt::mcap::Writer::open(file);
    ASSERT_TRUE(w.has_value()) << w.error().message;
    auto& writer = **w;
    const auto ex_schema = writer.add_schema("tbt_msgs::msg::dds_::TeachingExample_", "omgidl", "");
    const auto in_schema = writer.add_schema("tbt_msgs::msg::dds_::Interpretation_", "omgidl", "");
    const auto mo_schema = writer.add_schema("tbt_msgs::msg::dds_::Motion_", "omgidl", "");
    const auto examples = writer.add_channel(ex_schema, "rt/tbt/examples", "cdr");
    const auto interpretations = writer.add_channel(in_schema, "rt/tbt/interpretation", "cdr");
    const auto motions = writer.add_channel(mo_schema, "rt/tbt/motion", "cdr");
    std::uint32_t seq = 0;
    auto put = [&](std::uint16_t channel, double t, const std::vector<std::uint8_t>& bytes) {
      const auto ns = static_cast<std::uint64_t>(t * 1e9);
      ASSERT_TRUE(writer.write(channel, seq++, ns, ns, bytes).has_value());
    };
    // A motion with two keyframes on two motors, before anything is taught.
    msg::Motion_ motion;
    set_stamp(motion.header(), 1000.0);
    motion.name("walk");
    motion.joint_names({robot_->motor_joint(0).name, robot_->motor_joint(5).name});
    msg::Keyframe_ k0, k1;
    k0.time(0.0);
    k0.position({0.1, 0.2});
    k1.time(1.0);
    k1.position({0.3, -0.1});
    motion.keyframes({k0, k1});
    put(motions, 1000.0, serialize<msg::Motion_PubSubType>(motion));
    // Ten touches (each a provisional then a final interpretation), teachings after touches
    // 0, 1, 2 and 5 (one republished: the same id twice counts once).
    const std::vector<int> taught_after = {0, 1, 2, 5};
    std::uint64_t id = 0;
    for (int j = 0; j < 10; ++j) {
      const double t = 1001.0 + 10.0 * j;
      for (bool final : {false, true}) {
        msg::Interpretation_ in;
        set_stamp(in.header(), t + (final ? 1.0 : 0.0));
        in.episode_id(static_cast<std::uint64_t>(j + 1));
        in.is_final(final);
        in.touch(std::vector<float>(n_, 0.0f));
        in.change(std::vector<double>(m_, 0.0));
        auto bytes = serialize<msg::Interpretation_PubSubType>(in);
        // The first touches recorded before IDL 7: without its two (empty) sequences' lengths.
        if (j < 4) bytes.resize(bytes.size() - 8);
        put(interpretations, t + (final ? 1.0 : 0.0), bytes);
      }
      if (std::find(taught_after.begin(), taught_after.end(), j) == taught_after.end()) continue;
      msg::TeachingExample_ ex;
      set_stamp(ex.header(), t + 3.0);
      ex.id(++id);
      ex.episode_id(static_cast<std::uint64_t>(j + 1));
      ex.user("alice");
      std::vector<float> touch(n_, 0.0f);
      touch[static_cast<std::size_t>(j)] = 0.7f;
      ex.touch(touch);
      std::vector<double> context(m_ + 2, 0.0), shown(m_, 0.0);
      shown[static_cast<std::size_t>(j % 3)] = 8.0 * kDeg;
      ex.context_values(context);
      ex.shown_change(shown);
      ex.stored_change(shown);
      ex.prediction_before(std::vector<double>(m_, 0.0));
      ex.motion("walk");
      ex.keyframe(j % 2);
      const auto bytes = serialize<msg::TeachingExample_PubSubType>(ex);
      put(examples, t + 3.0, bytes);
      if (j == 2) put(examples, t + 3.5, bytes);
    }
    ASSERT_TRUE(writer.close().has_value());
  }
  const fs::path out = dir_ / "out";
  const Outcome o =
      run_tool({"--recording", file.string(), "--out", out.string(), "--window", "30"}, dir_);
  ASSERT_EQ(o.code, 0) << o.output;
  auto curve = tbt::analysis::parse_csv(read(out / "alice/learning_curve.csv"));
  ASSERT_TRUE(curve.has_value());
  ASSERT_EQ(curve->rows().size(), 10u);  // one row per touch
  const auto& header = curve->header();
  const auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  ASSERT_LT(col("taught"), header.size());
  ASSERT_LT(col("touches"), header.size());
  EXPECT_EQ(curve->rows().back()[col("touches")], "10");
  EXPECT_EQ(curve->rows().back()[col("taught")], "4");
  EXPECT_EQ(curve->rows()[2][col("taught")], "3");
  EXPECT_TRUE(fs::exists(out / "alice/learning_curve.svg"));
  EXPECT_TRUE(fs::exists(out / "alice/keyframe_projection_gamma.csv"));
  EXPECT_NE(read(out / "index.md").find("rt/tbt/motion"), std::string::npos);
}

// A recording whose example holds a NaN, or whose interpretation does not decode (a bool byte of
// 2, which Fast CDR refuses by throwing), is refused with where the message is and what is wrong:
// no analysis is made of values the interpreter would never have stored.
TEST_F(AnalyzeTest, ARecordedMessageThatDoesNotDecodeOrHoldsNaNIsRefusedSayingWhere) {
  msg::TeachingExample_ ex;
  ex.id(1);
  ex.user("alice");
  ex.touch(std::vector<float>(n_, 0.0f));
  ex.context_values(std::vector<double>(m_ + 2, 0.0));
  std::vector<double> shown(m_, 0.0);
  shown[1] = std::numeric_limits<double>::quiet_NaN();
  ex.shown_change(shown);
  ex.stored_change(std::vector<double>(m_, 0.0));
  msg::Interpretation_ in;
  in.is_final(true);
  auto bool_true = serialize<msg::Interpretation_PubSubType>(in);
  in.is_final(false);
  const auto bool_false = serialize<msg::Interpretation_PubSubType>(in);
  ASSERT_EQ(bool_true.size(), bool_false.size());
  std::size_t at = 0;
  while (at < bool_true.size() && bool_true[at] == bool_false[at]) ++at;
  ASSERT_LT(at, bool_true.size());
  bool_true[at] = 2;
  struct Case {
    std::string topic, type;
    std::vector<std::uint8_t> bytes;
    std::string why;
  };
  const std::vector<Case> cases = {
      {"rt/tbt/examples", "TeachingExample_", serialize<msg::TeachingExample_PubSubType>(ex),
       "shown_change[1] is not finite"},
      {"rt/tbt/interpretation", "Interpretation_", bool_true, "does not decode"},
  };
  for (const Case& c : cases) {
    const fs::path file = dir_ / "bad.mcap";
    {
      auto w = tbt::mcap::Writer::open(file);
      ASSERT_TRUE(w.has_value()) << w.error().message;
      const auto schema = (*w)->add_schema("tbt_msgs::msg::dds_::" + c.type, "omgidl", "");
      const auto channel = (*w)->add_channel(schema, c.topic, "cdr");
      ASSERT_TRUE((*w)->write(channel, 0, 1'000'000'000, 1'000'000'000, c.bytes).has_value());
      ASSERT_TRUE((*w)->close().has_value());
    }
    const Outcome o =
        run_tool({"--recording", file.string(), "--out", (dir_ / "out").string()}, dir_);
    EXPECT_EQ(o.code, 1) << o.output;
    EXPECT_NE(o.output.find("the message on " + c.topic + " in the chunk at offset"),
              std::string::npos)
        << o.output;
    EXPECT_NE(o.output.find(c.why), std::string::npos) << o.output;
  }
}

// A recording made mid-session, with two users: it starts with the interpreter republishing the
// 61 examples alice taught before it (stamped then, received now); alice then touches six times
// (the first not taught, two taught), and bob, at the editor from t = 1060, four times (one
// taught). Each user has a motion of their own. `chunk` is the MCAP chunk size.
fs::path write_two_user_recording(const fs::path& file, std::size_t n, std::size_t m,
                                  const tbt::robot::Description& robot, std::size_t chunk) {
  auto w = tbt::mcap::Writer::open(file, {tbt::mcap::Compression::kZstd, chunk, "", "test"});
  EXPECT_TRUE(w.has_value());
  if (!w) return file;
  auto& writer = **w;
  const auto channel = [&](const std::string& type, const std::string& topic) {
    return writer.add_channel(writer.add_schema("tbt_msgs::msg::dds_::" + type, "omgidl", ""),
                              topic, "cdr");
  };
  const auto examples = channel("TeachingExample_", "rt/tbt/examples");
  const auto interpretations = channel("Interpretation_", "rt/tbt/interpretation");
  const auto motions = channel("Motion_", "rt/tbt/motion");
  const auto editor = channel("EditorState_", "rt/tbt/editor_state");
  std::uint32_t seq = 0;
  auto put = [&](std::uint16_t c, double log_time, const std::vector<std::uint8_t>& bytes) {
    const auto ns = static_cast<std::uint64_t>(log_time * 1e9);
    EXPECT_TRUE(writer.write(c, seq++, ns, ns, bytes).has_value());
  };
  auto editor_state = [&](double t, const std::string& user) {
    msg::EditorState_ s;
    set_stamp(s.header(), t);
    s.user(user);
    put(editor, t, serialize<msg::EditorState_PubSubType>(s));
  };
  auto motion = [&](double t, const std::string& name, double value) {
    msg::Motion_ mo;
    set_stamp(mo.header(), t);
    mo.name(name);
    mo.joint_names({robot.motor_joint(0).name});
    msg::Keyframe_ k;
    k.position({value});
    mo.keyframes({k});
    put(motions, t, serialize<msg::Motion_PubSubType>(mo));
  };
  std::uint64_t id = 0;
  auto example = [&](double stamp, double log_time, const std::string& user, std::uint64_t episode,
                     std::size_t sensor) {
    msg::TeachingExample_ ex;
    set_stamp(ex.header(), stamp);
    ex.id(++id);
    ex.episode_id(episode);
    ex.user(user);
    std::vector<float> touch(n, 0.0f);
    touch[sensor % n] = 0.7f;
    ex.touch(touch);
    std::vector<double> shown(m, 0.0);
    shown[sensor % m] = 8.0 * kDeg;
    ex.context_values(std::vector<double>(m + 2, 0.0));
    ex.shown_change(shown);
    ex.stored_change(shown);
    ex.prediction_before(std::vector<double>(m, 0.0));
    ex.motion(user + "_walk");
    ex.keyframe(0);
    put(examples, log_time, serialize<msg::TeachingExample_PubSubType>(ex));
  };
  auto touch = [&](double t, std::uint64_t episode) {
    msg::Interpretation_ in;
    set_stamp(in.header(), t);
    in.episode_id(episode);
    in.is_final(true);
    in.touch(std::vector<float>(n, 0.0f));
    in.change(std::vector<double>(m, 0.0));
    put(interpretations, t, serialize<msg::Interpretation_PubSubType>(in));
  };
  editor_state(1000.0, "alice");
  for (int i = 0; i < 61; ++i) example(100.0 + i, 1000.0, "alice", 5000 + i, i);
  motion(1000.5, "alice_walk", 0.25);
  for (int j = 0; j < 10; ++j) {
    const double t = 1001.0 + 10.0 * j;
    if (j == 6) {
      editor_state(1060.0, "bob");
      motion(1060.5, "bob_walk", -0.5);
    }
    touch(t, static_cast<std::uint64_t>(j + 1));
    if (j == 1 || j == 3) example(t + 3.0, t + 3.0, "alice", j + 1, j);
    if (j == 7) example(t + 3.0, t + 3.0, "bob", j + 1, j);
  }
  EXPECT_TRUE(writer.close().has_value());
  return file;
}

// Before, alice's curve started at 61 taught (her history, republished when the recording
// started, went to her first touch) and both curves counted all ten touches.
TEST_F(AnalyzeTest, TheLearningCurveCountsTheRecordingsTouchesAndTeachingsPerUser) {
  const fs::path file =
      write_two_user_recording(dir_ / "session.mcap", n_, m_, *robot_, std::size_t{1} << 20);
  const fs::path out = dir_ / "out";
  const Outcome o = run_tool({"--recording", file.string(), "--out", out.string()}, dir_);
  ASSERT_EQ(o.code, 0) << o.output;
  auto alice = tbt::analysis::parse_csv(read(out / "alice/learning_curve.csv"));
  auto bob = tbt::analysis::parse_csv(read(out / "bob/learning_curve.csv"));
  ASSERT_TRUE(alice && bob);
  const auto col = [](const tbt::analysis::Table& t, const std::string& name) {
    const auto& h = t.header();
    return static_cast<std::size_t>(std::find(h.begin(), h.end(), name) - h.begin());
  };
  ASSERT_EQ(alice->rows().size(), 6u) << "alice's six touches";
  EXPECT_EQ(alice->rows()[0][col(*alice, "taught")], "0");
  EXPECT_EQ(alice->rows()[1][col(*alice, "taught")], "1");
  EXPECT_EQ(alice->rows()[5][col(*alice, "taught")], "2");
  EXPECT_EQ(alice->rows()[5][col(*alice, "taught_fraction")], "1");
  ASSERT_EQ(bob->rows().size(), 4u) << "bob's four touches";
  EXPECT_EQ(bob->rows()[0][col(*bob, "taught")], "0");
  EXPECT_EQ(bob->rows()[3][col(*bob, "taught")], "1");
  const std::string index = read(out / "index.md");
  EXPECT_NE(index.find("alice: learning curve: 6 touches (0 of no known user, counted for every "
                       "user), 2 teachings; left out: 61 taught before the recording, 0 before "
                       "the user's first touch in it"),
            std::string::npos)
      << index;
}

// One chunk of the recording with its length damaged: the rest is read through the chunk index,
// and the tool says what was skipped.
TEST_F(AnalyzeTest, ARecordingWithADamagedChunkIsAnalysedFromTheRestWithAWarning) {
  const fs::path file = write_two_user_recording(dir_ / "session.mcap", n_, m_, *robot_, 4096);
  std::vector<std::uint64_t> chunks;
  ASSERT_TRUE(tbt::mcap::scan(file, [&](const tbt::mcap::MessageView& m) {
    if (chunks.empty() || chunks.back() != m.offset) chunks.push_back(m.offset);
  }));
  ASSERT_GE(chunks.size(), 3u);
  {
    std::fstream f(file, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(static_cast<std::streamoff>(chunks[1] + 1));
    const char huge[8] = {0, 0, 0, 0, 0, 1, 0, 0};
    f.write(huge, 8);
  }
  const fs::path out = dir_ / "out";
  const Outcome o = run_tool({"--recording", file.string(), "--out", out.string()}, dir_);
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_NE(o.output.find("the recording is damaged (1 damaged record skipped"), std::string::npos)
      << o.output;
  EXPECT_NE(o.output.find(std::to_string(chunks.size() - 1) + " of " +
                          std::to_string(chunks.size()) + " chunks read through the chunk index"),
            std::string::npos)
      << o.output;
  EXPECT_TRUE(fs::exists(out / "alice/learning_curve.csv"));
  EXPECT_NE(read(out / "index.md").find("warning: the recording is damaged"), std::string::npos);
}

// Each user's examples are projected on that user's own keyframes, not on the latest motion of
// whoever was at the editor.
TEST_F(AnalyzeTest, KeyframesComeFromTheUsersOwnMotions) {
  tbt::analyze::Dataset data;
  data.motions = {{10.0, "walk", "alice", {{0.25}}},
                  {20.0, "wave", "bob", {{-0.5}}},
                  {25.0, "walk", "", {{0.75}}},  // whose, unknown: by its name
                  {40.0, "walk", "alice", {{1.0}}}};
  std::vector<tbt::analysis::Example> alice(3);
  for (auto& e : alice) {
    e.user = "alice";
    e.motion = "walk";
  }
  alice[0].time = 5.0;   // before her first motion: its last
  alice[1].time = 22.0;  // after bob's
  alice[2].time = 30.0;  // after the unnamed one of her motion's name
  std::string note;
  const auto frames = tbt::analyze::keyframes_for(data, alice, note);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0], (std::vector<std::vector<double>>{{1.0}}));
  EXPECT_EQ(frames[1], (std::vector<std::vector<double>>{{0.25}}));
  EXPECT_EQ(frames[2], (std::vector<std::vector<double>>{{0.75}}));
  EXPECT_NE(note.find("the user's own"), std::string::npos) << note;
  std::vector<tbt::analysis::Example> carol(1);
  carol[0].user = "carol";
  carol[0].motion = "jump";
  carol[0].time = 50.0;
  carol[0].touch = {1.0};
  carol[0].change = {0.1};
  carol[0].posture = {0.0};
  carol[0].keyframe = 0;
  (void)tbt::analyze::keyframes_for(data, carol, note);
  EXPECT_NE(note.find("no rt/tbt/motion of this user"), std::string::npos) << note;
}

// The CSVs hold every digit of what was computed, the Markdown tables are rounded; Table I's
// directions are completed to a basis by default (the paper's 0 at q = m), or not (--basis span).
TEST_F(AnalyzeTest, CsvsHoldEveryDigitAndTheBasisCompletionIsAnOption) {
  const fs::path db = make_database();
  auto data = tbt::analyze::load_database(db, *robot_);
  ASSERT_TRUE(data.has_value()) << data.error().message;
  std::vector<tbt::analysis::Example> alice;
  for (const auto& e : data->examples) {
    if (e.user == "alice") alice.push_back(e);
  }
  for (const std::string basis : {"complete", "span"}) {
    SCOPED_TRACE(basis);
    const fs::path out = dir_ / ("out_" + basis);
    const Outcome o = run_tool(
        {"--db", db.string(), "--out", out.string(), "--user", "alice", "--basis", basis}, dir_);
    ASSERT_EQ(o.code, 0) << o.output;
    tbt::analysis::PcaOptions pca;
    pca.complete_basis = basis == "complete";
    const auto t = tbt::analysis::reconstruction_error_table(
        alice, tbt::analysis::postures_before_examples(alice), pca);
    ASSERT_TRUE(t.has_value());
    auto csv = tbt::analysis::parse_csv(read(out / "alice/table_I_reconstruction.csv"));
    ASSERT_TRUE(csv.has_value());
    for (std::size_t q = 0; q < m_; ++q) {
      EXPECT_EQ(std::stod(csv->rows()[q][1]),
                t->previous_examples_mean(static_cast<long>(q)) * (180.0 / std::numbers::pi))
          << q;
    }
    const std::string md = read(out / "alice/table_I_reconstruction.md");
    EXPECT_NE(md.find("| 1 | " +
                      tbt::analysis::format_number(
                          t->previous_examples_mean(0) * (180.0 / std::numbers::pi), 2) +
                      " |"),
              std::string::npos)
        << md;
    const double pe_at_m = std::stod(csv->rows()[m_ - 1][1]);
    if (basis == "complete") {
      EXPECT_LT(pe_at_m, 1e-9);
    } else {
      EXPECT_GT(pe_at_m, 0.01);
    }
    auto gini = tbt::analysis::parse_csv(read(out / "table_1_gini.csv"));
    ASSERT_TRUE(gini.has_value());
    ASSERT_EQ(gini->rows().size(), 4u);
    EXPECT_EQ(gini->rows()[3][0], "zero change vectors");
  }
  const Outcome bad =
      run_tool({"--db", db.string(), "--out", (dir_ / "x").string(), "--basis", "full"}, dir_);
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--basis"), std::string::npos) << bad.output;
}

}  // namespace
