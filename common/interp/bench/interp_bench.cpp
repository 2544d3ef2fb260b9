// Query latency of the TbT kernel (ExampleSet::predict) against a plain dense Eigen evaluation of
// the same kernel, for the M3-Neony's dimensions: 90 sensors, 24 context (22 joints + 2
// orientation), 22 motors. Prints Markdown tables.
//
//   tbt_interp_bench [max_examples=100000] [seed=1]
//
// Sparse touches model real teaching: an example presses 1-4 sensors clustered on one body part,
// a query 1-5. The dense worst case presses all 90 sensors, so every example passes the subset
// rule. The dense baseline gets every advantage it can precompute (its E x 114 float matrix is
// already normalised) and is written so that Eigen vectorises it.
//
// Latencies are with warm caches (every query set is run once before it is timed).
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "tbt/interp/example_set.hpp"

namespace {

using tbt::interp::Example;
using tbt::interp::ExampleSet;
using tbt::interp::Kernel;
using tbt::interp::Prediction;

constexpr int kSensors = 90;
constexpr int kContext = 24;
constexpr int kMotors = 22;
// Body parts of the shipped model's skin (common/robot/README.md): [begin, end) sensor ids.
constexpr int kParts[][2] = {{0, 18}, {18, 36}, {36, 60}, {60, 70}, {70, 80}, {80, 90}};

struct Generator {
  std::mt19937_64 rng;
  explicit Generator(std::uint64_t seed) : rng(seed) {}

  double uniform(double lo, double hi) { return std::uniform_real_distribution<>(lo, hi)(rng); }
  int integer(int lo, int hi) { return std::uniform_int_distribution<>(lo, hi)(rng); }

  // `count` distinct sensors near each other on one body part.
  std::vector<float> clustered_touch(int count) {
    std::vector<float> t(kSensors, 0.0f);
    const auto& part = kParts[integer(0, std::size(kParts) - 1)];
    const int size = part[1] - part[0];
    const int window = std::min(size, 6);
    const int start = part[0] + integer(0, size - window);
    int pressed = 0;
    while (pressed < count) {
      const int s = start + integer(0, window - 1);
      if (t[s] > 0.0f) continue;
      t[s] = static_cast<float>(uniform(0.05, 1.0));
      ++pressed;
    }
    return t;
  }
  std::vector<double> context() {
    std::vector<double> c(kContext);
    for (int j = 0; j < kMotors; ++j) c[j] = uniform(-1.0, 1.0);
    c[kMotors] = uniform(0.0, 0.3);               // inclination
    c[kMotors + 1] = uniform(-3.14159, 3.14159);  // azimuth
    return c;
  }
  std::vector<double> change() {
    std::vector<double> m(kMotors, 0.0);
    for (int k = integer(1, 4); k > 0; --k) m[integer(0, kMotors - 1)] = uniform(-0.3, 0.3);
    return m;
  }
};

// The same kernel, dense: one E x 114 float matrix (touch and context, both already normalised)
// and an E x 22 float matrix of changes, no masks, no buckets: every example is evaluated over
// all 114 inputs, one row at a time with fixed-size (vectorised) Eigen arrays.
class DenseKernel {
 public:
  static constexpr int kInputs = kSensors + kContext;
  using Rows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  DenseKernel(const ExampleSet& set, const std::vector<Example>& examples)
      : n_(static_cast<Eigen::Index>(examples.size())), input_(n_, kInputs), change_(n_, kMotors) {
    for (int s = 0; s < kSensors; ++s) inv_touch_(s) = static_cast<float>(1.0 / set.touch_scale(s));
    for (int j = 0; j < kContext; ++j) {
      inv_context_(j) = static_cast<float>(1.0 / set.context_scale(j));
    }
    for (Eigen::Index i = 0; i < n_; ++i) {
      const Example& e = examples[static_cast<std::size_t>(i)];
      for (int s = 0; s < kSensors; ++s) input_(i, s) = e.touch[s] * inv_touch_(s);
      for (int j = 0; j < kContext; ++j) {
        input_(i, kSensors + j) = static_cast<float>(e.context[j]) * inv_context_(j);
      }
      for (int j = 0; j < kMotors; ++j) change_(i, j) = static_cast<float>(e.change[j]);
    }
  }

  // M* into out (kMotors).
  void predict(const std::vector<float>& touch, const std::vector<double>& context,
               Eigen::VectorXf& out) const {
    Eigen::Array<float, kSensors, 1> q, q2;
    Eigen::Array<float, kContext, 1> c;
    for (int s = 0; s < kSensors; ++s) {
      q(s) = touch[s] * inv_touch_(s);
      q2(s) = q(s) * q(s);
    }
    for (int j = 0; j < kContext; ++j) c(j) = static_cast<float>(context[j]) * inv_context_(j);
    Eigen::Matrix<float, kMotors, 1> sum = Eigen::Matrix<float, kMotors, 1>::Zero();
    for (Eigen::Index i = 0; i < n_; ++i) {
      const float* row = input_.data() + i * kInputs;
      const Eigen::Map<const Eigen::Array<float, kSensors, 1>> t(row);
      const Eigen::Map<const Eigen::Array<float, kContext, 1>> x(row + kSensors);
      // Arithmetic only, so that Eigen vectorises it: pressed = 1 if t > 0 else 0 (touch is
      // >= 1e-30 when pressed). The subset rule needs no pass of its own: a sensor pressed in
      // the example but not now makes the numerator 0.
      const auto pressed = (t * 1e30f).min(1.0f);
      const float num = (1.0f + pressed * (q - 1.0f)).prod();  // prod over pressed of q_s
      const float den = (t + (1.0f - pressed)).prod();         // prod over pressed of t_s
      const float unmatched = ((1.0f - pressed) * q2).sum();
      const float distance2 = (x - c).square().sum();
      const float w = num / (den * (1.0f + std::sqrt(distance2 + unmatched)));
      sum += w * Eigen::Map<const Eigen::Matrix<float, kMotors, 1>>(change_.data() + i * kMotors);
    }
    out = sum;
  }

  static constexpr std::size_t bytes_per_example() { return sizeof(float) * (kInputs + kMotors); }

 private:
  Eigen::Index n_;
  Rows input_;
  Rows change_;
  Eigen::Array<float, kSensors, 1> inv_touch_;
  Eigen::Array<float, kContext, 1> inv_context_;
};

struct Quantiles {
  double p50 = 0.0;
  double p99 = 0.0;
};

Quantiles quantiles(std::vector<double> us) {
  std::ranges::sort(us);
  const auto at = [&](double q) {
    return us[std::min(us.size() - 1,
                       static_cast<std::size_t>(q * static_cast<double>(us.size())))];
  };
  return {at(0.50), at(0.99)};
}

template <class F>
Quantiles time_each(std::size_t queries, F&& run) {
  for (std::size_t i = 0; i < queries; ++i) run(i);  // warm up: caches hold what a pass needs
  std::vector<double> us(queries);
  for (std::size_t i = 0; i < queries; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    run(i);
    const auto t1 = std::chrono::steady_clock::now();
    us[i] = std::chrono::duration<double, std::micro>(t1 - t0).count();
  }
  return quantiles(std::move(us));
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t max_examples = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 100000;
  const std::uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1;
  const double raw_bytes = kSensors * 4.0 + kContext * 8.0 + kMotors * 8.0;

  std::printf("TbT kernel query latency, microseconds (%d sensors, %d context, %d motors)\n\n",
              kSensors, kContext, kMotors);
  std::printf(
      "| E | touch | TbT p50 | TbT p99 | tbt-avg p50 | tbt-avg p99 | dense p50 | dense p99 | "
      "dense/TbT (p50) | passing examples (mean) | max rel. diff |\n");
  std::printf("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  struct Memory {
    std::size_t e;
    double bytes;
  };
  std::vector<Memory> memory;

  for (std::size_t e = 100; e <= max_examples; e *= 10) {
    Generator gen(seed * 1000003 + e);
    ExampleSet set(kSensors, kContext, kMotors);
    std::vector<Example> examples;
    examples.reserve(e);
    for (std::size_t i = 0; i < e; ++i) {
      examples.push_back(
          {i + 1, gen.clustered_touch(gen.integer(1, 4)), gen.context(), gen.change()});
      if (!set.add(examples.back())) return 1;
    }
    memory.push_back({e, set.bytes_per_example()});
    const DenseKernel dense(set, examples);

    for (const bool all_pressed : {false, true}) {
      const std::size_t queries = all_pressed ? std::max<std::size_t>(20, 200000 / e)
                                              : std::clamp<std::size_t>(20000000 / e, 300, 20000);
      std::vector<std::vector<float>> touches(queries);
      std::vector<std::vector<double>> contexts(queries);
      for (std::size_t q = 0; q < queries; ++q) {
        if (all_pressed) {
          touches[q].resize(kSensors);
          for (float& v : touches[q]) v = static_cast<float>(gen.uniform(0.05, 1.0));
        } else {
          touches[q] = gen.clustered_touch(gen.integer(1, 5));
        }
        contexts[q] = gen.context();
      }
      Prediction p;
      p.change.reserve(kMotors);
      double passing = 0.0;
      const Quantiles tbt = time_each(queries, [&](std::size_t q) {
        if (!set.predict(Kernel::kTbt, touches[q], contexts[q], p)) std::abort();
      });
      // The service's default kernel (averaging: passes over the passing patterns and examples).
      const Quantiles avg = time_each(queries, [&](std::size_t q) {
        if (!set.predict(Kernel::kTbtAverage, touches[q], contexts[q], p)) std::abort();
      });
      Eigen::VectorXf out(kMotors);
      const Quantiles base =
          time_each(queries, [&](std::size_t q) { dense.predict(touches[q], contexts[q], out); });
      // Agreement of the two (the baseline computes in float), relative to the size of the terms
      // summed: sum_i w_i max_j |M_ij| (the result itself may be a near-cancelling sum).
      double max_diff = 0.0;
      for (std::size_t q = 0; q < queries; ++q) {
        if (!set.predict(Kernel::kTbt, touches[q], contexts[q], p)) std::abort();
        passing += static_cast<double>(p.contributions.size());
        dense.predict(touches[q], contexts[q], out);
        double norm = 0.0, diff = 0.0;
        for (const auto& c : p.contributions) {
          const auto& m = examples[c.id - 1].change;
          norm += c.weight * std::abs(*std::ranges::max_element(
                                 m, [](double a, double b) { return std::abs(a) < std::abs(b); }));
        }
        for (int j = 0; j < kMotors; ++j) {
          diff = std::max(diff, std::abs(p.change[j] - static_cast<double>(out(j))));
        }
        if (norm > 0.0) max_diff = std::max(max_diff, diff / norm);
      }
      std::printf("| %zu | %s | %.2f | %.2f | %.2f | %.2f | %.1f | %.1f | %.1fx | %.1f | %.1e |\n",
                  e, all_pressed ? "all 90 (dense)" : "1-5 clustered", tbt.p50, tbt.p99, avg.p50,
                  avg.p99, base.p50, base.p99, base.p50 / tbt.p50, passing / static_cast<double>(queries), max_diff);
      std::fflush(stdout);
    }
  }

  std::printf(
      "\nMemory per example (raw = %d touch floats + %d context doubles + %d change "
      "doubles = %.0f B; the dense baseline holds %zu B)\n\n",
      kSensors, kContext, kMotors, raw_bytes, DenseKernel::bytes_per_example());
  std::printf("| E | bytes/example | vs raw |\n|---:|---:|---:|\n");
  for (const Memory& m : memory) {
    std::printf("| %zu | %.0f | %.2f |\n", m.e, m.bytes, m.bytes / raw_bytes);
  }
  return 0;
}
