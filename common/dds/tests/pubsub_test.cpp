#include <gtest/gtest.h>

#include <condition_variable>
#include <mutex>

#include "tbt/dds/participant.hpp"
#include "tbt/dds/time.hpp"

namespace {

// Two participants in one process (as two processes would be) exchange a tactile frame over the
// shipped profiles; the sample arrives whole and in order.
TEST(PubSub, TactileFrameArrivesWhole) {
  tbt::dds::ParticipantOptions o;
  o.name = "pub";
  auto pub = tbt::dds::Participant::create(o);
  ASSERT_TRUE(pub) << pub.error().message;
  o.name = "sub";
  auto sub = tbt::dds::Participant::create(o);
  ASSERT_TRUE(sub) << sub.error().message;

  std::mutex m;
  std::condition_variable cv;
  std::vector<float> got;
  uint64_t seq = 0;
  auto reader = (*sub)->make_reader(tbt::topics::kTactile,
                                    [&](const tbt_msgs::msg::dds_::TactileFrame_& f, const auto&) {
                                      std::lock_guard<std::mutex> l(m);
                                      got = f.pressure();
                                      seq = f.seq();
                                      cv.notify_all();
                                    });
  ASSERT_TRUE(reader) << reader.error().message;
  auto writer = (*pub)->make_writer(tbt::topics::kTactile);
  ASSERT_TRUE(writer) << writer.error().message;
  ASSERT_TRUE((*writer)->wait_for_matched(1, std::chrono::seconds(10)));

  tbt_msgs::msg::dds_::TactileFrame_ f;
  f.seq(42);
  for (int i = 0; i < 90; ++i) f.pressure().push_back(i / 100.0f);
  f.header().stamp(tbt::dds::stamp_now());
  // Best effort: repeat until one arrives, bounded.
  std::unique_lock<std::mutex> l(m);
  for (int i = 0; i < 50 && got.empty(); ++i) {
    l.unlock();
    (*writer)->write(f);
    l.lock();
    cv.wait_for(l, std::chrono::milliseconds(100), [&] { return !got.empty(); });
  }
  ASSERT_EQ(got.size(), 90u);
  EXPECT_EQ(seq, 42u);
  EXPECT_FLOAT_EQ(got[89], 0.89f);
}

}  // namespace
