// Query latency of the TbT kernel (ExampleSet::predict) against a plain dense Eigen evaluation of
// the same kernel, for the M3-Neony's dimensions: 90 sensors, 24 context (22 joints + 2
// orientation), 22 motors. Prints Markdown tables.
//
//   tbt_interp_bench [max_examples=100000] [seed=1] [max_interpreter_examples=10000]
//
// A second table times the whole Interpreter (kernel, derived and split parts, refinements) for
// the shipped robot description, in four configurations in the same run: Options{} (derived
// parts split and shared, near patches), the same without near patches, derived parts only, and
// no parts (the baseline of its ratios; neither reads near patches). Up to
// max_interpreter_examples (10^2, 10^3, 10^4; 0 skips the table) taught examples are loaded
// through Interpreter::add, as a database load does, then teach and interpret are timed at that
// size. Why: the parts are kept up to date on every add and teach, and that work grows with what
// is taught, unlike a query's.
//
// Sparse touches model real teaching: an example presses 1-4 sensors clustered on one body part,
// a query 1-5. The dense worst case presses all 90 sensors, so every example passes the subset
// rule. The dense baseline gets every advantage it can precompute (its E x 114 float matrix is
// already normalised) and is written so that Eigen vectorises it.
//
// Latencies are with warm caches (every query set is run once before it is timed).
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "tbt/interp/example_set.hpp"
#include "tbt/interp/interpreter.hpp"
#include "tbt/robot/description.hpp"

namespace {

using tbt::interp::Example;
using tbt::interp::ExampleSet;
using tbt::interp::Interpreter;
using tbt::interp::Kernel;
using tbt::interp::Options;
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

// Which of kParts sensor `s` is on.
int body_part(std::size_t s) {
  int part = 0;
  while (static_cast<int>(s) >= kParts[part][1]) ++part;
  return part;
}

// The examples of a database as teaching grows one: clustered touches of 1-4 sensors of one body
// part, and one in four two taught touches of 1-2 sensors on different body parts pressed
// together, meaning the two changes summed. Why the combinations: derived and split parts arise
// where a taught touch holds another taught pattern, or where it is first taught whole.
class TaughtGenerator {
 public:
  explicit TaughtGenerator(std::uint64_t seed) : gen_(seed) {}

  Example next(std::uint64_t id) {
    if (small_.size() >= 2 && gen_.integer(0, 3) == 0) {
      for (int attempt = 0; attempt < 8; ++attempt) {
        const Example& a = small_[static_cast<std::size_t>(gen_.integer(0, small_.size() - 1))];
        const Example& b = small_[static_cast<std::size_t>(gen_.integer(0, small_.size() - 1))];
        if (first_part(a) == first_part(b)) continue;
        Example both{id, a.touch, gen_.context(), a.change};
        for (int s = 0; s < kSensors; ++s) both.touch[s] = std::max(both.touch[s], b.touch[s]);
        for (int j = 0; j < kMotors; ++j) both.change[j] += b.change[j];
        return both;
      }
    }
    Example e{id, gen_.clustered_touch(gen_.integer(1, 4)), gen_.context(), gen_.change()};
    if (std::ranges::count_if(e.touch, [](float v) { return v > 0.0f; }) <= 2) small_.push_back(e);
    return e;
  }
  std::vector<float> query() { return gen_.clustered_touch(gen_.integer(1, 5)); }
  std::vector<double> context() { return gen_.context(); }

 private:
  static int first_part(const Example& e) {
    return body_part(static_cast<std::size_t>(
        std::ranges::find_if(e.touch, [](float v) { return v > 0.0f; }) - e.touch.begin()));
  }
  Generator gen_;
  std::vector<Example> small_;
};

struct InterpreterRow {
  double load_ms = 0.0;
  Quantiles teach;
  Quantiles interpret;
  std::size_t derived = 0;
  std::size_t split = 0;
};

double median(std::vector<double> v) {
  std::ranges::sort(v);
  return v[v.size() / 2];
}

// The whole Interpreter at `examples` taught examples, one configuration: load (median of at
// least `loads` repetitions), teach (each on a copy of the loaded interpreter, so every sample sees
// the same `examples`) and sparse interpret.
InterpreterRow time_interpreter(const tbt::robot::Description& robot, const Options& options,
                                const std::vector<Example>& examples,
                                const std::vector<Example>& teachings,
                                const std::vector<std::vector<float>>& touches,
                                const std::vector<std::vector<double>>& contexts, int loads) {
  InterpreterRow row;
  std::vector<double> load_ms;
  std::optional<Interpreter> loaded;
  // A load of a few milliseconds is repeated until 200 ms have passed (at most 25 times), so
  // that the baseline of the ratios is not one noisy sample.
  double spent_ms = 0.0;
  for (int rep = 0; rep < loads || (spent_ms < 200.0 && rep < 25); ++rep) {
    loaded.emplace(robot, options);
    const auto t0 = std::chrono::steady_clock::now();
    for (const Example& e : examples) {
      if (!loaded->add(e)) std::abort();
    }
    const auto t1 = std::chrono::steady_clock::now();
    load_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    spent_ms += load_ms.back();
  }
  row.load_ms = median(std::move(load_ms));
  row.derived = loaded->derived().size();
  row.split = loaded->split().size();

  std::vector<double> teach_us;
  for (const Example& e : teachings) {
    Interpreter copy = *loaded;
    const auto t0 = std::chrono::steady_clock::now();
    if (!copy.teach(e.id, e.touch, e.context, e.change)) std::abort();
    const auto t1 = std::chrono::steady_clock::now();
    teach_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  row.teach = quantiles(std::move(teach_us));

  Prediction p;
  row.interpret = time_each(touches.size(), [&](std::size_t q) {
    if (!loaded->interpret(touches[q], contexts[q], p)) std::abort();
  });
  return row;
}

// "value" for the baseline, "value (ratio x)" for the others.
std::string against(double value, double base, bool is_base, const char* format) {
  char v[64];
  std::snprintf(v, sizeof v, format, value);
  if (is_base) return v;
  char out[96];
  if (base > 0.0) {
    std::snprintf(out, sizeof out, "%s (%.2fx)", v, value / base);
  } else {
    std::snprintf(out, sizeof out, "%s (-)", v);
  }
  return out;
}

void interpreter_table(std::size_t max_examples, std::uint64_t seed) {
  const tbt::robot::Description& robot = tbt::robot::Description::shipped();
  if (robot.sensor_count() != kSensors || robot.motor_count() != kMotors) {
    std::fprintf(stderr, "the shipped robot has %zu sensors and %zu motors, the bench %d and %d\n",
                 robot.sensor_count(), robot.motor_count(), kSensors, kMotors);
    std::exit(1);
  }
  struct Config {
    const char* name;
    Options options;
  };
  Options damped;
  damped.damp_unexplained = true;
  Options every;
  every.majority_meaning = false;
  Options uncompleted;
  uncompleted.complete_patterns = false;
  Options no_near;
  no_near.near_patches = false;
  Options derive_only = no_near;
  derive_only.split_parts = false;
  derive_only.share_parts = false;
  Options no_parts = derive_only;
  no_parts.derive_parts = false;
  const Config configs[] = {
      {"default (Options{})", Options{}},    {"default, every example", every},
      {"default, damped", damped},           {"default, no complete_patterns", uncompleted},
      {"default, no near_patches", no_near}, {"derive_parts only", derive_only},
      {"no parts (baseline)", no_parts}};
  constexpr std::size_t kConfigs = std::size(configs);
  constexpr std::size_t kBase = kConfigs - 1;

  std::printf(
      "\nInterpreter (shipped robot \"%s\"): load = E examples through Interpreter::add, then "
      "teach (each on a copy of the loaded interpreter) and interpret (1-5 clustered sensors) at "
      "that size; microseconds unless said; (x) = against no parts, same run\n\n",
      robot.name().c_str());
  std::printf(
      "| E | options | load ms | load us/example | teach p50 | teach p99 | interpret p50 | "
      "interpret p99 | derived parts | split parts |\n");
  std::printf("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  std::vector<std::array<double, kConfigs>> load_ms;
  std::vector<std::size_t> sizes;
  for (std::size_t e = 100; e <= max_examples && e <= 10000; e *= 10) {
    TaughtGenerator gen(seed * 1000003 + e + 7);
    std::vector<Example> examples;
    for (std::size_t i = 0; i < e; ++i) examples.push_back(gen.next(i + 1));
    // Each teaching copies the loaded interpreter first (untimed), so fewer at 10^4.
    const std::size_t teach_count = e >= 10000 ? 300 : 500;
    std::vector<Example> teachings;
    for (std::size_t i = 0; i < teach_count; ++i) teachings.push_back(gen.next(e + i + 1));
    const std::size_t queries = 5000;
    std::vector<std::vector<float>> touches(queries);
    std::vector<std::vector<double>> contexts(queries);
    for (std::size_t q = 0; q < queries; ++q) {
      touches[q] = gen.query();
      contexts[q] = gen.context();
    }
    const int loads = e <= 100 ? 15 : e <= 1000 ? 5 : 3;
    std::array<InterpreterRow, kConfigs> rows;
    // The baseline first: its numbers are on every other row.
    for (std::size_t c = kConfigs; c-- > 0;) {
      rows[c] = time_interpreter(robot, configs[c].options, examples, teachings, touches, contexts,
                                 loads);
    }
    const InterpreterRow& b = rows[kBase];
    for (std::size_t c = 0; c < kConfigs; ++c) {
      const InterpreterRow& r = rows[c];
      const bool base = c == kBase;
      std::printf("| %zu | %s | %s | %s | %s | %s | %s | %s | %zu | %zu |\n", e, configs[c].name,
                  against(r.load_ms, b.load_ms, base, "%.1f").c_str(),
                  against(1000.0 * r.load_ms / static_cast<double>(e),
                          1000.0 * b.load_ms / static_cast<double>(e), base, "%.1f")
                      .c_str(),
                  against(r.teach.p50, b.teach.p50, base, "%.1f").c_str(),
                  against(r.teach.p99, b.teach.p99, base, "%.1f").c_str(),
                  against(r.interpret.p50, b.interpret.p50, base, "%.2f").c_str(),
                  against(r.interpret.p99, b.interpret.p99, base, "%.2f").c_str(), r.derived,
                  r.split);
    }
    std::fflush(stdout);
    std::array<double, kConfigs> ms;
    for (std::size_t c = 0; c < kConfigs; ++c) ms[c] = rows[c].load_ms;
    load_ms.push_back(ms);
    sizes.push_back(e);
  }
  if (sizes.size() < 2) return;
  // Linear loading grows 10x per 10x examples; more says each add costs more as the database
  // grows (quadratic loading would grow 100x).
  std::printf("\nLoad time growth per 10x examples (10.0 = linear)\n\n| options |");
  for (std::size_t i = 1; i < sizes.size(); ++i) {
    std::printf(" %zu -> %zu |", sizes[i - 1], sizes[i]);
  }
  std::printf("\n|---|");
  for (std::size_t i = 1; i < sizes.size(); ++i) std::printf("---:|");
  std::printf("\n");
  for (std::size_t c = 0; c < kConfigs; ++c) {
    std::printf("| %s |", configs[c].name);
    for (std::size_t i = 1; i < sizes.size(); ++i) {
      std::printf(" %.1f |", load_ms[i][c] / load_ms[i - 1][c]);
    }
    std::printf("\n");
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::size_t max_examples = argc > 1 ? std::strtoull(argv[1], nullptr, 10) : 100000;
  const std::uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1;
  const std::size_t max_interpreter_examples =
      argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 10000;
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
                  avg.p99, base.p50, base.p99, base.p50 / tbt.p50,
                  passing / static_cast<double>(queries), max_diff);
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
  std::fflush(stdout);
  if (max_interpreter_examples >= 100) interpreter_table(max_interpreter_examples, seed);
  return 0;
}
