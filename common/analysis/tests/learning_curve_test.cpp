#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "tbt/analysis/learning_curve.hpp"

namespace tbt::analysis {
namespace {

TEST(LearningCurveTest, RatiosOverTime) {
  // Ten touches a second apart; the first three taught (just after their touch), then one more.
  const std::vector<double> touches{0, 1, 2, 3, 4, 5, 6, 7, 8, 9};
  const std::vector<double> teaches{0.5, 1.5, 2.5, 7.2};
  const auto curve = learning_curve(touches, teaches, {4.0});
  ASSERT_TRUE(curve.has_value());
  const auto* c = &curve->points;
  ASSERT_EQ(c->size(), 10u);
  EXPECT_NEAR((*c)[0].touch_percent, 10.0, 1e-12);
  EXPECT_NEAR((*c)[9].touch_percent, 100.0, 1e-12);
  EXPECT_NEAR((*c)[2].cumulative_ratio, 1.0, 1e-12);
  EXPECT_NEAR((*c)[9].cumulative_ratio, 0.4, 1e-12);
  EXPECT_NEAR((*c)[9].taught_fraction, 1.0, 1e-12);
  EXPECT_NEAR((*c)[4].taught_fraction, 0.75, 1e-12);
  EXPECT_EQ((*c)[9].taught, 4u);
  // Window (t - 4, t]: at t = 6 touches 3..6, none taught; at t = 8 touches 5..8, one (7).
  EXPECT_NEAR((*c)[6].windowed_ratio, 0.0, 1e-12);
  EXPECT_NEAR((*c)[8].windowed_ratio, 0.25, 1e-12);
  EXPECT_NEAR((*c)[3].windowed_ratio, 0.75, 1e-12);  // touches 0..3, three taught
  EXPECT_EQ(to_table(*c).rows().size(), 10u);
}

TEST(LearningCurveTest, UnsortedInputAndEarlyTeaching) {
  const std::vector<double> touches{5, 1, 3};
  const std::vector<double> teaches{0.0};  // before every touch: the first touch's
  const auto curve = learning_curve(
      touches, teaches, {std::numeric_limits<double>::infinity(), EarlyTeaching::kFirstTouch});
  ASSERT_TRUE(curve.has_value());
  const auto* c = &curve->points;
  EXPECT_EQ((*c)[0].time, 1.0);
  EXPECT_NEAR((*c)[0].cumulative_ratio, 1.0, 1e-12);
  EXPECT_NEAR((*c)[2].windowed_ratio, 1.0 / 3.0, 1e-12);  // infinite window = cumulative
  const auto none = learning_curve(touches, std::vector<double>{}, {10.0});
  ASSERT_TRUE(none.has_value());
  EXPECT_EQ(none->points[2].taught_fraction, 0.0);
}

// A recording that starts mid-session: the interpreter republishes the 61 examples taught before
// it, and the first touch of the recording comes after them. They are not that touch's teachings.
TEST(LearningCurveTest, TeachingsBeforeTheFirstTouchAreLeftOutAndCounted) {
  std::vector<double> teaches;
  for (int i = 0; i < 61; ++i) teaches.push_back(100.0 + i);  // the history, before any touch
  teaches.push_back(1002.0);                                  // taught after touch 1
  const std::vector<double> touches{1000.0, 1010.0, 1020.0};
  const auto curve = learning_curve(touches, teaches);
  ASSERT_TRUE(curve.has_value());
  EXPECT_EQ(curve->left_out, 61u);
  EXPECT_EQ(curve->teachings, 1u);
  EXPECT_EQ(curve->points[0].taught, 1u);
  EXPECT_NEAR(curve->points[0].cumulative_ratio, 1.0, 1e-12);
  EXPECT_NEAR(curve->points[2].cumulative_ratio, 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(curve->points[2].taught_fraction, 1.0, 1e-12);
  // No teaching inside: the curve starts (and stays) at 0 taught.
  const auto idle = learning_curve(touches, std::span(teaches).first(61));
  ASSERT_TRUE(idle.has_value());
  EXPECT_EQ(idle->points[0].taught, 0u);
  EXPECT_EQ(idle->points[0].cumulative_ratio, 0.0);
  EXPECT_EQ(idle->left_out, 61u);
  // The other reading, asked for: all 61 go to the first touch.
  const auto first = learning_curve(touches, teaches, {300.0, EarlyTeaching::kFirstTouch});
  ASSERT_TRUE(first.has_value());
  EXPECT_EQ(first->points[0].taught, 62u);
  EXPECT_EQ(first->left_out, 0u);
}

TEST(LearningCurveTest, BadInputIsAnError) {
  const std::vector<double> touches{0, 1};
  EXPECT_FALSE(learning_curve(std::vector<double>{}, touches, {1.0}).has_value());
  EXPECT_FALSE(learning_curve(touches, touches, {0.0}).has_value());
  EXPECT_FALSE(learning_curve(touches, touches, {std::nan("")}).has_value());
  EXPECT_FALSE(learning_curve(std::vector<double>{0, std::nan("")}, touches, {1.0}).has_value());
  EXPECT_FALSE(
      learning_curve(touches, std::vector<double>{std::numeric_limits<double>::infinity()}, {1.0})
          .has_value());
}

}  // namespace
}  // namespace tbt::analysis
