#pragma once
// The interpreter's kernel over its database of examples (../shared/DESIGN.md section 4), usable
// without DDS. Examples are stored column-wise with a bit mask of pressed sensors each, so the
// subset rule is checked on masks before any arithmetic, and a query allocates nothing once the
// caller's Prediction buffers have grown to size.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "tbt/core/error.hpp"

namespace tbt::interp {

enum class Kernel {
  kTbt,    // the papers' kernel: subset rule, product of pressure ratios, context + unmatched touch
  kNaive,  // 1 / (1 + ||x* - x_i||) over the whole normalised input, every example contributes
  kKnn,    // plain average of the changes of the k nearest examples (same normalised distance)
};

struct Example {
  std::uint64_t id = 0;
  std::vector<float> touch;     // one intensity per sensor, >= 0; at least one > 0
  std::vector<double> context;  // joint angles, then orientation (inclination, azimuth), [+ CoG velocity]
  std::vector<double> change;   // the stored posture change, one per motor, rad
};

struct Contribution {
  std::uint64_t id = 0;
  double weight = 0.0;
};

// Output of a query, owned by the caller and reused: no allocation once grown.
struct Prediction {
  std::vector<double> change;               // one per motor
  std::vector<Contribution> contributions;  // every example with a non-zero weight, heaviest first
};

class ExampleSet {
 public:
  ExampleSet(std::size_t sensors, std::size_t context, std::size_t motors);

  std::size_t sensors() const;
  std::size_t context_size() const;
  std::size_t motors() const;
  std::size_t size() const;

  // Rejects (and changes nothing) on wrong lengths, a non-finite value, a negative pressure, no
  // sensor pressed, or an id already present.
  Result<void> add(const Example& example);
  // Replaces the stored change of an example (the residual option computes it after adding).
  Result<void> set_change(std::uint64_t id, std::span<const double> change);
  void clear();
  std::optional<Example> get(std::uint64_t id) const;

  // The per-component scale of the normalisation: the standard deviation over the database
  // (a zero spread, or an empty database, counts as 1).
  double touch_scale(std::size_t sensor) const;
  double context_scale(std::size_t index) const;

  // M* = sum_i w_i M_i for the chosen kernel. `exclude` leaves one example out (the residual
  // option predicts "without me"). Rejects wrong lengths and non-finite or negative input.
  Result<void> predict(Kernel kernel, std::span<const float> touch, std::span<const double> context,
                       Prediction& out, int knn_k = 3,
                       std::optional<std::uint64_t> exclude = std::nullopt) const;

  // Bytes held per example (for the memory benchmark), amortised.
  double bytes_per_example() const;

 private:
  // (implementation-defined members)
};

}  // namespace tbt::interp
