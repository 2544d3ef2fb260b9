#pragma once
// Gini index as a sparsity measure, paper 002 (A study on the use of tactile instructions...,
// section 3.2 and Table 1), which is Hurley & Rickard's ("Comparing measures of sparsity", 2009):
// with g = |f| sorted in increasing order (g_1 <= ... <= g_n),
//   G(f) = 1 - 2 sum_{l=1..n} ( |g_l| / ||f||_1 ) ( (n - l + 1/2) / n )
// G = 0 for a constant vector; a one-hot vector gives 1 - 1/n (not 1: the paper's "ranging from 0
// to 1" is the limit n -> infinity); gini_normalised() rescales by n / (n - 1) so that one-hot is
// exactly 1. G is scale-invariant and ignores signs. Undefined for an all-zero vector (0 / 0).
// Table 1 reports avg_i G(touch_i) and avg_i G(M_i) over a user's examples (mean_gini()).
//
// Zero vectors: a vector computed to be zero is often zero only up to rounding (an intercept of
// -3e-21 beside exact zeros), and scale invariance would give it the index of a one-hot vector,
// maximally sparse. So a vector whose largest |value| is at most kGiniZeroTolerance (1e-12, in
// the vector's units: rad, fractions of full scale) counts as zero: no index, counted apart.
#include <Eigen/Core>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "tbt/analysis/example.hpp"
#include "tbt/analysis/table.hpp"
#include "tbt/core/error.hpp"

namespace tbt::analysis {

inline constexpr double kGiniZeroTolerance = 1e-12;

// Errors: empty, non-finite values, a zero vector (every |value| <= zero_tolerance, >= 0).
Result<double> gini(std::span<const double> f, double zero_tolerance = kGiniZeroTolerance);
// G n / (n - 1); a vector of one value is 0. Errors as gini().
Result<double> gini_normalised(std::span<const double> f,
                               double zero_tolerance = kGiniZeroTolerance);

// Whether f counts as a zero vector (no index) under the tolerance.
bool is_zero_vector(std::span<const double> f, double zero_tolerance = kGiniZeroTolerance);

struct GiniSummary {
  double mean = 0.0;        // mean G over the rows that have one (NaN when none has)
  std::size_t count = 0;    // rows in the mean
  std::size_t skipped = 0;  // zero rows (G undefined, see kGiniZeroTolerance), left out
};

// Mean Gini index over the rows of `rows`. Errors: no columns, a non-finite value.
Result<GiniSummary> mean_gini(const Eigen::MatrixXd& rows,
                              double zero_tolerance = kGiniZeroTolerance);

struct ExampleGini {
  GiniSummary touch;   // avg_i G(touch_i)
  GiniSummary change;  // avg_i G(M_i)
};
// Errors: an invalid set, a negative tolerance.
Result<ExampleGini> example_gini(std::span<const Example> examples,
                                 double zero_tolerance = kGiniZeroTolerance);

// Table 1: first column the quantity, then one column per user (in the given order): the two
// means, then how many zero vectors each left out ("zero touch vectors", "zero change vectors").
Table gini_table(const std::vector<std::pair<std::string, ExampleGini>>& per_user,
                 int precision = 2);

}  // namespace tbt::analysis
