// Losses on the skin's stream are counted per sender, never across two senders' numberings.
#include "losses.hpp"

#include <gtest/gtest.h>

namespace {

using Losses = tbt::monitor::Losses<int>;
using namespace std::chrono_literals;
const auto t0 = Losses::Clock::time_point{};

TEST(MonitorLosses, AGapInOneSendersNumbersCountsTheFramesBetween) {
  Losses l;
  l.offer(1, 10, t0);
  l.offer(1, 11, t0);
  l.offer(1, 15, t0);  // 12, 13, 14 lost
  EXPECT_EQ(l.total_lost(), 3u);
  EXPECT_EQ(l.senders().at(1).received, 3u);
}

TEST(MonitorLosses, TwoSendersInterleavedLoseNothing) {
  // A second simulator (or a replay) numbering from far away: its frames between the first's
  // are not gaps of the first.
  Losses l;
  for (std::uint64_t k = 0; k < 100; ++k) {
    l.offer(1, 3'779'000 + k, t0);
    l.offer(2, 1 + k, t0);
  }
  EXPECT_EQ(l.total_lost(), 0u);
  EXPECT_EQ(l.senders().size(), 2u);
}

TEST(MonitorLosses, ARestartedCountStartsOverWithoutCounting) {
  Losses l;
  l.offer(1, 500, t0);
  l.offer(1, 1, t0);
  l.offer(1, 2, t0);
  EXPECT_EQ(l.total_lost(), 0u);
}

TEST(MonitorLosses, SilentSendersExpireAndTheirLossesStay) {
  Losses l(32, 5s);
  l.offer(1, 1, t0);
  l.offer(1, 4, t0);
  l.offer(2, 1, t0 + 4s);
  l.expire(t0 + 6s);
  EXPECT_EQ(l.senders().size(), 1u);
  EXPECT_EQ(l.senders().count(2), 1u);
  EXPECT_EQ(l.total_lost(), 2u);
}

TEST(MonitorLosses, SendersBeyondTheBoundAreIgnoredAndCounted) {
  Losses l(2);
  l.offer(1, 1, t0);
  l.offer(2, 1, t0);
  l.offer(3, 1, t0);
  l.offer(3, 9, t0);
  EXPECT_EQ(l.senders().size(), 2u);
  EXPECT_EQ(l.ignored(), 2u);
  EXPECT_EQ(l.total_lost(), 0u);
}

}  // namespace
