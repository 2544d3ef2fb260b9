#include "tbt/analysis/gini.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace tbt::analysis {

bool is_zero_vector(std::span<const double> f, double zero_tolerance) {
  return std::ranges::all_of(f, [&](double v) { return std::abs(v) <= zero_tolerance; });
}

Result<double> gini(std::span<const double> f, double zero_tolerance) {
  if (f.empty()) return make_error("Gini index of an empty vector");
  if (!(zero_tolerance >= 0.0) || !std::isfinite(zero_tolerance))
    return make_error("Gini index: the zero tolerance must be finite and >= 0");
  std::vector<double> g(f.size());
  double l1 = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (!std::isfinite(f[i])) return make_error("Gini index of a vector with a non-finite value");
    g[i] = std::abs(f[i]);
    l1 += g[i];
  }
  if (!(l1 > 0.0) || is_zero_vector(f, zero_tolerance))
    return make_error("Gini index of a zero vector (undefined)");
  std::ranges::sort(g);
  const auto n = static_cast<double>(g.size());
  double sum = 0.0;
  for (std::size_t l = 0; l < g.size(); ++l) {
    // l is 0-based here: (n - (l+1) + 1/2) = n - l - 1/2.
    sum += (g[l] / l1) * ((n - static_cast<double>(l) - 0.5) / n);
  }
  return 1.0 - 2.0 * sum;
}

Result<double> gini_normalised(std::span<const double> f, double zero_tolerance) {
  auto g = gini(f, zero_tolerance);
  if (!g) return g;
  if (f.size() < 2) return 0.0;
  const auto n = static_cast<double>(f.size());
  return *g * n / (n - 1.0);
}

Result<GiniSummary> mean_gini(const Eigen::MatrixXd& rows, double zero_tolerance) {
  if (rows.cols() == 0) return make_error("Gini index of vectors of length 0");
  if (!rows.allFinite()) return make_error("Gini index of data with a non-finite value");
  if (!(zero_tolerance >= 0.0) || !std::isfinite(zero_tolerance))
    return make_error("Gini index: the zero tolerance must be finite and >= 0");
  GiniSummary out;
  double sum = 0.0;
  std::vector<double> row(static_cast<std::size_t>(rows.cols()));
  for (Eigen::Index r = 0; r < rows.rows(); ++r) {
    for (Eigen::Index c = 0; c < rows.cols(); ++c) row[static_cast<std::size_t>(c)] = rows(r, c);
    auto g = gini(row, zero_tolerance);
    if (!g) {  // finite, so a zero vector: undefined, left out
      ++out.skipped;
      continue;
    }
    sum += *g;
    ++out.count;
  }
  out.mean = out.count > 0 ? sum / static_cast<double>(out.count)
                           : std::numeric_limits<double>::quiet_NaN();
  return out;
}

Result<ExampleGini> example_gini(std::span<const Example> examples, double zero_tolerance) {
  if (auto ok = validate(examples); !ok) return std::unexpected(ok.error());
  TBT_TRY(touch, mean_gini(touch_matrix(examples), zero_tolerance));
  TBT_TRY(change, mean_gini(change_matrix(examples), zero_tolerance));
  return ExampleGini{touch, change};
}

Table gini_table(const std::vector<std::pair<std::string, ExampleGini>>& per_user, int precision) {
  std::vector<std::string> header{"quantity"};
  std::vector<std::string> touch{"avg G(touch)"};
  std::vector<std::string> change{"avg G(change)"};
  std::vector<std::string> zero_touch{"zero touch vectors"};
  std::vector<std::string> zero_change{"zero change vectors"};
  for (const auto& [user, g] : per_user) {
    header.push_back(user);
    touch.push_back(format_number(g.touch.mean, precision));
    change.push_back(format_number(g.change.mean, precision));
    zero_touch.push_back(std::to_string(g.touch.skipped));
    zero_change.push_back(std::to_string(g.change.skipped));
  }
  Table out(std::move(header));
  (void)out.add_row(std::move(touch));
  (void)out.add_row(std::move(change));
  (void)out.add_row(std::move(zero_touch));
  (void)out.add_row(std::move(zero_change));
  return out;
}

}  // namespace tbt::analysis
