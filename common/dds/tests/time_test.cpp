#include "tbt/dds/time.hpp"

#include <gtest/gtest.h>

namespace {

// A stamp rounds to the nanosecond and carries into the seconds: 1000.99999999 s once became
// {1000, 0}, a stamp a second in the past (the episode detector took it for a restarted source).
TEST(Stamp, RoundingCarriesIntoTheSeconds) {
  const auto t = tbt::dds::to_stamp(1000.99999999999);
  EXPECT_EQ(t.sec(), 1001);
  EXPECT_EQ(t.nanosec(), 0u);
  const auto u = tbt::dds::to_stamp(12.25);
  EXPECT_EQ(u.sec(), 12);
  EXPECT_EQ(u.nanosec(), 250000000u);
  EXPECT_NEAR(tbt::dds::to_seconds(tbt::dds::to_stamp(1765999999.123456)), 1765999999.123456, 1e-6);
}

}  // namespace
