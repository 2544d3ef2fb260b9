#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "tbt/analysis/elastic_net.hpp"
#include "test_data.hpp"

namespace tbt::analysis {
namespace {

struct Problem {
  Eigen::MatrixXd x;
  Eigen::VectorXd y;
};

// y = 1 + 2 x_1 - 3 x_4 + noise, 10 inputs of different scales.
Problem sparse_problem(int rows, double noise, unsigned seed = 11) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Problem p{Eigen::MatrixXd(rows, 10), Eigen::VectorXd(rows)};
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < 10; ++j) p.x(i, j) = (1.0 + j) * g(rng) + 0.5 * j;
    p.y(i) = 1.0 + 2.0 * p.x(i, 1) - 3.0 * p.x(i, 4) + noise * g(rng);
  }
  return p;
}

// The optimality (KKT) conditions of the standardised problem, checked independently of the solver:
// for beta_j != 0: (1/N) z_j^T r = lambda ((1-alpha) beta_j + alpha sign(beta_j));
// for beta_j == 0: |(1/N) z_j^T r| <= lambda alpha.
void expect_optimal(const Problem& p, const LinearModel& m, double alpha, double lambda) {
  const double n = static_cast<double>(p.x.rows());
  const Eigen::VectorXd r = p.y - p.x * m.beta - Eigen::VectorXd::Constant(p.y.size(), m.intercept);
  EXPECT_NEAR(r.mean(), 0.0, 1e-8);  // the intercept is optimal
  for (Eigen::Index j = 0; j < p.x.cols(); ++j) {
    const Eigen::ArrayXd centred = p.x.col(j).array() - p.x.col(j).mean();
    const double sd = std::sqrt(centred.square().sum() / n);
    const double b = m.beta(j) * sd;  // standardised coefficient
    const double grad = (centred / sd).matrix().dot(r) / n;
    if (b != 0.0) {
      EXPECT_NEAR(grad, lambda * ((1 - alpha) * b + alpha * (b > 0 ? 1 : -1)), 1e-6) << j;
    } else {
      EXPECT_LE(std::abs(grad), lambda * alpha + 1e-6) << j;
    }
  }
}

TEST(ElasticNetTest, LassoRecoversASparseLinearRelation) {
  const Problem p = sparse_problem(200, 0.01);
  ElasticNetOptions o;
  o.alpha = 1.0;
  o.lambda = 0.01;
  const auto m = fit_elastic_net(p.x, p.y, o);
  ASSERT_TRUE(m.has_value());
  EXPECT_NEAR(m->beta(1), 2.0, 0.02);
  EXPECT_NEAR(m->beta(4), -3.0, 0.02);
  for (int j : {0, 2, 3, 5, 6, 7, 8, 9}) EXPECT_NEAR(m->beta(j), 0.0, 1e-3) << j;
  EXPECT_NEAR(m->intercept, 1.0, 0.05);
  expect_optimal(p, *m, o.alpha, o.lambda);
}

TEST(ElasticNetTest, SolutionsAreOptimalAcrossAlpha) {
  const Problem p = sparse_problem(40, 0.5, 12);
  for (double alpha : {0.0, 0.1, 0.5, 0.9, 1.0}) {
    for (double lambda : {0.0, 0.05, 1.0}) {
      ElasticNetOptions o;
      o.alpha = alpha;
      o.lambda = lambda;
      const auto m = fit_elastic_net(p.x, p.y, o);
      ASSERT_TRUE(m.has_value());
      SCOPED_TRACE(::testing::Message() << "alpha " << alpha << " lambda " << lambda);
      expect_optimal(p, *m, alpha, lambda);
    }
  }
}

TEST(ElasticNetTest, StrongL1PenaltyGivesTheMean) {
  const Problem p = sparse_problem(50, 0.1);
  ElasticNetOptions o;
  o.lambda = 1e6;
  const auto m = fit_elastic_net(p.x, p.y, o);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->beta.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_NEAR(m->intercept, p.y.mean(), 1e-12);
}

TEST(ElasticNetTest, ConstantColumnsGetNoWeight) {
  Problem p = sparse_problem(30, 0.01);
  p.x.col(7).setConstant(0.3);  // never varies (a sensor never pressed at another level)
  p.x.col(8).setZero();
  ElasticNetOptions o;
  o.lambda = 0.001;
  const auto m = fit_elastic_net(p.x, p.y, o);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->beta(7), 0.0);
  EXPECT_EQ(m->beta(8), 0.0);
  // One row only: nothing varies, the prediction is that row's response.
  const auto one = fit_elastic_net(p.x.topRows(1), p.y.head(1), o);
  ASSERT_TRUE(one.has_value());
  EXPECT_NEAR(one->intercept, p.y(0), 1e-12);
}

TEST(ElasticNetTest, MultiResponsePredictor) {
  const Problem p = sparse_problem(100, 0.01);
  Eigen::MatrixXd y(100, 2);
  y.col(0) = p.y;
  y.col(1) = -0.5 * p.x.col(9);
  ElasticNetOptions o;
  o.lambda = 0.001;
  const auto b = fit_linear_predictor(p.x, y, o);
  ASSERT_TRUE(b.has_value());
  ASSERT_EQ(b->rows(), 2);
  ASSERT_EQ(b->cols(), 11);
  EXPECT_NEAR((*b)(0, 2), 2.0, 0.02);  // column 0 is the intercept
  EXPECT_NEAR((*b)(1, 10), -0.5, 0.01);
  const Eigen::VectorXd x = p.x.row(3).transpose();
  EXPECT_NEAR(predict(*b, x)(1), -0.5 * x(9), 0.05);
}

TEST(ElasticNetTest, BadInputIsAnError) {
  const Problem p = sparse_problem(10, 0.1);
  ElasticNetOptions o;
  EXPECT_FALSE(fit_elastic_net(p.x, p.y.head(9), o).has_value());
  EXPECT_FALSE(fit_elastic_net(Eigen::MatrixXd(0, 3), Eigen::VectorXd(0), o).has_value());
  EXPECT_FALSE(fit_elastic_net(Eigen::MatrixXd(4, 0), Eigen::VectorXd(4), o).has_value());
  Problem nan = p;
  nan.x(2, 2) = std::nan("");
  EXPECT_FALSE(fit_elastic_net(nan.x, nan.y, o).has_value());
  nan = p;
  nan.y(0) = std::nan("");
  EXPECT_FALSE(fit_elastic_net(nan.x, nan.y, o).has_value());
  for (double alpha : {-0.1, 1.1, std::nan("")}) {
    ElasticNetOptions bad;
    bad.alpha = alpha;
    EXPECT_FALSE(fit_elastic_net(p.x, p.y, bad).has_value()) << alpha;
  }
  ElasticNetOptions bad;
  bad.lambda = -1.0;
  EXPECT_FALSE(fit_elastic_net(p.x, p.y, bad).has_value());
  EXPECT_FALSE(fit_linear_predictor(p.x, Eigen::MatrixXd(10, 0), o).has_value());

  const auto examples = testing::random_examples(5, 4, 3);
  const std::vector<double> alphas{0.5};
  EXPECT_FALSE(elastic_net_sweep(std::span(examples).first(1), alphas).has_value());
  EXPECT_FALSE(elastic_net_sweep(examples, std::vector<double>{}).has_value());
  EXPECT_FALSE(elastic_net_sweep(examples, std::vector<double>{0.5, 2.0}).has_value());
  EXPECT_FALSE(one_step_predictions(std::vector<Example>{}, o).has_value());
}

// Examples where the change is a sparse linear function of the touch: the one-step predictors
// learn it, so the error falls once enough examples are seen.
std::vector<Example> linear_examples(std::size_t count, std::size_t n, std::size_t m) {
  auto examples = testing::random_examples(count, n, m, 5);
  for (Example& e : examples) {
    for (std::size_t k = 0; k < m; ++k) e.change[k] = 0.0;
    e.change[0] = 0.5 * e.touch[0];
    e.change[1] = -0.4 * e.touch[1] + 0.2 * e.touch[2];
  }
  return examples;
}

TEST(ElasticNetTest, OneStepPredictionsAreHeldOut) {
  const auto examples = linear_examples(40, 5, 4);
  ElasticNetOptions o;
  o.lambda = 1e-4;
  const auto p = one_step_predictions(examples, o);
  ASSERT_TRUE(p.has_value());
  ASSERT_EQ(p->size(), 39u);
  EXPECT_EQ(p->front().example, 1u);
  EXPECT_EQ(p->back().example, 39u);
  // Late predictions are nearly exact; B_e never saw example e + 1.
  const Eigen::Map<const Eigen::VectorXd> target(examples[39].change.data(), 4);
  EXPECT_LT((p->back().prediction - target).norm(), 0.01);
  EXPECT_EQ(p->back().predictor.cols(), 6);
}

TEST(ElasticNetTest, SweepOverAlpha) {
  const auto examples = linear_examples(30, 6, 4);
  const std::vector<double> alphas = linspace(0.0, 1.0, 5);
  ASSERT_EQ(alphas.size(), 5u);
  EXPECT_EQ(alphas.back(), 1.0);
  ElasticNetOptions base;
  base.lambda = 0.001;
  const auto points = elastic_net_sweep(examples, alphas, base);
  ASSERT_TRUE(points.has_value());
  ASSERT_EQ(points->size(), 5u);
  for (const AlphaPoint& a : *points) {
    EXPECT_EQ(a.predictions, 29u);
    EXPECT_GE(a.coefficient_gini, 0.0);
    EXPECT_LE(a.coefficient_gini, 1.0);
    EXPECT_GE(a.prediction_gini, 0.0);
    EXPECT_LT(a.prediction_error, 0.2);
  }
  // The sweep agrees with the single fits it is made of.
  ElasticNetOptions single = base;
  single.alpha = 0.5;
  const auto p = one_step_predictions(examples, single);
  double error = 0.0;
  for (const auto& s : *p) {
    error +=
        (Eigen::Map<const Eigen::VectorXd>(examples[s.example].change.data(), 4) - s.prediction)
            .norm();
  }
  EXPECT_NEAR((*points)[2].prediction_error, error / 29.0, 1e-6);
  const Table t = to_table(*points);
  EXPECT_EQ(t.rows().size(), 5u);
  EXPECT_EQ(t.header().front(), "alpha");
}

TEST(ElasticNetTest, SweepAtThePapersSizeIsQuick) {
  // ~96 examples, 90 sensors, 22 motors (the papers' users), 11 alphas.
  const auto examples = testing::random_examples(96, 90, 22, 9);
  const auto start = std::chrono::steady_clock::now();
  ElasticNetOptions base;
  base.lambda = 0.01;
  const auto points = elastic_net_sweep(examples, linspace(0.0, 1.0, 11), base);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(points.has_value());
  // Printed for the README's figure, not asserted (the machine is shared).
  std::printf("elastic-net sweep, 96 x 90 -> 22, 11 alphas: %.2f s\n", seconds);
  EXPECT_EQ(points->size(), 11u);
}

// Sensors 0 and 1 are always pressed together (identical columns), as a patch's neighbours are:
// the lasso's optima then form a segment (any split of their weight), and which one a solver
// returns used to depend on its warm start and iteration cap.
std::vector<Example> paired_sensor_examples() {
  auto examples = testing::random_examples(30, 5, 3, 21);
  for (std::size_t i = 0; i < examples.size(); ++i) {
    Example& e = examples[i];
    e.touch[1] = e.touch[0];
    e.change[0] = 0.6 * e.touch[0] + 0.01 * std::sin(3.0 * static_cast<double>(i));
    e.change[1] = -0.3 * e.touch[2];
    e.change[2] = 0.0;  // a motor never moved: its rows are zero
  }
  return examples;
}

TEST(ElasticNetTest, TheLassoRowIsTheMinimumNormOptimumWhateverTheWarmStartOrCap) {
  const auto examples = paired_sensor_examples();
  ElasticNetOptions base;
  base.lambda = 0.01;
  const std::vector<double> only_lasso{1.0};
  const std::vector<double> grid = linspace(0.0, 1.0, 11);
  const auto cold = elastic_net_sweep(examples, only_lasso, base);
  const auto warm = elastic_net_sweep(examples, grid, base);
  ElasticNetOptions capped = base;
  capped.max_sweeps = 3;
  const auto short_run = elastic_net_sweep(examples, grid, capped);
  ASSERT_TRUE(cold && warm && short_run);
  const AlphaPoint& a = cold->back();
  for (const AlphaPoint* b : {&warm->back(), &short_run->back()}) {
    EXPECT_NEAR(a.coefficient_gini, b->coefficient_gini, 1e-9);
    EXPECT_NEAR(a.prediction_gini, b->prediction_gini, 1e-9);
    EXPECT_NEAR(a.prediction_error, b->prediction_error, 1e-9);
  }
  // The non-uniqueness is reported: motor 0's fits rest on the pair.
  EXPECT_GT(a.non_unique_fits, 0u);
  EXPECT_EQ(a.fits, 29u * 3u);
  EXPECT_EQ(warm->front().non_unique_fits, 0u) << "ridge is strictly convex";
  // The same optimum as a single cold fit (the keyframe table's unprojected error is made of
  // these): the minimum-norm one splits the pair's weight equally.
  ElasticNetOptions lasso = base;
  lasso.alpha = 1.0;
  const auto p = one_step_predictions(examples, lasso);
  ASSERT_TRUE(p.has_value());
  double error = 0.0;
  for (const auto& s : *p) {
    error +=
        (Eigen::Map<const Eigen::VectorXd>(examples[s.example].change.data(), 3) - s.prediction)
            .norm();
  }
  EXPECT_NEAR(a.prediction_error, error / 29.0, 1e-12);
  const Eigen::MatrixXd& last = p->back().predictor;
  EXPECT_GT(last(0, 1), 0.1);
  EXPECT_NEAR(last(0, 1), last(0, 2), 1e-12);
  // A motor that has not moved in the training examples has a zero row: counted, not given an
  // index (motor 2 never moves; motor 1 not before sensor 2 is first pressed).
  std::size_t zero_rows = 0;
  for (std::size_t e = 1; e < examples.size(); ++e) {
    for (std::size_t k = 0; k < 3; ++k) {
      bool moved = false;
      for (std::size_t i = 0; i < e; ++i) moved = moved || examples[i].change[k] != 0.0;
      if (!moved) ++zero_rows;
    }
  }
  EXPECT_GE(zero_rows, 29u);
  EXPECT_EQ(a.zero_coefficient_rows, zero_rows);
}

TEST(ElasticNetTest, TheSolverFoundOptimumIsStillAvailable) {
  const auto examples = paired_sensor_examples();
  ElasticNetOptions o;
  o.alpha = 1.0;
  o.optimum = LassoOptimum::kSolverFound;
  const auto p = one_step_predictions(examples, o);
  ASSERT_TRUE(p.has_value());
  // Coordinate descent from zero puts the pair's weight on the first sensor only; the fit is
  // still said to have several optima.
  EXPECT_GT(std::abs(p->back().predictor(0, 1) - p->back().predictor(0, 2)), 0.1);
  EXPECT_EQ(p->back().non_unique, 1u) << "motor 0 only";
}

}  // namespace
}  // namespace tbt::analysis
