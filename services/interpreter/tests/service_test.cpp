// tbt-interpreter's Service in process, against a database of its own and a second participant
// standing in for the editor: the history published at start, an edit durable before it is
// acknowledged, a teach request it cannot honour rejected, and stop().
#include "service.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "tbt/dds/time.hpp"

namespace tbt::interpreter {
namespace {

namespace fs = std::filesystem;
namespace tmsg = tbt_msgs::msg::dds_;
using namespace std::chrono_literals;

const robot::Description& robot() { return robot::Description::shipped(); }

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

class ServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tbt_service_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const examples::RobotInfo info{robot().name(), robot().fingerprint(), robot().motor_count(),
                                   robot().sensor_count(), robot().motor_count() + 2};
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

}  // namespace
}  // namespace tbt::interpreter
