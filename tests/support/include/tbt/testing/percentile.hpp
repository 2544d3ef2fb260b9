#pragma once
// The p-quantile (p in [0, 1], nearest rank from below) of a benchmark's samples; NaN for none.
#include <algorithm>
#include <cmath>
#include <vector>

namespace tbt::testing {

inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * v.size()))];
}

}  // namespace tbt::testing
