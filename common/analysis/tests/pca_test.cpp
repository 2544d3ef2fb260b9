#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "tbt/analysis/pca.hpp"
#include "test_data.hpp"

namespace tbt::analysis {
namespace {

// E examples whose changes are random combinations of 3 fixed directions in R^8, and whose
// postures lie in the same 3-dimensional subspace.
std::vector<Example> rank3_examples(std::size_t count) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::MatrixXd basis = Eigen::MatrixXd::NullaryExpr(8, 3, [&] { return g(rng); });
  std::vector<Example> out(count);
  for (Example& e : out) {
    e.touch = {1.0, 0.0};
    const Eigen::VectorXd c = basis * Eigen::Vector3d(g(rng), g(rng), g(rng));
    const Eigen::VectorXd p = basis * Eigen::Vector3d(g(rng), g(rng), g(rng));
    e.change.assign(c.data(), c.data() + c.size());
    e.posture.assign(p.data(), p.data() + p.size());
  }
  return out;
}

TEST(PcaTest, DirectionsAreOrthonormalAndOrdered) {
  Eigen::MatrixXd rows(4, 3);
  rows << 3, 0, 0,  //
      -3, 0, 0,     //
      0, 1, 0,      //
      0, -1, 0;
  PcaOptions span;
  span.complete_basis = false;
  const auto v = principal_directions(rows, span);
  ASSERT_TRUE(v.has_value());
  ASSERT_EQ(v->cols(), 2);                        // rank 2
  EXPECT_NEAR(std::abs((*v)(0, 0)), 1.0, 1e-12);  // largest spread first
  EXPECT_NEAR(std::abs((*v)(1, 1)), 1.0, 1e-12);
  EXPECT_TRUE((v->transpose() * *v).isIdentity(1e-12));
  const auto full = principal_directions(rows);  // the paper's default: a full basis
  ASSERT_EQ(full->cols(), 3);
  EXPECT_TRUE((full->transpose() * *full).isIdentity(1e-12));
  EXPECT_EQ(principal_directions(Eigen::MatrixXd(0, 3), span)->cols(), 0);
  EXPECT_EQ(principal_directions(Eigen::MatrixXd(0, 3))->cols(), 3);
}

TEST(PcaTest, CentringChangesTheDirections) {
  // Points on the line x = 5 (varying y): uncentred, the first direction is near x (the offset);
  // centred, it is exactly y.
  Eigen::MatrixXd rows(3, 2);
  rows << 5, -1,  //
      5, 0,       //
      5, 1;
  const auto plain = principal_directions(rows);
  EXPECT_GT(std::abs((*plain)(0, 0)), 0.9);
  PcaOptions centred;
  centred.centre = true;
  centred.complete_basis = false;
  const auto c = principal_directions(rows, centred);
  ASSERT_EQ(c->cols(), 1);
  EXPECT_NEAR(std::abs((*c)(1, 0)), 1.0, 1e-12);
}

TEST(PcaTest, ReconstructionErrorIsTheInfinityNorm) {
  Eigen::MatrixXd dirs(3, 1);
  dirs << 1, 0, 0;
  const auto e = reconstruction_errors(Eigen::Vector3d(4, -2, 1), dirs);
  ASSERT_TRUE(e.has_value());
  // q = 1 removes x; q = 2, 3 have no more directions.
  EXPECT_NEAR((*e)(0), 2.0, 1e-12);
  EXPECT_NEAR((*e)(1), 2.0, 1e-12);
  EXPECT_NEAR((*e)(2), 2.0, 1e-12);
  EXPECT_NEAR((*reconstruction_errors(Eigen::Vector3d(4, -2, 1), Eigen::MatrixXd(3, 0)))(0), 4.0,
              1e-12);
  EXPECT_FALSE(reconstruction_errors(Eigen::Vector2d(1, 1), dirs).has_value());
  EXPECT_FALSE(reconstruction_errors(Eigen::Vector3d(1, std::nan(""), 1), dirs).has_value());
}

TEST(PcaTest, Rank3DataIsReconstructedFromThreeDimensions) {
  const auto examples = rank3_examples(30);
  PcaOptions span;
  span.complete_basis = false;
  const auto t = reconstruction_error_table(examples, postures_before_examples(examples), span);
  ASSERT_TRUE(t.has_value());
  ASSERT_EQ(t->all_examples_mean.size(), 8);
  // A.E.: every example in the 3-dimensional span of all of them.
  EXPECT_GT(t->all_examples_mean(1), 0.1);
  for (int q = 3; q <= 8; ++q) EXPECT_LT(t->all_examples_mean(q - 1), 1e-9) << q;
  // P.E.: once three earlier examples span the subspace (e >= 3), from q = 3 on.
  for (Eigen::Index e = 3; e < 30; ++e) {
    for (int q = 3; q <= 8; ++q) EXPECT_LT(t->previous_examples(e, q - 1), 1e-9) << e << " " << q;
  }
  EXPECT_GT(t->previous_examples(2, 7), 0.01);          // two earlier examples do not span it
  EXPECT_TRUE(std::isnan(t->previous_examples(0, 0)));  // no previous example
  EXPECT_EQ(t->previous_examples_count, 29u);
  EXPECT_EQ(t->all_examples_count, 30u);
  // P.P.: the postures span the same subspace; from example 1 on there are >= 3 postures.
  EXPECT_EQ(t->previous_postures_count, 30u);
  for (Eigen::Index e = 1; e < 30; ++e) EXPECT_LT(t->previous_postures(e, 2), 1e-9) << e;
  // Errors never grow with q.
  for (int q = 1; q < 8; ++q) {
    EXPECT_LE(t->all_examples_mean(q), t->all_examples_mean(q - 1) + 1e-12);
    EXPECT_LE(t->previous_examples_mean(q), t->previous_examples_mean(q - 1) + 1e-12);
  }
}

TEST(PcaTest, CompleteBasisGivesZeroAtFullDimension) {
  // Random full-rank data: without completion the early P.E. rows keep an error at q = m.
  const auto examples = testing::random_examples(12, 3, 6);
  PcaOptions span;
  span.complete_basis = false;
  const auto plain = reconstruction_error_table(examples, postures_before_examples(examples), span);
  ASSERT_TRUE(plain.has_value());
  EXPECT_GT(plain->previous_examples_mean(5), 0.01);
  EXPECT_LT(plain->all_examples_mean(5), 1e-12);
  // The default is the paper's: 0.0 at q = m in every column.
  const auto full = reconstruction_error_table(examples, postures_before_examples(examples));
  EXPECT_LT(full->previous_examples_mean(5), 1e-12);
  EXPECT_LT(full->previous_postures_mean(5), 1e-12);
}

TEST(PcaTest, PosturesBeforeExamples) {
  const auto examples = testing::random_examples(4, 2, 3);
  const auto p = postures_before_examples(examples);
  ASSERT_EQ(p.size(), 4u);
  for (std::size_t e = 0; e < 4; ++e) EXPECT_EQ(p[e].rows(), static_cast<Eigen::Index>(2 * e + 1));
  // Before example 1: posture 0, posture 0 + change 0, posture 1.
  EXPECT_NEAR(p[1](1, 2), examples[0].posture[2] + examples[0].change[2], 1e-15);
  EXPECT_NEAR(p[1](2, 0), examples[1].posture[0], 1e-15);
  auto unknown = examples;
  for (auto& e : unknown) e.posture.clear();
  for (const auto& m : postures_before_examples(unknown)) EXPECT_EQ(m.rows(), 0);
  // Without postures, P.P. is NaN and left out.
  const auto t = reconstruction_error_table(unknown, postures_before_examples(unknown));
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->previous_postures_count, 0u);
  EXPECT_TRUE(std::isnan(t->previous_postures_mean(0)));
  const Table table = to_table(*t, 180.0 / 3.14159265358979);
  EXPECT_EQ(table.header(), (std::vector<std::string>{"q", "P.E.", "A.E.", "P.P."}));
  ASSERT_EQ(table.rows().size(), 3u);
  EXPECT_EQ(table.rows()[0][3], "nan");
}

TEST(PcaTest, BadInputIsAnError) {
  const auto examples = testing::random_examples(4, 2, 3);
  EXPECT_FALSE(reconstruction_error_table(std::vector<Example>{}, {}).has_value());
  // postures_before of the wrong length, wrong width, NaN.
  EXPECT_FALSE(reconstruction_error_table(examples, std::vector<Eigen::MatrixXd>(3)).has_value());
  std::vector<Eigen::MatrixXd> wide(4, Eigen::MatrixXd::Zero(2, 5));
  EXPECT_FALSE(reconstruction_error_table(examples, wide).has_value());
  std::vector<Eigen::MatrixXd> nan(4, Eigen::MatrixXd::Zero(2, 3));
  nan[2](1, 1) = std::nan("");
  EXPECT_FALSE(reconstruction_error_table(examples, nan).has_value());
  EXPECT_FALSE(principal_directions(Eigen::MatrixXd(2, 0)).has_value());
  Eigen::MatrixXd bad = Eigen::MatrixXd::Ones(2, 2);
  bad(0, 1) = std::nan("");
  EXPECT_FALSE(principal_directions(bad).has_value());
}

}  // namespace
}  // namespace tbt::analysis
