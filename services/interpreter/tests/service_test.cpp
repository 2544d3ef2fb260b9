// tbt-interpreter's Service in process, against a database of its own and a second participant
// standing in for the editor: the history published at start, an edit durable before it is
// acknowledged, a teach request it cannot honour rejected, and stop().
#include "service.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>
#include <vector>

#include "tbt/dds/time.hpp"
#include "tbt/examples/robot_info.hpp"

namespace tbt::interpreter {
namespace {

namespace fs = std::filesystem;
namespace tmsg = tbt_msgs::msg::dds_;
using namespace std::chrono_literals;

const robot::Description& robot() {
  return robot::Description::shipped();
}

// Samples of one topic as they arrive, and a bounded wait for one that matches.
template <class T>
class Inbox {
 public:
  void add(const T& sample) {
    std::lock_guard<std::mutex> l(mutex_);
    samples_.push_back(sample);
    cv_.notify_all();
  }
  bool wait_for(const std::function<bool(const T&)>& match,
                std::chrono::milliseconds timeout = 10s) {
    std::unique_lock<std::mutex> l(mutex_);
    return cv_.wait_for(l, timeout, [&] {
      for (const T& s : samples_) {
        if (match(s)) return true;
      }
      return false;
    });
  }
  std::vector<T> samples() {
    std::lock_guard<std::mutex> l(mutex_);
    return samples_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<T> samples_;
};

// Stands in for the robot (joint_states, imu and tactile frames, each from one writer of
// `participant`), on its own clock: frames 10 ms apart, written about a millisecond apart.
class FakeRobot {
 public:
  explicit FakeRobot(dds::Participant& participant) {
    tactile_ = participant.make_writer(topics::kTactile).value();
    joints_ = participant.make_writer(topics::kJointStates).value();
    imu_ = participant.make_writer(topics::kImu).value();
    for (std::size_t m = 0; m < robot().motor_count(); ++m) {
      joint_state_.name().push_back(robot().motor_joint(m).name);
      joint_state_.position().push_back(0.0);
    }
    imu_sample_.linear_acceleration().z(9.81);
    imu_sample_.orientation().w(1.0);
    frame_.pressure().assign(robot().sensor_count(), 0.0f);
    resting_ = frame_.pressure();
  }
  bool wait_matched() const {
    return tactile_->wait_for_matched(1, 10s) && joints_->wait_for_matched(1, 10s) &&
           imu_->wait_for_matched(1, 10s);
  }
  // `n` frames with `sensor` (-1: none) pressed at `pressure`.
  void frames(int n, int sensor = -1, float pressure = 0.5f) {
    for (int i = 0; i < n; ++i, ms_ += 10) {
      // Whole milliseconds: dds::to_stamp(1000.99999...) gives 1000.0, a clock that goes back.
      builtin_interfaces::msg::dds_::Time_ stamp;
      stamp.sec(static_cast<std::int32_t>(ms_ / 1000));
      stamp.nanosec(static_cast<std::uint32_t>(ms_ % 1000) * 1000000u);
      auto joints = joint_state_;
      auto imu = imu_sample_;
      joints.header().stamp(stamp);
      imu.header().stamp(stamp);
      if (forge) forge(joints, imu);
      late_.emplace_back(std::move(joints), std::move(imu));
      while (late_.size() > joint_lag) {
        joints_->write(late_.front().first);
        imu_->write(late_.front().second);
        late_.pop_front();
      }
      frame_.pressure() = resting_;
      if (sensor >= 0) frame_.pressure()[sensor] = pressure;
      frame_.header().stamp(stamp);
      frame_.seq(frame_.seq() + 1);
      tactile_->write(frame_);
      std::this_thread::sleep_for(1ms);
    }
  }
  // A press of 0.3 s on `sensor` and its release (longer than the 0.25 s hold).
  void press(int sensor) {
    frames(30, sensor);
    frames(40);
  }
  tmsg::TactileFrame_& frame() { return frame_; }
  // The posture it says it is in, and what its skin reads untouched.
  sensor_msgs::msg::dds_::JointState_& joint_state() { return joint_state_; }
  std::vector<float>& resting() { return resting_; }
  // Frames by which the joint states and IMU samples of an instant come after its tactile frame
  // (three topics delivered on their own threads, under load).
  std::size_t joint_lag = 0;
  // What the robot says of itself in each frame from now on, changed (a broken or forged
  // driver); empty: the truth.
  std::function<void(sensor_msgs::msg::dds_::JointState_&, sensor_msgs::msg::dds_::Imu_&)> forge;

 private:
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kTactile)>>> tactile_;
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kJointStates)>>> joints_;
  std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kImu)>>> imu_;
  sensor_msgs::msg::dds_::JointState_ joint_state_;
  sensor_msgs::msg::dds_::Imu_ imu_sample_;
  tmsg::TactileFrame_ frame_;
  std::vector<float> resting_;
  std::deque<std::pair<sensor_msgs::msg::dds_::JointState_, sensor_msgs::msg::dds_::Imu_>> late_;
  std::int64_t ms_ = 1000000;
};

std::optional<std::string> value_of(const tmsg::Diagnostics_& d, std::string_view key) {
  for (const auto& kv : d.values()) {
    if (kv.key() == key) return kv.value();
  }
  return std::nullopt;
}

std::uint64_t count_of(const tmsg::Diagnostics_& d, std::string_view key) {
  auto v = value_of(d, key);
  return v ? std::stoull(*v) : 0;
}

// A sensor that is not on a sole (a press there is a touch whatever the robot stands on).
int touchable_sensor() {
  for (const auto& s : robot().sensors()) {
    if (s.name.find("Head") != std::string::npos || s.name.find("head") != std::string::npos)
      return s.id;
  }
  return 0;
}

class ServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tbt_service_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const examples::RobotInfo info = examples::robot_info(robot());
    auto db = examples::Database::open(dir_ / "anna.sqlite", info);
    ASSERT_TRUE(db) << db.error().message;
    db_ = std::move(*db);
    dds::ParticipantOptions po;
    po.name = "tbt-interpreter";
    auto service_side = dds::Participant::create(po);
    ASSERT_TRUE(service_side) << service_side.error().message;
    service_participant_ = std::move(*service_side);
    po.name = "editor";
    auto editor_side = dds::Participant::create(po);
    ASSERT_TRUE(editor_side) << editor_side.error().message;
    editor_ = std::move(*editor_side);
  }
  void TearDown() override {
    if (service_) service_->stop();
    if (runner_.joinable()) runner_.join();
    service_.reset();
    fs::remove_all(dir_);
  }

  // Example `k` of user anna, taught in episode 100 + k.
  std::uint64_t teach_directly(std::uint64_t k) {
    examples::Record r;
    r.episode = 100 + k;
    r.user = "anna";
    r.time = 1.7e9 + static_cast<double>(k);
    r.touch.assign(robot().sensor_count(), 0.0f);
    r.touch[k] = 0.5f;
    r.context.assign(robot().motor_count() + 2, 0.0);
    r.shown.assign(robot().motor_count(), 0.0);
    r.shown[0] = 0.1 * static_cast<double>(k);
    r.stored = r.shown;
    r.prediction_before.assign(robot().motor_count(), 0.0);
    r.keyframe = -1;
    auto id = db_->insert(r);
    EXPECT_TRUE(id) << id.error().message;
    return id ? *id : 0;
  }

  void start(bool run) {
    ServiceOptions o;
    o.user = "anna";
    auto s = Service::create(robot(), o, *db_, *service_participant_);
    ASSERT_TRUE(s) << s.error().message;
    service_ = std::move(*s);
    if (run) runner_ = std::thread([this] { service_->run(); });
  }

  // A reader of rt/tbt/examples on the editor's side, collecting into `inbox`.
  auto examples_reader(Inbox<tmsg::TeachingExample_>& inbox) {
    auto r = editor_->make_reader(topics::kExamples, [&inbox](const tmsg::TeachingExample_& e,
                                                              const auto&) { inbox.add(e); });
    EXPECT_TRUE(r) << r.error().message;
    return std::move(r).value();  // throws, failing the test, if there is no reader
  }

  // Readers of the service's outputs and a teach writer, on the editor's side; a robot stand-in.
  struct Bus {
    Inbox<tmsg::Diagnostics_> diagnostics;
    Inbox<tmsg::Interpretation_> interpretations;
    Inbox<tmsg::TeachingExample_> examples;
    std::unique_ptr<dds::Reader<std::remove_cvref_t<decltype(topics::kDiagnostics)>>> d;
    std::unique_ptr<dds::Reader<std::remove_cvref_t<decltype(topics::kInterpretation)>>> i;
    std::unique_ptr<dds::Reader<std::remove_cvref_t<decltype(topics::kExamples)>>> e;
    std::unique_ptr<dds::Writer<std::remove_cvref_t<decltype(topics::kTeach)>>> teach;
    std::unique_ptr<FakeRobot> robot;
  };
  std::unique_ptr<Bus> connect() {
    auto b = std::make_unique<Bus>();
    b->d = editor_
               ->make_reader(topics::kDiagnostics,
                             [p = b.get()](const auto& d, const auto&) { p->diagnostics.add(d); })
               .value();
    b->i =
        editor_
            ->make_reader(topics::kInterpretation,
                          [p = b.get()](const auto& i, const auto&) { p->interpretations.add(i); })
            .value();
    b->e = examples_reader(b->examples);
    b->teach = editor_->make_writer(topics::kTeach).value();
    b->robot = std::make_unique<FakeRobot>(*editor_);
    EXPECT_TRUE(b->teach->wait_for_matched(1, 10s));
    EXPECT_TRUE(b->robot->wait_matched());
    EXPECT_TRUE(b->i->wait_for_matched(1, 10s));
    b->robot->frames(60);  // past the settling time (0.5 s of the robot's clock)
    return b;
  }
  // Presses and waits for the final interpretation of a new episode.
  std::optional<tmsg::Interpretation_> press(Bus& b, int sensor) {
    const std::uint64_t last = last_episode_;
    b.robot->press(sensor);
    std::optional<tmsg::Interpretation_> found;
    b.interpretations.wait_for([&](const tmsg::Interpretation_& i) {
      if (!i.is_final() || i.episode_id() <= last) return false;
      found = i;
      return true;
    });
    if (found) last_episode_ = found->episode_id();
    return found;
  }
  tmsg::TeachRequest_ request(std::uint64_t episode, const std::vector<double>& shown) const {
    tmsg::TeachRequest_ r;
    r.header().stamp(dds::stamp_now());
    r.episode_id(episode);
    r.shown_change(shown);
    r.user("anna");
    r.keyframe(-1);
    return r;
  }
  // Waits until the service's diagnostics count `n` of `key`.
  bool counted(Bus& b, std::string_view key, std::uint64_t n) {
    return b.diagnostics.wait_for([&](const tmsg::Diagnostics_& d) {
      return d.process() == "tbt-interpreter" && count_of(d, key) >= n;
    });
  }
  // A motor whose joint has finite limits, and their span.
  static std::size_t limited_motor() {
    for (std::size_t m = 0; m < robot().motor_count(); ++m) {
      const auto& j = robot().motor_joint(m);
      if (std::isfinite(j.upper - j.lower) && j.upper > j.lower) return m;
    }
    return 0;
  }
  static double span(std::size_t m) {
    return robot().motor_joint(m).upper - robot().motor_joint(m).lower;
  }

  std::uint64_t last_episode_ = 0;
  fs::path dir_;
  std::unique_ptr<examples::Database> db_;
  std::unique_ptr<dds::Participant> service_participant_;
  std::unique_ptr<dds::Participant> editor_;
  std::unique_ptr<Service> service_;
  std::thread runner_;
};

TEST_F(ServiceTest, ALateJoinerGetsTheWholeHistoryWithEachState) {
  ASSERT_EQ(teach_directly(1), 1u);
  ASSERT_EQ(teach_directly(2), 2u);
  ASSERT_EQ(teach_directly(3), 3u);
  ASSERT_TRUE(db_->set_state(2, examples::ExampleState::kDisabled));
  ASSERT_TRUE(db_->remove(3));
  start(false);
  // Joins after the history was published: keep-all, transient local.
  Inbox<tmsg::TeachingExample_> inbox;
  auto reader = examples_reader(inbox);
  const auto has = [&](std::uint64_t id, std::uint8_t state) {
    return inbox.wait_for([&](const auto& e) { return e.id() == id && e.state() == state; });
  };
  EXPECT_TRUE(has(1, tbt_msgs::msg::EXAMPLE_ACTIVE));
  EXPECT_TRUE(has(2, tbt_msgs::msg::EXAMPLE_DISABLED));
  EXPECT_TRUE(has(3, tbt_msgs::msg::EXAMPLE_DELETED));
  for (const auto& e : inbox.samples()) {
    EXPECT_EQ(e.user(), "anna");
    if (e.id() == 3) {
      EXPECT_TRUE(e.touch().empty()) << "a tombstone carries no data";
    } else if (e.id() == 1) {
      EXPECT_EQ(e.touch().size(), robot().sensor_count());
    }
  }
}

TEST_F(ServiceTest, AnEditIsDurableBeforeItIsAcknowledged) {
  ASSERT_EQ(teach_directly(1), 1u);
  start(true);
  Inbox<tmsg::TeachingExample_> inbox;
  auto reader = examples_reader(inbox);
  auto edit = editor_->make_writer(topics::kExampleEdit);
  ASSERT_TRUE(edit) << edit.error().message;
  ASSERT_TRUE((*edit)->wait_for_matched(1, 10s));
  tmsg::ExampleEdit_ e;
  e.header().stamp(dds::stamp_now());
  e.id(1);
  e.action(tbt_msgs::msg::EXAMPLE_DISABLE);
  ASSERT_TRUE((*edit)->write(e));
  ASSERT_TRUE(inbox.wait_for([](const auto& x) {
    return x.id() == 1 && x.state() == tbt_msgs::msg::EXAMPLE_DISABLED;
  })) << "the edit was not acknowledged";
  auto all = db_->all();
  ASSERT_TRUE(all) << all.error().message;
  ASSERT_EQ(all->size(), 1u);
  EXPECT_EQ((*all)[0].state, examples::ExampleState::kDisabled);
}

TEST_F(ServiceTest, ATeachRequestItCannotHonourIsRejectedAndStopEndsRun) {
  start(true);
  Inbox<tmsg::Diagnostics_> diagnostics;
  auto reader = editor_->make_reader(
      topics::kDiagnostics,
      [&diagnostics](const tmsg::Diagnostics_& d, const auto&) { diagnostics.add(d); });
  ASSERT_TRUE(reader) << reader.error().message;
  auto teach = editor_->make_writer(topics::kTeach);
  ASSERT_TRUE(teach) << teach.error().message;
  ASSERT_TRUE((*teach)->wait_for_matched(1, 10s));
  tmsg::TeachRequest_ r;
  r.header().stamp(dds::stamp_now());
  r.episode_id(99);
  r.shown_change(std::vector<double>(robot().motor_count(), 0.1));
  ASSERT_TRUE((*teach)->write(r));
  EXPECT_TRUE(diagnostics.wait_for([](const auto& d) {
    return d.process() == "tbt-interpreter" &&
           d.message().find("teach request for episode 99: unknown episode") != std::string::npos;
  })) << "no rejection on diagnostics";
  EXPECT_EQ(db_->count().value(), 0u);
  // stop() from another thread: run() returns (TearDown would hang otherwise).
  service_->stop();
  runner_.join();
}

// A taught change of 1e30, NaN or past the joint's range, or a touch out of the sensor's range,
// replayed: each refused with its reason and counted, none stored, and the next ordinary touch
// means only what was plausibly taught (it once drove every joint to its limit).
TEST_F(ServiceTest, AnImplausibleTaughtChangeIsRefusedCountedAndNeverStored) {
  start(true);
  auto bus = connect();
  const int sensor = touchable_sensor();
  auto episode = press(*bus, sensor);
  ASSERT_TRUE(episode) << "no final interpretation of the press";
  const std::size_t m = limited_motor();
  std::vector<double> shown(robot().motor_count(), 0.0);
  std::uint64_t sent = 0;
  auto send = [&](const tmsg::TeachRequest_& r) {
    ASSERT_TRUE(bus->teach->write(r));
    // Keep-last 64 on the writer: let each batch be delivered before the next.
    if (++sent % 16 == 0) {
      ASSERT_EQ(bus->teach->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(10, 0)),
                eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
    }
  };
  shown[m] = 1e30;
  for (int i = 0; i < 100; ++i) send(request(episode->episode_id(), shown));
  shown[m] = std::nan("");
  send(request(episode->episode_id(), shown));
  shown[m] = span(m) + 0.01;
  send(request(episode->episode_id(), shown));
  shown[m] = 0.2;
  auto touch = request(episode->episode_id(), shown);
  touch.touch(std::vector<float>(robot().sensor_count(), 0.0f));
  touch.touch()[sensor] = 1.5f;
  send(touch);
  ASSERT_TRUE(counted(*bus, "rejected.teach_implausible", 103))
      << "103 implausible requests were not all counted";
  EXPECT_TRUE(bus->diagnostics.wait_for([&](const tmsg::Diagnostics_& d) {
    return d.message().find("implausible: field 'touch[" + std::to_string(sensor) + "]'") !=
           std::string::npos;
  })) << "the reason is not on diagnostics";
  EXPECT_EQ(db_->count().value(), 0u) << "an implausible example was stored";
  EXPECT_TRUE(bus->examples.samples().empty());

  // A plausible change of the same episode is taught, and the next touch means just that.
  send(request(episode->episode_id(), shown));
  ASSERT_TRUE(bus->examples.wait_for(
      [&](const auto& e) { return e.episode_id() == episode->episode_id(); }));
  auto again = press(*bus, sensor);
  ASSERT_TRUE(again);
  ASSERT_EQ(again->change().size(), robot().motor_count());
  for (std::size_t j = 0; j < robot().motor_count(); ++j) {
    EXPECT_NEAR(again->change()[j], j == m ? 0.2 : 0.0, 0.05) << robot().motor_joint(j).name;
  }
}

// A second TeachRequest for an episode already taught (a replay, or the pedal again) is refused
// and counted: replays cannot stack examples.
TEST_F(ServiceTest, AnEpisodeIsTaughtOnceAReplayIsRefused) {
  start(true);
  auto bus = connect();
  const int sensor = touchable_sensor();
  auto episode = press(*bus, sensor);
  ASSERT_TRUE(episode);
  std::vector<double> shown(robot().motor_count(), 0.0);
  shown[limited_motor()] = 0.1;
  const auto r = request(episode->episode_id(), shown);
  ASSERT_TRUE(bus->teach->write(r));
  ASSERT_TRUE(bus->examples.wait_for(
      [&](const auto& e) { return e.episode_id() == episode->episode_id(); }));
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(bus->teach->write(r));
  ASSERT_TRUE(counted(*bus, "rejected.teach_repeated", 10));
  EXPECT_TRUE(bus->diagnostics.wait_for([&](const tmsg::Diagnostics_& d) {
    return d.message().find("teach request for episode " + std::to_string(episode->episode_id()) +
                            ": already taught (example 1)") != std::string::npos;
  }));
  EXPECT_EQ(db_->count().value(), 1u);
  // A new touch is a new episode, taught in its turn.
  auto next = press(*bus, sensor);
  ASSERT_TRUE(next);
  ASSERT_TRUE(bus->teach->write(request(next->episode_id(), shown)));
  ASSERT_TRUE(
      bus->examples.wait_for([&](const auto& e) { return e.episode_id() == next->episode_id(); }));
  EXPECT_EQ(db_->count().value(), 2u);
}

// accept_inferred: a teach request without a shown change says the teacher let the episode's
// response stand; an inferred one (here a split guess from a taught pair) is taught as the
// interpreter answered it, with the episode's own touch and context; a response that was a taught
// example's already is refused.
TEST_F(ServiceTest, AnAcceptedInferredResponseIsTaughtAsItAnswered) {
  const int left = *robot().sensor_index("s61.lUpArmB");
  const int right = *robot().sensor_index("s71.rUpArmB");
  examples::Record pair;
  pair.episode = 100;
  pair.user = "anna";
  pair.time = 1.7e9;
  pair.touch.assign(robot().sensor_count(), 0.0f);
  pair.touch[static_cast<std::size_t>(left)] = 0.5f;
  pair.touch[static_cast<std::size_t>(right)] = 0.5f;
  pair.context.assign(robot().motor_count() + 2, 0.0);
  pair.shown.assign(robot().motor_count(), 0.0);
  pair.shown[*robot().motor_index("m16.lShP")] = -0.2;
  pair.shown[*robot().motor_index("m19.rShP")] = -0.2;
  pair.stored = pair.shown;
  pair.prediction_before.assign(robot().motor_count(), 0.0);
  pair.keyframe = -1;
  ASSERT_TRUE(db_->insert(pair));
  start(true);
  auto bus = connect();
  auto guess = press(*bus, left);
  ASSERT_TRUE(guess);
  ASSERT_EQ(guess->example_roles().size(), 1u);
  EXPECT_EQ(guess->example_roles()[0], tbt_msgs::msg::EXAMPLE_ROLE_SPLIT);
  ASSERT_TRUE(bus->teach->write(request(guess->episode_id(), {})));
  std::optional<tmsg::TeachingExample_> kept;
  ASSERT_TRUE(bus->examples.wait_for([&](const tmsg::TeachingExample_& e) {
    if (e.episode_id() != guess->episode_id()) return false;
    kept = e;
    return true;
  }));
  EXPECT_EQ(kept->shown_change(), guess->change()) << "taught as it answered";
  EXPECT_EQ(kept->touch(), guess->touch());
  EXPECT_EQ(kept->context_values(), guess->context_values());
  ASSERT_TRUE(counted(*bus, "accepted", 1));
  EXPECT_EQ(db_->count().value(), 2u);
  auto again = press(*bus, left);
  ASSERT_TRUE(again);
  ASSERT_FALSE(again->example_roles().empty());
  EXPECT_EQ(again->example_roles()[0], tbt_msgs::msg::EXAMPLE_ROLE_TAUGHT);
  ASSERT_TRUE(bus->teach->write(request(again->episode_id(), {})));
  ASSERT_TRUE(counted(*bus, "rejected.accept_not_inferred", 1));
  EXPECT_EQ(db_->count().value(), 2u);
}

// A reading outside the sensor's range [0, 1] is refused and counted; it starts no touch.
TEST_F(ServiceTest, ATactileReadingOutsideTheSensorsRangeIsRefused) {
  start(true);
  auto bus = connect();
  bus->robot->frames(5, touchable_sensor(), 1e30f);
  ASSERT_TRUE(counted(*bus, "rejected.tactile_out_of_range", 5));
  bus->robot->frames(40);
  EXPECT_TRUE(bus->interpretations.samples().empty()) << "an out-of-range reading made a touch";
}

// "writer <prefix>.<entity>", as the service names a tactile source.
std::string describe_writer(const eprosima::fastrtps::rtps::GUID_t& g) {
  static const char* const kHex = "0123456789abcdef";
  std::string s = "writer ";
  for (auto b : g.guidPrefix.value) (s += kHex[b >> 4]) += kHex[b & 15];
  s += '.';
  for (auto b : g.entityId.value) (s += kHex[b >> 4]) += kHex[b & 15];
  return s;
}

// Valid frames from a second writer, 1000 a second, while the robot is touched: they are named on
// diagnostics and ignored, and the touch is interpreted (they once kept the skin "settling").
TEST_F(ServiceTest, ASecondTactileSourceIsNamedAndIgnored) {
  start(true);
  auto bus = connect();
  dds::ParticipantOptions po;
  po.name = "intruder";
  auto intruder_side = dds::Participant::create(po);
  ASSERT_TRUE(intruder_side) << intruder_side.error().message;
  auto writer = (*intruder_side)->make_writer(topics::kTactile).value();
  ASSERT_TRUE(writer->wait_for_matched(1, 10s));
  std::atomic<bool> done{false};
  std::thread flood([&] {
    tmsg::TactileFrame_ f;
    f.pressure().assign(robot().sensor_count(), 0.0f);
    for (std::uint64_t k = 1; !done; ++k) {
      f.seq(k);  // its own counter, far behind the robot's: a "restart" every frame
      f.header().stamp(dds::stamp_now());
      writer->write(f);
      std::this_thread::sleep_for(1ms);
    }
  });
  const int sensor = touchable_sensor();
  auto episode = press(*bus, sensor);
  done = true;
  flood.join();
  ASSERT_TRUE(episode) << "the touch was not interpreted beside a second tactile source";
  EXPECT_GT(episode->touch()[sensor], 0.3f);
  const std::string name = describe_writer(writer->raw()->guid());
  EXPECT_TRUE(bus->diagnostics.wait_for([&](const tmsg::Diagnostics_& d) {
    auto v = value_of(d, "tactile.second_source");
    return d.process() == "tbt-interpreter" && v && v->find(name) != std::string::npos &&
           count_of(d, "rejected.tactile_second_source") > 0;
  })) << "the second source ("
      << name << ") is not named on diagnostics";
}

// Another participant says the robot moves fast (plausible joint states: every joint, 2 rad/s)
// and lies on its side (a unit quaternion 90 degrees from upright), 1000 times a second, while
// the robot stands still and is touched: both are named on diagnostics and ignored, and the touch
// is interpreted (taken as the robot's own, they made every touch "the robot moving").
TEST_F(ServiceTest, AForgedJointStateCannotMakeTheRobotSeemToMove) {
  start(true);
  auto bus = connect();
  dds::ParticipantOptions po;
  po.name = "intruder";
  auto intruder_side = dds::Participant::create(po);
  ASSERT_TRUE(intruder_side) << intruder_side.error().message;
  auto joints = (*intruder_side)->make_writer(topics::kJointStates).value();
  auto imu = (*intruder_side)->make_writer(topics::kImu).value();
  ASSERT_TRUE(joints->wait_for_matched(1, 10s));
  ASSERT_TRUE(imu->wait_for_matched(1, 10s));
  std::atomic<bool> done{false};
  std::thread flood([&] {
    sensor_msgs::msg::dds_::JointState_ j;
    for (std::size_t m = 0; m < robot().motor_count(); ++m) {
      j.name().push_back(robot().motor_joint(m).name);
      j.position().push_back(0.0);
      j.velocity().push_back(2.0);
    }
    sensor_msgs::msg::dds_::Imu_ lying;
    lying.orientation().x(std::sqrt(0.5));
    lying.orientation().w(std::sqrt(0.5));
    lying.linear_acceleration().y(9.81);
    while (!done) {
      j.header().stamp(dds::stamp_now());
      lying.header().stamp(j.header().stamp());
      joints->write(j);
      imu->write(lying);
      std::this_thread::sleep_for(1ms);
    }
  });
  const int sensor = touchable_sensor();
  auto episode = press(*bus, sensor);
  done = true;
  flood.join();
  ASSERT_TRUE(episode) << "the touch was not interpreted beside forged joint states and IMU";
  EXPECT_GT(episode->touch()[sensor], 0.3f);
  EXPECT_TRUE(episode->end_reason().empty()) << episode->end_reason();
  for (const auto& [key, writer] :
       {std::pair{"joint_states", joints->raw()->guid()}, std::pair{"imu", imu->raw()->guid()}}) {
    const std::string name = describe_writer(writer);
    EXPECT_TRUE(bus->diagnostics.wait_for([&](const tmsg::Diagnostics_& d) {
      auto v = value_of(d, std::string(key) + ".second_source");
      return d.process() == "tbt-interpreter" && v && v->find(name) != std::string::npos &&
             count_of(d, std::string("rejected.") + key + "_second_source") > 0;
    })) << "the second "
        << key << " source (" << name << ") is not named on diagnostics";
  }
}

// The robot's own writer says what is not the robot's posture (a NaN position, a joint it does
// not have, a joint twice, lengths that differ, each with joints at 5 rad/s) or IMU readings that
// are not (NaN, an orientation that is not a unit quaternion) while it is touched: each refused
// and counted, the robot is not taken to move, and the touch is interpreted.
TEST_F(ServiceTest, AJointStateThatIsNotTheRobotsIsRefusedAndCounted) {
  using JointState = sensor_msgs::msg::dds_::JointState_;
  using Imu = sensor_msgs::msg::dds_::Imu_;
  struct Bad {
    std::function<void(JointState&, Imu&)> forge;
    const char* said;  // in the refusal
  };
  const std::vector<Bad> bad = {
      {[](JointState& j, Imu&) { j.position()[0] = std::nan(""); }, "not a number"},
      {[](JointState& j, Imu&) { j.name()[0] = "no.such.joint\xff"; }, "is not one of the robot's"},
      {[](JointState& j, Imu&) { j.name()[1] = j.name()[0]; }, "given twice"},
      {[](JointState& j, Imu&) { j.position().pop_back(); }, "lengths differ"},
      {[](JointState& j, Imu&) { j.position()[0] = 1e30; }, "outside its range"},
      {[](JointState&, Imu& m) { m.linear_acceleration().z(std::nan("")); }, "imu from"},
      {[](JointState&, Imu& m) { m.orientation().w(0.5); }, "not a unit quaternion"},
  };
  start(true);
  auto bus = connect();
  std::size_t k = 0;
  bus->robot->forge = [&](JointState& j, Imu& m) {
    j.velocity().assign(j.name().size(), 5.0);  // if it were taken: the robot moves
    bad[k % 5].forge(j, m);
    bad[5 + k % 2].forge(j, m);
    ++k;
  };
  const int sensor = touchable_sensor();
  const std::uint64_t last = last_episode_;
  bus->robot->frames(30, sensor);
  bus->robot->forge = nullptr;
  bus->robot->frames(40);
  std::optional<tmsg::Interpretation_> found;
  bus->interpretations.wait_for([&](const tmsg::Interpretation_& i) {
    if (!i.is_final() || i.episode_id() <= last) return false;
    found = i;
    return true;
  });
  ASSERT_TRUE(found) << "the touch was not interpreted while the joint states were broken";
  EXPECT_GT(found->touch()[sensor], 0.3f);
  EXPECT_TRUE(found->end_reason().empty()) << found->end_reason();
  EXPECT_TRUE(counted(*bus, "rejected.joint_states_invalid", 30));
  EXPECT_TRUE(counted(*bus, "rejected.imu_invalid", 30));
  // Each refusal says what is wrong (one kind at a time: diagnostics carry the latest).
  for (const auto& b : bad) {
    bus->robot->forge = b.forge;
    bus->robot->frames(3);
    EXPECT_TRUE(bus->diagnostics.wait_for([&](const tmsg::Diagnostics_& d) {
      return d.process() == "tbt-interpreter" && d.message().find(b.said) != std::string::npos;
    })) << "no refusal saying '"
        << b.said << "' on diagnostics";
  }
}

int sensor_named(std::string_view name) {
  for (const auto& s : robot().sensors()) {
    if (s.name == name) return s.id;
  }
  return -1;
}

// The robot sits down into a deep squat and its thighs come to rest on its calves, while the
// joint states and IMU samples of each instant arrive 5 frames (50 ms of its clock) after the
// tactile frame of the same instant, as under load. Each frame is read with the posture of its
// own instant: the calves' reading is the robot's own contact, not a touch. Read with the latest
// posture received (standing still), it was one. A real touch after it is interpreted.
// The robot starts falling during a touch (the IMU in free fall: its accelerometer reads nothing,
// so the CoG estimate says "falling" while the trunk is still upright): the touch ends without a
// meaning; a touch while it falls is none at all; standing again, a touch is interpreted. The
// estimate says so on rt/tbt/cog_state.
TEST_F(ServiceTest, ATouchWhileTheEstimateSaysFallingEndsWithoutAMeaning) {
  start(true);
  auto bus = connect();
  Inbox<tmsg::CogState_> cog;
  auto cog_reader = editor_->make_reader(
      topics::kCogState, [&](const tmsg::CogState_& c, const auto&) { cog.add(c); });
  ASSERT_TRUE(cog_reader);
  const int sensor = touchable_sensor();
  auto standing = press(*bus, sensor);
  ASSERT_TRUE(standing);
  EXPECT_TRUE(standing->end_reason().empty()) << standing->end_reason();
  EXPECT_TRUE(cog.wait_for(
      [](const tmsg::CogState_& c) { return c.state() == tbt_msgs::msg::COG_BALANCED; }));
  const auto free_fall = [](sensor_msgs::msg::dds_::JointState_&, sensor_msgs::msg::dds_::Imu_& m) {
    m.linear_acceleration().z(0.0);
  };
  // Falling during the touch.
  bus->robot->frames(15, sensor);
  bus->robot->forge = free_fall;
  bus->robot->frames(15, sensor);
  bus->robot->forge = nullptr;
  bus->robot->frames(40);
  ASSERT_TRUE(bus->interpretations.wait_for([&](const tmsg::Interpretation_& i) {
    return i.is_final() && i.episode_id() == standing->episode_id() + 1;
  })) << "no final interpretation of the touch the fall interrupted";
  for (const auto& i : bus->interpretations.samples()) {
    if (!i.is_final() || i.episode_id() != standing->episode_id() + 1) continue;
    EXPECT_EQ(i.end_reason(), "the robot is falling");
    for (double c : i.change()) EXPECT_EQ(c, 0.0);
  }
  EXPECT_TRUE(cog.wait_for(
      [](const tmsg::CogState_& c) { return c.state() == tbt_msgs::msg::COG_FALLING; }));
  // A whole touch while falling: no episode. Then standing still half a second, a touch.
  bus->robot->forge = free_fall;
  bus->robot->press(sensor);
  bus->robot->forge = nullptr;
  bus->robot->frames(50);
  last_episode_ = standing->episode_id() + 1;
  auto after = press(*bus, sensor);
  ASSERT_TRUE(after) << "no touch interpreted standing again";
  EXPECT_EQ(after->episode_id(), standing->episode_id() + 2)
      << "the touch made while falling became an episode";
  EXPECT_TRUE(after->end_reason().empty()) << after->end_reason();
}

TEST_F(ServiceTest, AFrameIsReadWithThePostureOfItsOwnInstant) {
  start(true);
  auto bus = connect();
  const int lcalf = sensor_named("s07.lCalf"), rcalf = sensor_named("s25.rCalf");
  ASSERT_GE(lcalf, 0);
  ASSERT_GE(rcalf, 0);
  bus->robot->joint_lag = 5;
  bus->robot->frames(20);  // standing, the joints late
  auto& joints = bus->robot->joint_state();
  for (const auto& [name, q] : {std::pair{"m06.lHipP", -1.2},
                                {"m07.lKnee", 2.2},
                                {"m08.lAnkP", -1.0},
                                {"m12.rHipP", -1.2},
                                {"m13.rKnee", 2.2},
                                {"m14.rAnkP", -1.0}}) {
    auto m = robot().motor_index(name);
    ASSERT_TRUE(m) << name;
    joints.position()[*m] = q;
  }
  bus->robot->resting()[lcalf] = 1.0f;
  bus->robot->resting()[rcalf] = 1.0f;
  bus->robot->frames(60);
  bus->robot->joint_lag = 0;
  bus->robot->frames(40);
  const int sensor = touchable_sensor();
  bus->robot->press(sensor);
  std::optional<tmsg::Interpretation_> episode;
  bus->interpretations.wait_for([&](const tmsg::Interpretation_& i) {
    if (!i.is_final() || i.touch().size() != robot().sensor_count() || i.touch()[sensor] < 0.3f)
      return false;
    episode = i;
    return true;
  });
  ASSERT_TRUE(episode) << "the touch after the squat was not interpreted";
  for (const auto& i : bus->interpretations.samples()) {
    EXPECT_EQ(i.episode_id(), episode->episode_id())
        << "episode " << i.episode_id()
        << " before the touch (the squat taken for a touch: " << i.end_reason() << ")";
  }
  EXPECT_EQ(episode->touch()[lcalf], 0.0f);
}

}  // namespace
}  // namespace tbt::interpreter
