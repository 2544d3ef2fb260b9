// Diagnostics_ says what a process is (its roles), whatever it is called.
#include <gtest/gtest.h>

#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <mutex>
#include <optional>
#include <thread>

#include "tbt/dds/diagnostics.hpp"

namespace {

namespace tmsg = tbt_msgs::msg::dds_;

TEST(Diagnostics, RolesDefaultToTheProcessNameWithoutItsPrefix) {
  EXPECT_EQ(tbt::dds::default_roles("tbt-editor"), std::vector<std::string>{"editor"});
  EXPECT_EQ(tbt::dds::default_roles("tbt-interpreter"), std::vector<std::string>{"interpreter"});
  EXPECT_EQ(tbt::dds::default_roles("probe"), std::vector<std::string>{"probe"});
  EXPECT_TRUE(tbt::dds::default_roles("tbt-").empty());
}

TEST(Diagnostics, ASampleAnnouncesTheRolesItWasCreatedWith) {
  tbt::dds::ParticipantOptions o;
  o.name = "diag-pub";
  auto pub = tbt::dds::Participant::create(o);
  ASSERT_TRUE(pub) << pub.error().message;
  o.name = "diag-sub";
  auto sub = tbt::dds::Participant::create(o);
  ASSERT_TRUE(sub) << sub.error().message;

  std::mutex m;
  std::condition_variable cv;
  std::optional<tmsg::Diagnostics_> got;
  auto reader =
      (*sub)->make_reader(tbt::topics::kDiagnostics, [&](const tmsg::Diagnostics_& d, const auto&) {
        if (d.process() != "diag-test") return;
        std::lock_guard<std::mutex> l(m);
        got = d;
        cv.notify_all();
      });
  ASSERT_TRUE(reader) << reader.error().message;
  auto diag = tbt::dds::DiagnosticsPublisher::create(
      **pub, "diag-test", {tbt::dds::role::kRobot, tbt::dds::role::kSimulator});
  ASSERT_TRUE(diag) << diag.error().message;
  ASSERT_TRUE((*reader)->wait_for_matched(1, std::chrono::seconds(10)));
  // The reader may match before the writer does: publish until one arrives, bounded.
  std::unique_lock<std::mutex> l(m);
  for (int i = 0; i < 100 && !got; ++i) {
    l.unlock();
    (*diag)->publish();
    l.lock();
    cv.wait_for(l, std::chrono::milliseconds(100), [&] { return got.has_value(); });
  }
  ASSERT_TRUE(got) << "no diagnostics sample arrived";
  EXPECT_TRUE(tbt::dds::has_role(*got, "robot"));
  EXPECT_TRUE(tbt::dds::has_role(*got, tbt::dds::role::kSimulator));
  EXPECT_FALSE(tbt::dds::has_role(*got, "editor"));
  EXPECT_EQ(got->idl_version(), tbt_msgs::msg::IDL_VERSION);
}

// A process that reads diagnostics too (the editor: whose robot, whose interpreter) is handed its
// own sample by Fast DDS inside publish(), on the publishing thread. The reader's callback may
// take the process's lock, and that lock is held where set_value is called (a refused sample
// counted): publish() holding its own lock across the write made the two wait for each other
// (the editor hung, once in a long test run). Here the callback sets a value itself, the
// shortest form of that cycle; the wait for publish() is bounded, and a hang ends the run.
TEST(Diagnostics, APublishDeliveredToItsOwnProcessMaySetValuesFromTheCallback) {
  tbt::dds::ParticipantOptions o;
  o.name = "diag-self";
  auto p = tbt::dds::Participant::create(o);
  ASSERT_TRUE(p) << p.error().message;
  auto diag = tbt::dds::DiagnosticsPublisher::create(**p, "diag-self-test");
  ASSERT_TRUE(diag) << diag.error().message;
  std::atomic<int> heard{0};
  auto reader =
      (*p)->make_reader(tbt::topics::kDiagnostics, [&](const tmsg::Diagnostics_& d, const auto&) {
        if (d.process() != "diag-self-test") return;
        (*diag)->set_value("heard", std::to_string(++heard));
      });
  ASSERT_TRUE(reader) << reader.error().message;
  ASSERT_TRUE((*reader)->wait_for_matched(1, std::chrono::seconds(10)));
  auto published = std::async(std::launch::async, [&] {
    for (int i = 0; i < 50 && heard < 3; ++i) {
      (*diag)->publish();
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  if (published.wait_for(std::chrono::seconds(20)) != std::future_status::ready) {
    std::fprintf(stderr, "publish() never returned: it waits for its own sample's callback\n");
    std::fflush(stderr);
    std::_Exit(1);  // the publishing thread cannot be joined
  }
  EXPECT_GE(heard.load(), 3) << "its own samples did not reach the process's reader";
}

}  // namespace
