#include "tbt/dds/source_selector.hpp"

#include <gtest/gtest.h>

namespace {

using tbt::dds::SourceSelector;
using tbt::dds::WriterKey;
using namespace std::chrono_literals;

WriterKey key(std::uint8_t n) {
  WriterKey k{};
  k[0] = n;
  k[15] = 3;
  return k;
}

// A second writer on a topic (another robot, a replay, a hostile peer) is ignored and counted
// while the first speaks; when the first falls silent the next takes over; the first, back,
// takes back.
TEST(SourceSelector, TheFirstWriterStillSpeakingIsListenedTo) {
  SourceSelector s(1s);
  const auto t0 = SourceSelector::Clock::time_point{} + 100s;
  EXPECT_EQ(s.offer(key(1), t0), SourceSelector::Verdict::kAccepted);
  EXPECT_EQ(s.offer(key(2), t0 + 10ms), SourceSelector::Verdict::kIgnored);
  EXPECT_EQ(s.offer(key(1), t0 + 20ms), SourceSelector::Verdict::kAccepted);
  EXPECT_EQ(s.offer(key(2), t0 + 900ms), SourceSelector::Verdict::kIgnored);
  EXPECT_EQ(s.ignored(), 2u);
  EXPECT_EQ(*s.last_ignored(), key(2));
  // The first silent for more than a second: the second takes over.
  EXPECT_EQ(s.offer(key(2), t0 + 1500ms), SourceSelector::Verdict::kSwitched);
  EXPECT_EQ(*s.current(), key(2));
  // The first, heard again, was heard first: it takes back.
  EXPECT_EQ(s.offer(key(1), t0 + 1600ms), SourceSelector::Verdict::kSwitched);
  EXPECT_EQ(s.offer(key(2), t0 + 1700ms), SourceSelector::Verdict::kIgnored);
}

TEST(SourceSelector, ManyWritersAreRememberedBoundedNeverForgettingTheCurrent) {
  SourceSelector s(1s, 4);
  const auto t0 = SourceSelector::Clock::time_point{} + 100s;
  EXPECT_EQ(s.offer(key(1), t0), SourceSelector::Verdict::kAccepted);
  for (int i = 2; i < 200; ++i) {
    EXPECT_EQ(s.offer(key(static_cast<std::uint8_t>(i)), t0 + std::chrono::milliseconds(i)),
              SourceSelector::Verdict::kIgnored);
  }
  EXPECT_EQ(*s.current(), key(1));
  EXPECT_EQ(s.offer(key(1), t0 + 300ms), SourceSelector::Verdict::kAccepted);
}

TEST(SourceSelector, DescribesAWriterByItsGuid) {
  EXPECT_EQ(tbt::dds::describe(key(1)), "writer 010000000000000000000000.00000003");
}

}  // namespace
