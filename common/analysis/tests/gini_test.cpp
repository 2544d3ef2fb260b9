#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "tbt/analysis/gini.hpp"
#include "test_data.hpp"

namespace tbt::analysis {
namespace {

TEST(GiniTest, OneHotIsOneMinusOneOverN) {
  for (std::size_t n : {2u, 5u, 22u, 90u}) {
    std::vector<double> f(n, 0.0);
    f[n / 2] = 3.0;
    EXPECT_NEAR(*gini(f), 1.0 - 1.0 / static_cast<double>(n), 1e-12) << n;
    EXPECT_NEAR(*gini_normalised(f), 1.0, 1e-12) << n;
  }
  // Tends to 1 with n (the paper's "1 for a distribution concentrated at a single point").
  std::vector<double> big(100000, 0.0);
  big[7] = 1.0;
  EXPECT_GT(*gini(big), 0.9999);
}

TEST(GiniTest, ConstantVectorIsZero) {
  EXPECT_NEAR(*gini(std::vector<double>(22, 0.7)), 0.0, 1e-12);
  EXPECT_NEAR(*gini(std::vector<double>{-2.0, 2.0, 2.0, -2.0}), 0.0, 1e-12);  // signs ignored
  EXPECT_NEAR(*gini_normalised(std::vector<double>(5, 1.0)), 0.0, 1e-12);
  EXPECT_EQ(*gini_normalised(std::vector<double>{4.0}), 0.0);
}

TEST(GiniTest, HandComputedValueAndInvariances) {
  // g = (0, 0, 1, 1): 1 - 2 [ (1/2)(1.5/4) + (1/2)(0.5/4) ] = 0.5.
  const std::vector<double> f{1.0, 0.0, 1.0, 0.0};
  EXPECT_NEAR(*gini(f), 0.5, 1e-12);
  EXPECT_NEAR(*gini(std::vector<double>{0.0, -7.0, 0.0, 7.0}), 0.5, 1e-12);  // scale, sign
  // (1, 2, 3): sum |g_l|/6 (3 - l + 1/2)/3 = (2.5 + 3 + 1.5) / 18 = 7/18; G = 1 - 14/18.
  EXPECT_NEAR(*gini(std::vector<double>{3.0, 1.0, 2.0}), 1.0 - 14.0 / 18.0, 1e-12);
  // Sparser is higher.
  EXPECT_GT(*gini(std::vector<double>{0, 0, 0, 5}), *gini(std::vector<double>{0, 0, 5, 5}));
}

TEST(GiniTest, BadInputIsAnError) {
  EXPECT_FALSE(gini(std::vector<double>{}).has_value());
  EXPECT_FALSE(gini(std::vector<double>{0.0, 0.0}).has_value());  // 0 / 0
  EXPECT_FALSE(gini(std::vector<double>{1.0, std::nan("")}).has_value());
  EXPECT_FALSE(gini(std::vector<double>{1.0, std::numeric_limits<double>::infinity()}).has_value());
  EXPECT_FALSE(gini_normalised(std::vector<double>{}).has_value());
}

TEST(GiniTest, MeanOverRowsSkipsAllZeroRows) {
  Eigen::MatrixXd rows(3, 4);
  rows << 1, 0, 0, 0,  //
      0, 0, 0, 0,      //
      1, 1, 1, 1;
  const auto s = mean_gini(rows);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->count, 2u);
  EXPECT_EQ(s->skipped, 1u);
  EXPECT_NEAR(s->mean, (0.75 + 0.0) / 2.0, 1e-12);
  EXPECT_FALSE(mean_gini(Eigen::MatrixXd(2, 0)).has_value());
  rows(0, 0) = std::nan("");
  EXPECT_FALSE(mean_gini(rows).has_value());
}

TEST(GiniTest, ExamplesTouchAndChange) {
  std::vector<Example> examples(2);
  examples[0].touch = {0, 0, 0.5, 0};
  examples[0].change = {0, 0.2};
  examples[1].touch = {0.5, 0.5, 0.5, 0.5};
  examples[1].change = {0, 0};  // no change: left out
  const auto g = example_gini(examples);
  ASSERT_TRUE(g.has_value());
  EXPECT_NEAR(g->touch.mean, 0.75 / 2.0, 1e-12);
  EXPECT_NEAR(g->change.mean, 0.5, 1e-12);
  EXPECT_EQ(g->change.skipped, 1u);
  const Table t = gini_table({{"A", *g}, {"B", *g}});
  EXPECT_EQ(t.header(), (std::vector<std::string>{"quantity", "A", "B"}));
  ASSERT_EQ(t.rows().size(), 4u);
  EXPECT_EQ(t.rows()[1][1], "0.50");
  // How many zero vectors each mean left out.
  EXPECT_EQ(t.rows()[2], (std::vector<std::string>{"zero touch vectors", "0", "0"}));
  EXPECT_EQ(t.rows()[3], (std::vector<std::string>{"zero change vectors", "1", "1"}));
  // Every digit, for a CSV.
  const Table full = gini_table({{"A", *g}}, kFullPrecision);
  EXPECT_EQ(std::stod(full.rows()[0][1]), g->touch.mean);
  EXPECT_FALSE(example_gini(std::vector<Example>{}).has_value());
}

// A coefficient row computed as zero is often zero only up to rounding: an intercept of -3e-21
// beside exact zeros. Scale invariance would give it 1 - 1/n, the sparsest index there is.
TEST(GiniTest, AVectorZeroUpToRoundingIsAZeroVector) {
  std::vector<double> row(23, 0.0);
  row[0] = -3e-21;
  EXPECT_TRUE(is_zero_vector(row));
  EXPECT_FALSE(gini(row).has_value());
  Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(2, 23);
  rows(0, 0) = -3e-21;
  rows(1, 4) = 0.2;
  const auto s = mean_gini(rows);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->skipped, 1u);
  EXPECT_EQ(s->count, 1u);
  // The tolerance is stated and can be changed: 1e-12 in the vector's units by default.
  EXPECT_EQ(kGiniZeroTolerance, 1e-12);
  EXPECT_NEAR(*gini(row, 0.0), 1.0 - 1.0 / 23.0, 1e-12);
  row[0] = 2e-12;  // above the tolerance: a real value
  EXPECT_FALSE(is_zero_vector(row));
  EXPECT_TRUE(gini(row).has_value());
  EXPECT_FALSE(gini(row, -1.0).has_value());
  EXPECT_FALSE(mean_gini(rows, std::nan("")).has_value());
}

}  // namespace
}  // namespace tbt::analysis
