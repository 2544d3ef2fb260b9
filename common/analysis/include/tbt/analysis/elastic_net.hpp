#pragma once
// Elastic-net linear predictors from touch to motor change, paper 002 (A study on the use of
// tactile instructions..., section 3.2, eq. (2)-(3), Figs. 5-7).
//
// For each motor k, (b, beta) minimise (the glmnet form)
//   1/(2N) sum_i ( y_i - b - beta^T x_i )^2 + lambda [ (1 - alpha)/2 ||beta||_2^2 + alpha
//   ||beta||_1 ]
// by cyclic coordinate descent (covariance updates, warm starts). With `standardise` (the default,
// as glmnet) each input column is centred and divided by its population standard deviation over
// the N training rows before the fit, the penalty applies to those standardised coefficients, and
// the returned (b, beta) are on the original scale. A column constant over the training rows (a
// sensor never pressed) gets beta = 0. lambda is in the units of the response; alpha in [0, 1]:
// 0 is ridge, 1 the lasso.
//
// The sweep reproduces the paper's evaluation, which is one-step-ahead held out (prequential), not
// cross-validated: predictor B_e (m x (n+1), row k = [b_k beta_k^T]) is trained on examples
// 1 ... e and tested on example e + 1, for e = 1 ... E-1:
//   p_{e+1}   = B_e [1; I_{e+1}]
//   eps_{e+1} = || M_{e+1} - p_{e+1} ||_2                                       (eq. 3)
// and for each alpha it reports the means over e of: the Gini index of the rows of B_e (each row
// with its intercept, as the paper writes B_e^(k); averaged over the rows k, then over e; an
// zero row is left out and counted), the Gini index of p_{e+1} (zero predictions left out and
// counted; zero as in gini.hpp, kGiniZeroTolerance), eps_{e+1}.
//
// Several optima: without a ridge term (alpha = 1, or lambda = 0) the objective is not strictly
// convex, and when sensors are always pressed together (identical or collinear standardised
// columns) the optima form a set: any split of the weight among them. Every optimum has the same
// fit and the same gradient; they are the solutions b on the equicorrelation set E = { j :
// |gradient_j| = lambda alpha } of G_EE b = c_E - lambda alpha s_E with sign(b_j) in {0, s_j}.
// LassoOptimum::kMinimumNorm (the default) returns the one of least Euclidean norm on the
// standardised scale (unique; the pair's weight split equally), so the result does not depend on
// the warm start or the iteration cap; kSolverFound keeps whatever coordinate descent reached.
// Either way a fit whose optimum is not unique (its support's Gram matrix singular) is counted.
#include <Eigen/Core>
#include <span>
#include <vector>

#include "tbt/analysis/example.hpp"
#include "tbt/analysis/table.hpp"
#include "tbt/core/error.hpp"

namespace tbt::analysis {

enum class LassoOptimum {
  kMinimumNorm,  // among several optima, the least-norm one (reproducible)
  kSolverFound,  // the optimum coordinate descent reached (depends on the warm start)
};

struct ElasticNetOptions {
  double alpha = 1.0;
  double lambda = 0.01;
  bool standardise = true;
  int max_sweeps = 10000;   // over all coordinates, per fit
  double tolerance = 1e-9;  // stop when no coefficient moves the fit by more (response units)
  LassoOptimum optimum = LassoOptimum::kMinimumNorm;  // only matters without a ridge term
};

// alpha in [0, 1], lambda >= 0, both finite; max_sweeps >= 1; tolerance > 0.
Result<void> validate(const ElasticNetOptions& options);

struct LinearModel {
  double intercept = 0.0;
  Eigen::VectorXd beta;
  bool non_unique = false;  // other optima exist (see "Several optima")
};

// x: N x n, y: N. Errors: N = 0, n = 0, mismatched sizes, non-finite values, invalid options.
Result<LinearModel> fit_elastic_net(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                    const ElasticNetOptions& options);

// One model per column of y (N x m), the standardisation shared: the m x (n+1) predictor B whose
// row k is [b_k beta_k^T]. Errors as fit_elastic_net().
Result<Eigen::MatrixXd> fit_linear_predictor(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
                                             const ElasticNetOptions& options);

// B [1; x]. Sizes are the caller's contract (B has x.size() + 1 columns).
Eigen::VectorXd predict(const Eigen::MatrixXd& predictor, const Eigen::VectorXd& x);

struct OneStepPrediction {
  std::size_t example = 0;     // index (0-based) of the example predicted: e + 1 in the paper
  Eigen::MatrixXd predictor;   // B_e, trained on the examples before `example`
  Eigen::VectorXd prediction;  // p_{e+1}
  std::size_t non_unique = 0;  // motors whose fit has several optima
};
// For every example but the first. Errors: an invalid set (one example gives none), options.
Result<std::vector<OneStepPrediction>> one_step_predictions(std::span<const Example> examples,
                                                            const ElasticNetOptions& options);

struct AlphaPoint {
  double alpha = 0.0;
  double coefficient_gini = 0.0;          // Fig. 5
  double prediction_gini = 0.0;           // Fig. 6
  double prediction_error = 0.0;          // Fig. 7: mean eps_{e+1}
  std::size_t predictions = 0;            // E - 1
  std::size_t zero_coefficient_rows = 0;  // rows of the B_e left out of the coefficient Gini
  std::size_t zero_predictions = 0;       // p_{e+1} left out of the prediction Gini
  std::size_t fits = 0;                   // (E - 1) m: one per motor and e
  std::size_t non_unique_fits = 0;        // of those, with several optima
};
// One point per alpha (base supplies lambda and the solver settings; its alpha is ignored).
// Errors: an invalid set or one example only, no alphas, an alpha outside [0, 1], options.
Result<std::vector<AlphaPoint>> elastic_net_sweep(std::span<const Example> examples,
                                                  std::span<const double> alphas,
                                                  const ElasticNetOptions& base = {});

// n evenly spaced values from first to last inclusive (n = 1: first).
std::vector<double> linspace(double first, double last, std::size_t n);

// Columns "alpha", "coefficient_gini", "prediction_gini", "prediction_error",
// "zero_coefficient_rows", "zero_predictions", "fits", "non_unique_fits" (the counts as integers).
Table to_table(std::span<const AlphaPoint> points, int precision = 4);

}  // namespace tbt::analysis
