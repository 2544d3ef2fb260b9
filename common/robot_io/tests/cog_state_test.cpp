// The CoG topics' fill and the check a reader makes of a received sample.
#include "tbt/robot_io/cog_state.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace tbt::robot_io {
namespace {

state::CogEstimate estimate() {
  state::CogEstimate e;
  e.position = {0.01, -0.02, 0.21};
  e.velocity = {0.1, 0.0, -0.05};
  e.capture_point = {0.03, -0.02};
  e.support = {{-0.05, -0.06}, {0.05, -0.06}, {0.05, 0.06}, {-0.05, 0.06}};
  e.support_margin = 0.04;
  e.capture_margin = 0.02;
  e.status = state::CogStatus::kBalanced;
  return e;
}

TEST(CogState, AnEstimateFillsEveryFieldAndPassesTheCheck) {
  tbt_msgs::msg::dds_::CogState_ m;
  to_message(estimate(), 1700000000.25, kOdomFrame, m);
  EXPECT_EQ(m.header().frame_id(), "odom");
  EXPECT_EQ(m.header().stamp().sec(), 1700000000);
  EXPECT_EQ(m.header().stamp().nanosec(), 250000000u);
  EXPECT_DOUBLE_EQ(m.position().z(), 0.21);
  EXPECT_DOUBLE_EQ(m.velocity().x(), 0.1);
  ASSERT_EQ(m.support().size(), 4u);
  EXPECT_DOUBLE_EQ(m.support()[2].y(), 0.06);
  EXPECT_EQ(m.state(), tbt_msgs::msg::COG_BALANCED);
  EXPECT_EQ(check_cog_state(m), std::nullopt);
}

TEST(CogState, AHostileSampleIsRefusedNamingTheField) {
  const auto refused = [](auto change) {
    tbt_msgs::msg::dds_::CogState_ m;
    to_message(estimate(), 1.0, kOdomFrame, m);
    change(m);
    const auto why = check_cog_state(m);
    return why ? *why : std::string();
  };
  using M = tbt_msgs::msg::dds_::CogState_;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(refused([&](M& m) { m.position().x(nan); }).find("position"), std::string::npos);
  EXPECT_NE(refused([](M& m) { m.position().z(1e9); }).find("position"), std::string::npos);
  EXPECT_NE(refused([](M& m) { m.velocity().y(1e3); }).find("velocity"), std::string::npos);
  EXPECT_NE(refused([](M& m) { m.support().resize(65); }).find("65 points"), std::string::npos);
  EXPECT_NE(refused([&](M& m) { m.support()[1].x(nan); }).find("support"), std::string::npos);
  EXPECT_NE(refused([](M& m) { m.support_margin(INFINITY); }).find("margin"), std::string::npos);
  EXPECT_NE(refused([](M& m) { m.state(9); }).find("state: 9"), std::string::npos);
  EXPECT_NE(refused([](M& m) { m.header().frame_id("map"); }).find("frame_id"), std::string::npos);
}

}  // namespace
}  // namespace tbt::robot_io
