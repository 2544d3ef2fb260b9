#include "tbt/interp/example_set.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace tbt::interp {
namespace {

// A spread below this (std 1e-12) is rounding, not data: it counts as zero, i.e. scale 1.
constexpr double kMinVariance = 1e-24;

// kTbtNormalised scales a pattern's weights up by at most this much: far from every taught
// context a touch keeps at least half its size instead of fading as 1 / (1 + d). Why a cap: the
// residual option stores corrections of the other examples, which are right only near where they
// were taught, and scaling them up without bound carried them everywhere. The teachers' sweep
// (teach/README.md) over caps 1.5, 2, 3, 5 and none: 416, 388, 360, 337, 340 teachings, the
// session's ratio falling by half in 15, 15, 8, 11, 10 of 20 runs; 2 is the default's.
constexpr double kMaxScaleUp = 2.0;

// kTbtNormalised works out which passing patterns are maximal pairwise, for touches made of at
// most this many distinct taught patterns (any touch of up to 6 sensors qualifies).
constexpr std::size_t kMaxExplainedPatterns = 64;

// kTbtAverage weighs the examples of one pattern by (1 + d_c)^-p, relative to the nearest. The
// teachers' sweep (teach/README.md) over p = 1, 2, 4, 8, 16: 1276, 1184, 1070, 1034, 1013
// teachings in 20 runs; 8 keeps a blend between examples at comparable distances (16 is all
// but the nearest example alone).
constexpr double kAverageSharpness = 8.0;

// set_pattern_scales: two examples of a pattern have the same meaning when their changes are
// within 60 degrees; the fit reads the latest this many examples of a pattern; the candidate
// widenings of the same-meaning span and factors on the squared scales, the first (the global
// scales) kept unless the best of the others predicts the examples left out 10 % better.
constexpr double kSameMeaningCos = 0.5;
constexpr std::size_t kMaxFitExamples = 128;
constexpr std::array<double, 4> kWidenings{0.0, 0.25, 1.0, 4.0};
constexpr std::array<double, 2> kSharpenings{1.0, 0.25};
constexpr double kFitMargin = 0.9;

// set_majority_meaning: two examples of a pattern agree when their changes are within 37 degrees;
// the closest this many examples of a pattern vote. Why 0.8 and a closeness squared: the train
// split of the teachers' population (teach/README.md) over cosines 0, 0.5, 0.8, 0.9, 0.95 and the
// closeness to the powers 0 (a count), 1, 2, 4, 8: -0.30, -0.80, -0.92, -0.86, -0.82 points of
// corrections per touch at power 2; -0.72, -0.75, -0.80, -0.82, -0.69 at cosine 0.5.
constexpr double kAgreeCos = 0.8;
constexpr std::size_t kMaxVoters = 32;

// x^kAverageSharpness by three squarings (std::pow doubled the dense query's cost).
double sharpened(double x) {
  static_assert(kAverageSharpness == 8.0);
  x *= x;
  x *= x;
  return x * x;
}

std::uint64_t mix(std::uint64_t x) {  // splitmix64 finaliser: ids are often sequential
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// std::format is not in this toolchain's library (GCC 12).
template <class... Args>
std::string cat(const Args&... args) {
  std::ostringstream out;
  (out << ... << args);
  return out.str();
}

// floor > 0: max(spread, floor), a zero spread included (see set_context_floor).
double scale_from(double sum, double sum2, double n, double floor = 0.0) {
  const double mean = n > 0.0 ? sum / n : 0.0;
  const double var = n > 0.0 ? sum2 / n - mean * mean : 0.0;
  if (floor > 0.0) return std::max(var > kMinVariance ? std::sqrt(var) : 0.0, floor);
  return var > kMinVariance ? std::sqrt(var) : 1.0;
}

template <class T>
bool all_finite(std::span<const T> values) {
  return std::ranges::all_of(values, [](T v) { return std::isfinite(v); });
}

template <class T>
std::size_t bytes_of(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

// Heaviest first; equal weights by id so that the order never depends on insertion history.
// (A lambda, not a function, so that the sort inlines it.)
constexpr auto heavier = [](const Contribution& a, const Contribution& b) {
  return a.weight != b.weight ? a.weight > b.weight : a.id < b.id;
};

// sum_j ((a_j - b_j) * inv_j)^2 with four partial sums: one running sum would chain every
// addition's latency (this is the hot loop of a query).
inline double scaled_distance2(const double* a, const double* b, const double* inv, std::size_t n) {
  std::array<double, 4> d2{};
  std::size_t j = 0;
  for (; j + 4 <= n; j += 4) {
    for (std::size_t u = 0; u < 4; ++u) {
      const double d = (a[j + u] - b[j + u]) * inv[j + u];
      d2[u] += d * d;
    }
  }
  for (; j < n; ++j) {
    const double d = (a[j] - b[j]) * inv[j];
    d2[0] += d * d;
  }
  return (d2[0] + d2[1]) + (d2[2] + d2[3]);
}

// Heaviest first, ties by id, in linear time for the large outputs (a dense touch, the naive
// kernel): an LSD radix sort on the upper 32 bits of the weights (non-negative doubles order
// like their bit patterns), then an insertion pass for weights equal in those bits, which the
// radix sort left nearly in place. Needs capacity for 2 n: the upper half is its buffer.
void sort_heaviest_first(std::vector<Contribution>& v) {
  const std::size_t n = v.size();
  if (n < 64) {
    std::ranges::sort(v, heavier);
    return;
  }
  v.resize(2 * n);
  Contribution* from = v.data();
  Contribution* to = from + n;
  const auto key = [](const Contribution& c) {
    return ~static_cast<std::uint32_t>(std::bit_cast<std::uint64_t>(c.weight) >> 32);
  };
  std::array<std::array<std::uint32_t, 256>, 4> count{};
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t k = key(from[i]);
    for (std::size_t d = 0; d < 4; ++d) ++count[d][(k >> (8 * d)) & 255];
  }
  for (std::size_t d = 0; d < 4; ++d) {
    if (std::ranges::find(count[d], n) != count[d].end()) continue;  // one digit for all
    std::uint32_t offset = 0;
    for (std::uint32_t& c : count[d]) offset += std::exchange(c, offset);
    for (std::size_t i = 0; i < n; ++i) to[count[d][(key(from[i]) >> (8 * d)) & 255]++] = from[i];
    std::swap(from, to);
  }
  if (from != v.data()) std::copy(from, from + n, v.data());
  v.resize(n);
  for (std::size_t i = 1; i < n; ++i) {
    if (!heavier(v[i], v[i - 1])) continue;
    const Contribution c = v[i];
    std::size_t j = i;
    for (; j > 0 && heavier(c, v[j - 1]); --j) v[j] = v[j - 1];
    v[j] = c;
  }
}

}  // namespace

ExampleSet::ExampleSet(std::size_t sensors, std::size_t context, std::size_t motors)
    : sensors_(sensors), context_size_(context), motors_(motors), words_((sensors + 63) / 64) {
  // Sensor indices are stored as 16 bits (the robot has 90).
  if (sensors > std::numeric_limits<std::uint16_t>::max()) {
    throw std::invalid_argument("ExampleSet: at most 65535 sensors");
  }
  buckets_.resize(sensors_);
  touch_sum_.assign(sensors_, 0.0);
  touch_sum2_.assign(sensors_, 0.0);
  context_ref_.assign(context_size_, 0.0);
  context_sum_.assign(context_size_, 0.0);
  context_sum2_.assign(context_size_, 0.0);
  inv_touch_scale_.assign(sensors_, 1.0);
  inv_context_scale_.assign(context_size_, 1.0);
  query_scaled_.assign(sensors_, 0.0);
  explained_.assign(words_, 0);
  bucket_start_.assign(sensors_ + 1, 0);
  query_mask_.assign(words_, 0);
  query_pressed_.reserve(sensors_);
  vote_norm_.assign(kMaxVoters, 0.0);
  vote_support_.assign(kMaxVoters, 0.0);
  vote_closeness_.assign(kMaxVoters, 0.0);
}

std::size_t ExampleSet::sensors() const {
  return sensors_;
}
std::size_t ExampleSet::context_size() const {
  return context_size_;
}
std::size_t ExampleSet::motors() const {
  return motors_;
}
std::size_t ExampleSet::size() const {
  return size_;
}

namespace {
std::size_t bucket_of(std::uint64_t location) {
  return (location >> 32) - 1;
}
std::size_t index_of(std::uint64_t location) {
  return location & 0xffffffffULL;
}
}  // namespace

std::uint64_t ExampleSet::locate(std::uint64_t id) const {
  if (id_slots_.empty()) return 0;
  const std::size_t mask = id_slots_.size() - 1;
  for (std::size_t slot = mix(id) & mask;; slot = (slot + 1) & mask) {
    const std::uint64_t entry = id_slots_[slot];
    if (entry == 0 || buckets_[bucket_of(entry)].ids[index_of(entry)] == id) return entry;
  }
}

void ExampleSet::insert_id(std::uint64_t id, std::uint64_t location) {
  // Keep the table at most half full so probes stay short; rehash by doubling.
  if ((size_ + 1) * 2 > id_slots_.size()) {
    std::vector<std::uint64_t> slots(std::max<std::size_t>(16, id_slots_.size() * 2), 0);
    const std::size_t mask = slots.size() - 1;
    for (std::size_t b = 0; b < buckets_.size(); ++b) {
      for (std::size_t i = 0; i < buckets_[b].ids.size(); ++i) {
        std::size_t slot = mix(buckets_[b].ids[i]) & mask;
        while (slots[slot] != 0) slot = (slot + 1) & mask;
        slots[slot] = (static_cast<std::uint64_t>(b + 1) << 32) | i;
      }
    }
    id_slots_.swap(slots);
  }
  const std::size_t mask = id_slots_.size() - 1;
  std::size_t slot = mix(id) & mask;
  while (id_slots_[slot] != 0) slot = (slot + 1) & mask;
  id_slots_[slot] = location;
}

Result<void> ExampleSet::add(const Example& example) {
  if (example.touch.size() != sensors_ || example.context.size() != context_size_ ||
      example.change.size() != motors_) {
    return make_error(cat("example ", example.id, ": lengths touch ", example.touch.size(),
                          " context ", example.context.size(), " change ", example.change.size(),
                          ", expected ", sensors_, " ", context_size_, " ", motors_));
  }
  if (!all_finite<float>(example.touch) || !all_finite<double>(example.context) ||
      !all_finite<double>(example.change)) {
    return make_error(cat("example ", example.id, ": a value is not finite"));
  }
  std::size_t pressed = 0;
  for (std::size_t s = 0; s < sensors_; ++s) {
    if (example.touch[s] < 0.0f) {
      return make_error(cat("example ", example.id, ": sensor ", s, " has a negative pressure ",
                            example.touch[s]));
    }
    if (example.touch[s] > 0.0f) ++pressed;
  }
  if (pressed == 0) return make_error(cat("example ", example.id, ": no sensor pressed"));
  if (locate(example.id) != 0) {
    return make_error(cat("example ", example.id, ": id already present"));
  }
  std::size_t lowest = 0;
  while (!(example.touch[lowest] > 0.0f)) ++lowest;
  Bucket& b = buckets_[lowest];
  if (b.ids.size() >= std::numeric_limits<std::uint32_t>::max() ||
      b.pressed_sensor.size() + pressed >= std::numeric_limits<std::uint32_t>::max()) {
    return make_error("example set is full");
  }

  // Everything validated: from here on nothing can fail (short of memory).
  const std::size_t index = b.ids.size();
  if (passing_.size() < index + 1) {
    const std::size_t grown = std::max<std::size_t>(64, 2 * (index + 1));
    passing_.resize(grown);
    passing_weight_.resize(grown);
    passing_distance_.resize(grown);
    vote_order_.resize(grown);
    vote_agrees_.resize(grown);
  }
  b.ids.push_back(example.id);
  const std::size_t mask_at = b.masks.size();
  b.masks.resize(mask_at + words_, 0);
  for (std::size_t s = lowest; s < sensors_; ++s) {
    const float v = example.touch[s];
    if (!(v > 0.0f)) continue;
    b.pressed_sensor.push_back(static_cast<std::uint16_t>(s));
    b.pressed_value.push_back(v);
    b.masks[mask_at + s / 64] |= std::uint64_t{1} << (s % 64);
    touch_sum_[s] += v;
    touch_sum2_[s] += static_cast<double>(v) * v;
  }
  const std::uint64_t* own_mask = b.masks.data() + mask_at;
  std::size_t pattern = 0;
  const std::size_t patterns = b.pattern_masks.size() / words_;
  while (pattern < patterns &&
         !std::equal(own_mask, own_mask + words_, b.pattern_masks.data() + pattern * words_)) {
    ++pattern;
  }
  if (pattern == patterns) {
    b.pattern_masks.insert(b.pattern_masks.end(), own_mask, own_mask + words_);
    b.pattern_span.resize(b.pattern_span.size() + context_size_, 0.0);
    b.pattern_widen.push_back(0.0);
    b.pattern_sharpen.push_back(1.0);
    if (pattern_inv_.size() < (patterns + 1) * context_size_) {
      pattern_inv_.resize(2 * (patterns + 1) * context_size_);
    }
    if (pattern_kappa_.size() < patterns + 1) {
      pattern_kappa_.resize(2 * (patterns + 1));
      pattern_maximal_.resize(2 * (patterns + 1));
      pattern_nearest_.resize(2 * (patterns + 1));
      vote_start_.resize(2 * (patterns + 1) + 1);
    }
    ++total_patterns_;
    if (passing_patterns_.size() < total_patterns_ * words_) {
      passing_patterns_.resize(2 * total_patterns_ * words_);
      passing_pattern_ref_.resize(2 * total_patterns_);
      passing_maximal_.resize(2 * total_patterns_);
    }
  }
  b.pattern.push_back(static_cast<std::uint32_t>(pattern));
  b.pressed_begin.push_back(static_cast<std::uint32_t>(b.pressed_sensor.size()));
  b.context.insert(b.context.end(), example.context.begin(), example.context.end());
  b.change.insert(b.change.end(), example.change.begin(), example.change.end());
  if (size_ == 0) context_ref_ = example.context;
  for (std::size_t j = 0; j < context_size_; ++j) {
    const double d = example.context[j] - context_ref_[j];
    context_sum_[j] += d;
    context_sum2_[j] += d * d;
  }
  insert_id(example.id, (static_cast<std::uint64_t>(lowest + 1) << 32) | index);
  ++size_;

  // The count changed, so every scale did: O(dimension).
  const auto n = static_cast<double>(size_);
  for (std::size_t s = 0; s < sensors_; ++s) {
    inv_touch_scale_[s] = 1.0 / scale_from(touch_sum_[s], touch_sum2_[s], n);
  }
  update_context_scales();
  if (pattern_scales_) fit_pattern(b, pattern);
  return {};
}

void ExampleSet::set_pattern_scales(bool on) {
  pattern_scales_ = on;
  for (Bucket& b : buckets_) {
    for (std::size_t p = 0; p < b.pattern_widen.size(); ++p) {
      if (on) {
        fit_pattern(b, p);
      } else {
        std::fill_n(b.pattern_span.begin() + static_cast<std::ptrdiff_t>(p * context_size_),
                    context_size_, 0.0);
        b.pattern_widen[p] = 0.0;
        b.pattern_sharpen[p] = 1.0;
      }
    }
  }
}

void ExampleSet::pattern_inverse_scales(const Bucket& b, std::size_t p, double* inv) const {
  const double widen = b.pattern_widen[p];
  const double sharpen = b.pattern_sharpen[p];
  const double* span = b.pattern_span.data() + p * context_size_;
  for (std::size_t j = 0; j < context_size_; ++j) {
    const double global = 1.0 / inv_context_scale_[j];
    inv[j] = 1.0 / std::sqrt(sharpen * (global * global + widen * span[j]));
  }
}

void ExampleSet::fit_pattern(Bucket& b, std::size_t p) {
  std::vector<std::size_t> members;
  for (std::size_t i = 0; i < b.ids.size(); ++i) {
    if (b.pattern[i] == p) members.push_back(i);
  }
  if (members.size() > kMaxFitExamples) {
    members.erase(members.begin(), members.end() - static_cast<std::ptrdiff_t>(kMaxFitExamples));
  }
  const std::size_t n = members.size();
  const double* change = b.change.data();
  const double* context = b.context.data();
  const auto norm = [&](std::size_t i) {
    double s2 = 0.0;
    for (std::size_t j = 0; j < motors_; ++j)
      s2 += change[i * motors_ + j] * change[i * motors_ + j];
    return std::sqrt(s2);
  };
  double* span = b.pattern_span.data() + p * context_size_;
  std::fill_n(span, context_size_, 0.0);
  std::vector<double> norms(n);
  for (std::size_t a = 0; a < n; ++a) norms[a] = norm(members[a]);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t c = a + 1; c < n; ++c) {
      if (!(norms[a] > 0.0) || !(norms[c] > 0.0)) continue;
      double dot = 0.0;
      for (std::size_t j = 0; j < motors_; ++j) {
        dot += change[members[a] * motors_ + j] * change[members[c] * motors_ + j];
      }
      if (dot < kSameMeaningCos * norms[a] * norms[c]) continue;
      for (std::size_t j = 0; j < context_size_; ++j) {
        const double d =
            context[members[a] * context_size_ + j] - context[members[c] * context_size_ + j];
        span[j] = std::max(span[j], d * d);
      }
    }
  }
  b.pattern_widen[p] = 0.0;
  b.pattern_sharpen[p] = 1.0;
  if (n < 3) return;  // one left out, one left: every scale predicts the same
  // Pressure ratios between two examples of the pattern (the same sensors, in the same order):
  // the geometric mean, as the kernel scales them.
  std::vector<double> ratio(n * n, 1.0);
  const std::uint32_t width = b.pressed_begin[members[0] + 1] - b.pressed_begin[members[0]];
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t c = 0; c < n; ++c) {
      double logs = 0.0;
      for (std::uint32_t k = 0; k < width; ++k) {
        logs += std::log(static_cast<double>(b.pressed_value[b.pressed_begin[members[a]] + k])) -
                std::log(static_cast<double>(b.pressed_value[b.pressed_begin[members[c]] + k]));
      }
      ratio[a * n + c] = std::exp(logs / width);
    }
  }
  std::vector<double> inv(context_size_);
  std::vector<double> falloff(n);
  std::vector<double> predicted(motors_);
  double global = 0.0;
  double best = std::numeric_limits<double>::infinity();
  double chosen_widen = 0.0;
  double chosen_sharpen = 1.0;
  for (const double sharpen : kSharpenings) {
    for (const double widen : kWidenings) {
      b.pattern_widen[p] = widen;
      b.pattern_sharpen[p] = sharpen;
      pattern_inverse_scales(b, p, inv.data());
      double error = 0.0;
      for (std::size_t a = 0; a < n; ++a) {
        double nearest = std::numeric_limits<double>::infinity();
        for (std::size_t c = 0; c < n; ++c) {
          if (c == a) continue;
          falloff[c] = 1.0 + std::sqrt(scaled_distance2(context + members[a] * context_size_,
                                                        context + members[c] * context_size_,
                                                        inv.data(), context_size_));
          nearest = std::min(nearest, falloff[c]);
        }
        std::ranges::fill(predicted, 0.0);
        double sum = 0.0;
        for (std::size_t c = 0; c < n; ++c) {
          if (c == a) continue;
          const double w = sharpened(nearest / falloff[c]);
          sum += w;
          for (std::size_t j = 0; j < motors_; ++j) {
            predicted[j] += w * ratio[a * n + c] * change[members[c] * motors_ + j];
          }
        }
        for (std::size_t j = 0; j < motors_; ++j) {
          const double e = change[members[a] * motors_ + j] - predicted[j] / sum;
          error += e * e;
        }
      }
      if (widen == kWidenings[0] && sharpen == kSharpenings[0]) {
        global = error;
      } else if (error < best) {
        best = error;
        chosen_widen = widen;
        chosen_sharpen = sharpen;
      }
    }
  }
  // The global scales unless the best of the others predicts better by the margin.
  if (!(best < kFitMargin * global)) {
    chosen_widen = 0.0;
    chosen_sharpen = 1.0;
  }
  b.pattern_widen[p] = chosen_widen;
  b.pattern_sharpen[p] = chosen_sharpen;
}

void ExampleSet::update_context_scales() {
  const auto n = static_cast<double>(size_);
  for (std::size_t j = 0; j < context_size_; ++j) {
    const double floor = j + tail_ >= context_size_ ? tail_floor_ : context_floor_;
    inv_context_scale_[j] = 1.0 / scale_from(context_sum_[j], context_sum2_[j], n, floor);
  }
}

void ExampleSet::set_context_floor(double floor) {
  set_context_floor(floor, floor, 0);
}

void ExampleSet::set_context_floor(double floor, double tail_floor, std::size_t tail) {
  if (!(floor >= 0.0) || !std::isfinite(floor) || !(tail_floor >= 0.0) ||
      !std::isfinite(tail_floor) || tail > context_size_) {
    throw std::invalid_argument(
        "ExampleSet::set_context_floor: floors must be finite and >= 0, the tail within the "
        "context");
  }
  context_floor_ = floor;
  tail_floor_ = tail_floor;
  tail_ = tail;
  update_context_scales();
}

Result<void> ExampleSet::set_change(std::uint64_t id, std::span<const double> change) {
  if (change.size() != motors_) {
    return make_error(cat("set_change ", id, ": ", change.size(), " values, expected ", motors_));
  }
  if (!all_finite(change)) return make_error(cat("set_change ", id, ": not finite"));
  const std::uint64_t at = locate(id);
  if (at == 0) return make_error(cat("set_change ", id, ": no such example"));
  Bucket& b = buckets_[bucket_of(at)];
  std::ranges::copy(change, b.change.begin() + static_cast<std::ptrdiff_t>(index_of(at) * motors_));
  return {};
}

void ExampleSet::clear() {
  for (Bucket& b : buckets_) b = Bucket{};
  passing_.clear();
  total_patterns_ = 0;
  size_ = 0;
  id_slots_.clear();
  std::ranges::fill(touch_sum_, 0.0);
  std::ranges::fill(touch_sum2_, 0.0);
  std::ranges::fill(context_ref_, 0.0);
  std::ranges::fill(context_sum_, 0.0);
  std::ranges::fill(context_sum2_, 0.0);
  std::ranges::fill(inv_touch_scale_, 1.0);
  update_context_scales();
}

std::optional<Example> ExampleSet::get(std::uint64_t id) const {
  const std::uint64_t at = locate(id);
  if (at == 0) return std::nullopt;
  const Bucket& b = buckets_[bucket_of(at)];
  const std::size_t i = index_of(at);
  Example e;
  e.id = id;
  e.touch.assign(sensors_, 0.0f);
  for (std::uint32_t k = b.pressed_begin[i]; k < b.pressed_begin[i + 1]; ++k) {
    e.touch[b.pressed_sensor[k]] = b.pressed_value[k];
  }
  const auto c0 = b.context.begin() + static_cast<std::ptrdiff_t>(i * context_size_);
  e.context.assign(c0, c0 + static_cast<std::ptrdiff_t>(context_size_));
  const auto m0 = b.change.begin() + static_cast<std::ptrdiff_t>(i * motors_);
  e.change.assign(m0, m0 + static_cast<std::ptrdiff_t>(motors_));
  return e;
}

double ExampleSet::touch_scale(std::size_t sensor) const {
  return 1.0 / inv_touch_scale_.at(sensor);
}
double ExampleSet::context_scale(std::size_t index) const {
  return 1.0 / inv_context_scale_.at(index);
}

double ExampleSet::load_query(std::span<const float> touch) const {
  std::ranges::fill(query_mask_, 0);
  query_pressed_.clear();
  double sum2 = 0.0;
  for (std::size_t s = 0; s < sensors_; ++s) {
    const double q = static_cast<double>(touch[s]) * inv_touch_scale_[s];
    query_scaled_[s] = q;
    if (touch[s] > 0.0f) {
      query_mask_[s / 64] |= std::uint64_t{1} << (s % 64);
      query_pressed_.push_back(static_cast<std::uint16_t>(s));
      sum2 += q * q;  // ascending s: the same order as each example's pressed list
    }
  }
  return sum2;
}

// ||x* - x_i||^2 over the whole normalised input, touching only the example's pressed sensors:
// the query's other pressed sensors enter through query_sq minus the part the example covers.
double ExampleSet::full_distance2(const Bucket& b, std::size_t i, std::span<const double> context,
                                  double query_sq) const {
  double covered = 0.0;
  double own = 0.0;
  for (std::uint32_t k = b.pressed_begin[i]; k < b.pressed_begin[i + 1]; ++k) {
    const std::size_t s = b.pressed_sensor[k];
    const double q = query_scaled_[s];
    const double d = q - static_cast<double>(b.pressed_value[k]) * inv_touch_scale_[s];
    own += d * d;
    covered += q * q;
  }
  return own + std::max(0.0, query_sq - covered) +
         scaled_distance2(context.data(), b.context.data() + i * context_size_,
                          inv_context_scale_.data(), context_size_);
}

Result<double> ExampleSet::pattern_context_scale(std::span<const float> pattern,
                                                 std::size_t index) const {
  if (pattern.size() != sensors_ || index >= context_size_) {
    return make_error(cat("pattern_context_scale: ", pattern.size(), " touch values, index ", index,
                          "; expected ", sensors_, " and below ", context_size_));
  }
  load_query(pattern);
  if (query_pressed_.empty()) return make_error("pattern_context_scale: no sensor pressed");
  const Bucket& b = buckets_[query_pressed_.front()];
  for (std::size_t p = 0; p < b.pattern_widen.size(); ++p) {
    if (!std::equal(query_mask_.begin(), query_mask_.end(), b.pattern_masks.begin() + p * words_)) {
      continue;
    }
    std::vector<double> inv(context_size_);
    pattern_inverse_scales(b, p, inv.data());
    return 1.0 / inv[index];
  }
  return make_error("pattern_context_scale: no such taught pattern");
}

Result<ExampleSet::Cover> ExampleSet::cover(std::span<const float> touch, bool strict) const {
  if (touch.size() != sensors_) {
    return make_error(cat("cover: ", touch.size(), " touch values, expected ", sensors_));
  }
  if (!all_finite(touch) || std::ranges::any_of(touch, [](float v) { return v < 0.0f; })) {
    return make_error("cover: a pressure is negative or not finite");
  }
  load_query(touch);
  Cover out;
  out.covered.assign(sensors_, 0);
  std::vector<std::uint64_t> covered(words_, 0);
  const std::uint64_t* qmask = query_mask_.data();
  for (const std::uint16_t s : query_pressed_) {
    const Bucket& b = buckets_[s];
    for (std::size_t p = 0; p < b.pattern_masks.size() / words_; ++p) {
      const std::uint64_t* pm = b.pattern_masks.data() + p * words_;
      bool inside = true;
      for (std::size_t w = 0; w < words_; ++w) inside = inside && (pm[w] & ~qmask[w]) == 0;
      if (!inside) continue;
      const bool whole = std::equal(pm, pm + words_, qmask);
      out.whole = out.whole || whole;
      if (strict && whole) continue;
      for (std::size_t w = 0; w < words_; ++w) covered[w] |= pm[w];
    }
  }
  for (const std::uint16_t s : query_pressed_) out.covered[s] = (covered[s / 64] >> (s % 64)) & 1U;
  return out;
}

bool ExampleSet::is_pattern(std::span<const float> touch) const {
  if (touch.size() != sensors_) return false;
  load_query(touch);
  if (query_pressed_.empty()) return false;
  // A pattern lives in the bucket of its lowest pressed sensor.
  const Bucket& b = buckets_[query_pressed_.front()];
  for (std::size_t p = 0; p < b.pattern_masks.size() / words_; ++p) {
    const std::uint64_t* pm = b.pattern_masks.data() + p * words_;
    if (std::equal(pm, pm + words_, query_mask_.data())) return true;
  }
  return false;
}

bool ExampleSet::has_strict_superset(const std::uint64_t* mask, std::size_t patterns) const {
  for (std::size_t q = 0; q < patterns; ++q) {
    const std::uint64_t* other = passing_patterns_.data() + q * words_;
    bool superset = true;
    bool larger = false;
    for (std::size_t w = 0; w < words_; ++w) {
      superset = superset && (mask[w] & ~other[w]) == 0;
      larger = larger || (other[w] & ~mask[w]) != 0;
    }
    if (superset && larger) return true;
  }
  return false;
}

void ExampleSet::accumulate(const Bucket& b, std::size_t i, double weight, Prediction& out) const {
  const double* m = b.change.data() + i * motors_;
  double* o = out.change.data();
  for (std::size_t j = 0; j < motors_; ++j) o[j] += weight * m[j];
}

void ExampleSet::outvote(const Bucket& b, std::size_t count) const {
  // Group the passing examples by pattern (a counting sort: no allocation, linear).
  const std::size_t patterns = b.pattern_masks.size() / words_;
  if (count < 2) return;  // (an empty bucket sized nothing)
  std::fill_n(vote_start_.begin(), patterns + 1, 0U);
  for (std::size_t c = 0; c < count; ++c) {
    if (passing_weight_[c] > 0.0) ++vote_start_[b.pattern[passing_[c]] + 1];
  }
  for (std::size_t p = 0; p < patterns; ++p) vote_start_[p + 1] += vote_start_[p];
  std::uint32_t* order = vote_order_.data();
  for (std::size_t c = 0; c < count; ++c) {
    if (passing_weight_[c] > 0.0) order[vote_start_[b.pattern[passing_[c]]]++] = c;
  }
  // vote_start_[p] is now where pattern p's group ends (and p - 1's began).
  const auto change_of = [&](std::uint32_t c) { return b.change.data() + passing_[c] * motors_; };
  const auto norm_of = [&](std::uint32_t c) {
    const double* m = change_of(c);
    double n2 = 0.0;
    for (std::size_t j = 0; j < motors_; ++j) n2 += m[j] * m[j];
    return std::sqrt(n2);
  };
  // A change of zero length agrees with every other.
  const auto agree = [&](std::uint32_t x, double nx, std::uint32_t y, double ny) {
    if (!(nx > 0.0) || !(ny > 0.0)) return true;
    const double* a = change_of(x);
    const double* d = change_of(y);
    double dot = 0.0;
    for (std::size_t j = 0; j < motors_; ++j) dot += a[j] * d[j];
    return dot >= kAgreeCos * nx * ny;
  };
  // Closest first, equal closeness by id (which examples vote never depends on the order they
  // were added in; only the rule below, taught after, reads that order).
  const auto closer = [&](std::uint32_t x, std::uint32_t y) {
    return passing_distance_[x] != passing_distance_[y]
               ? passing_distance_[x] > passing_distance_[y]
               : b.ids[passing_[x]] < b.ids[passing_[y]];
  };
  for (std::size_t p = 0, begin = 0; p < patterns; begin = vote_start_[p++]) {
    const std::size_t n = vote_start_[p] - begin;
    if (n < 2) continue;
    std::uint32_t* group = order + begin;
    const std::size_t voters = std::min(n, kMaxVoters);
    std::partial_sort(group, group + voters, group + n, closer);
    // The factor is (nearest / falloff)^8: its fourth root is the closeness squared. Each
    // example supports itself; agreement is symmetric, so each pair is compared once.
    for (std::size_t v = 0; v < voters; ++v) {
      vote_norm_[v] = norm_of(group[v]);
      vote_closeness_[v] = std::sqrt(std::sqrt(passing_distance_[group[v]]));
      vote_support_[v] = vote_closeness_[v];
    }
    for (std::size_t v = 0; v < voters; ++v) {
      for (std::size_t u = v + 1; u < voters; ++u) {
        if (agree(group[v], vote_norm_[v], group[u], vote_norm_[u])) {
          vote_support_[v] += vote_closeness_[u];
          vote_support_[u] += vote_closeness_[v];
        }
      }
    }
    std::size_t best = 0;
    for (std::size_t v = 1; v < voters; ++v) {
      if (vote_support_[v] > vote_support_[best]) best = v;
    }
    const std::uint32_t winner = group[best];
    // Only a meaning added after an example outvotes it (bucket order is insertion order): what
    // was taught last is never overruled by what was taught before.
    std::uint32_t latest = passing_[winner];
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t c = group[k];
      vote_agrees_[k] =
          agree(c, k < voters ? vote_norm_[k] : norm_of(c), winner, vote_norm_[best]) ? 1 : 0;
      if (vote_agrees_[k] != 0) latest = std::max(latest, passing_[c]);
    }
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t c = group[k];
      const bool tied = k < voters && vote_support_[k] == vote_support_[best];
      if (tied || passing_[c] > latest || vote_agrees_[k] != 0) continue;
      pattern_kappa_[b.pattern[passing_[c]]] -= passing_distance_[c];
      passing_weight_[c] = 0.0;
    }
  }
}

Result<void> ExampleSet::predict(Kernel kernel, std::span<const float> touch,
                                 std::span<const double> context, Prediction& out, int knn_k,
                                 std::optional<std::uint64_t> exclude) const {
  if (touch.size() != sensors_ || context.size() != context_size_) {
    return make_error(cat("predict: lengths touch ", touch.size(), " context ", context.size(),
                          ", expected ", sensors_, " ", context_size_));
  }
  if (!all_finite(touch) || !all_finite(context)) {
    return make_error("predict: a value is not finite");
  }
  if (std::ranges::any_of(touch, [](float v) { return v < 0.0f; })) {
    return make_error("predict: a negative pressure");
  }
  if (kernel == Kernel::kKnn && knn_k < 1) {
    return make_error(cat("predict: k-NN needs k >= 1, got ", knn_k));
  }

  out.change.assign(motors_, 0.0);
  out.contributions.clear();
  // Excluding an id that is not there excludes nothing; comparing ids costs one load.
  const bool excluding = exclude && locate(*exclude) != 0;
  const std::uint64_t excluded = excluding ? *exclude : 0;
  const double query_sq = load_query(touch);

  switch (kernel) {
    case Kernel::kTbt:
    case Kernel::kTbtNormalised:
    case Kernel::kTbtAverage: {
      const bool average = kernel == Kernel::kTbtAverage;
      const bool normalised = kernel == Kernel::kTbtNormalised || average;
      std::size_t bound = 0;
      for (const std::uint16_t s : query_pressed_) bound += buckets_[s].ids.size();
      out.contributions.reserve(2 * bound);  // twice: the sort's buffer
      const std::uint64_t* qmask = query_mask_.data();
      // The normalised kernel's superposition: the patterns that pass the subset rule and are
      // no part of a larger passing one are the instructions this touch is made of; pressure
      // on sensors one of them explains is no "unmatched touch" for them. (Parts of a larger
      // passing pattern — a taught combination — keep the design's term.) The sensors explained
      // are the union of every passing pattern (each lies within a maximal one).
      std::size_t passing_patterns = 0;
      double unexplained = query_sq;
      if (normalised) {
        std::ranges::fill(explained_, 0);
        for (std::size_t v = 0; v < query_pressed_.size(); ++v) {
          const Bucket& b = buckets_[query_pressed_[v]];
          bucket_start_[v] = static_cast<std::uint32_t>(passing_patterns);
          const std::size_t n = b.pattern_masks.size() / words_;
          for (std::size_t p = 0; p < n; ++p) {
            const std::uint64_t* pm = b.pattern_masks.data() + p * words_;
            std::uint64_t outside = 0;
            for (std::size_t w = 0; w < words_; ++w) outside |= pm[w] & ~qmask[w];
            if (outside != 0) continue;
            std::copy(pm, pm + words_, passing_patterns_.data() + passing_patterns * words_);
            for (std::size_t w = 0; w < words_; ++w) explained_[w] |= pm[w];
            passing_pattern_ref_[passing_patterns++] = static_cast<std::uint32_t>(p);
          }
        }
        bucket_start_[query_pressed_.size()] = static_cast<std::uint32_t>(passing_patterns);
        // Which are maximal (1) or part of a larger passing one (2): pairwise, so only for a
        // touch made of few patterns (any touch of up to 6 sensors has at most 63); a
        // near-whole-body touch keeps the design's term (0).
        const bool explain = passing_patterns <= kMaxExplainedPatterns;
        for (std::size_t k = 0; k < passing_patterns; ++k) {
          passing_maximal_[k] =
              !explain                                                                       ? 0
              : has_strict_superset(passing_patterns_.data() + k * words_, passing_patterns) ? 2
                                                                                             : 1;
        }
        unexplained = 0.0;
        for (const std::uint16_t s : query_pressed_) {
          if ((explained_[s / 64] >> (s % 64) & 1U) == 0) {
            unexplained += query_scaled_[s] * query_scaled_[s];
          }
        }
      }
      for (std::size_t v = 0; v < query_pressed_.size(); ++v) {
        const Bucket& b = buckets_[query_pressed_[v]];
        // Subset rule on the masks first (any sensor pressed in the example but not now),
        // branch-free: the passing indices go to the scratch list, then only they are weighed.
        const std::uint64_t* mask = b.masks.data();
        std::uint32_t* passing = passing_.data();
        std::size_t count = 0;
        for (std::size_t i = 0; i < b.ids.size(); ++i, mask += words_) {
          std::uint64_t outside = 0;
          for (std::size_t w = 0; w < words_; ++w) outside |= mask[w] & ~qmask[w];
          passing[count] = static_cast<std::uint32_t>(i);
          count += outside == 0 ? 1 : 0;
        }
        if (normalised) {
          // Only passing patterns are read below (an example passes iff its pattern does).
          for (std::uint32_t k = bucket_start_[v]; k < bucket_start_[v + 1]; ++k) {
            pattern_kappa_[passing_pattern_ref_[k]] = 0.0;
            pattern_nearest_[passing_pattern_ref_[k]] = std::numeric_limits<double>::infinity();
            pattern_maximal_[passing_pattern_ref_[k]] = passing_maximal_[k];
            if (average && pattern_scales_) {
              pattern_inverse_scales(b, passing_pattern_ref_[k],
                                     pattern_inv_.data() + passing_pattern_ref_[k] * context_size_);
            }
          }
        }
        const bool own_scales = average && pattern_scales_;
        for (std::size_t c = 0; c < count; ++c) {
          const std::size_t i = passing[c];
          const std::uint64_t id = b.ids[i];
          passing_weight_[c] = 0.0;
          if (excluding && id == excluded) continue;
          // kTbtAverage: a taught combination pressed means what it was taught, not that plus
          // its parts.
          if (average && pattern_maximal_[b.pattern[i]] == 2) continue;
          // Pressure ratios as one quotient of products (the scales cancel, so raw
          // intensities). The example's own sensors leave the unmatched-touch term.
          double num = 1.0;
          double den = 1.0;
          double covered = 0.0;
          for (std::uint32_t k = b.pressed_begin[i]; k < b.pressed_begin[i + 1]; ++k) {
            const std::size_t t = b.pressed_sensor[k];
            num *= static_cast<double>(touch[t]);
            den *= static_cast<double>(b.pressed_value[k]);
            covered += query_scaled_[t] * query_scaled_[t];
          }
          const double unmatched = normalised && pattern_maximal_[b.pattern[i]] == 1
                                       ? unexplained
                                       : std::max(0.0, query_sq - covered);
          const double d2 =
              scaled_distance2(context.data(), b.context.data() + i * context_size_,
                               own_scales ? pattern_inv_.data() + b.pattern[i] * context_size_
                                          : inv_context_scale_.data(),
                               context_size_);
          // kTbtAverage: the context enters the weights relative to the pattern's nearest
          // example (below), the unmatched touch as the design's distance alone.
          const double beta = average && !damp_unexplained_
                                  ? 1.0
                                  : 1.0 + std::sqrt((average ? 0.0 : d2) + unmatched);
          double weight = num / (den * beta);
          if (!std::isnormal(num) || !std::isnormal(den)) {
            // A product under- or overflowed (absurd intensities): factor by factor instead.
            double ratio = 1.0;
            for (std::uint32_t k = b.pressed_begin[i]; k < b.pressed_begin[i + 1]; ++k) {
              ratio *= static_cast<double>(touch[b.pressed_sensor[k]]) /
                       static_cast<double>(b.pressed_value[k]);
            }
            weight = ratio / beta;
          }
          if (const std::uint32_t sensors = b.pressed_begin[i + 1] - b.pressed_begin[i];
              average && sensors > 1) {
            // The geometric mean of the ratios: pressing a combination twice as hard means twice
            // as much (the product would mean four times). Where the product of absurd
            // intensities under- or overflowed, by logarithms.
            const double product = weight * beta;
            if (std::isnormal(product) && std::isfinite(product)) {
              weight = std::pow(product, 1.0 / sensors) / beta;
            } else {
              double logs = 0.0;
              for (std::uint32_t k = b.pressed_begin[i]; k < b.pressed_begin[i + 1]; ++k) {
                logs += std::log(static_cast<double>(touch[b.pressed_sensor[k]])) -
                        std::log(static_cast<double>(b.pressed_value[k]));
              }
              weight = std::exp(logs / sensors) / beta;
            }
          }
          if (!(weight > 0.0)) continue;  // underflow: only non-zero weights are reported
          if (normalised) {
            // Weighed once the pattern's context weights are summed (loops below).
            passing_weight_[c] = weight;
            const double falloff = 1.0 + std::sqrt(d2);
            if (average) {
              passing_distance_[c] = falloff;
              double& nearest = pattern_nearest_[b.pattern[i]];
              nearest = std::min(nearest, falloff);
            } else {
              pattern_kappa_[b.pattern[i]] += 1.0 / falloff;
            }
            continue;
          }
          accumulate(b, i, weight, out);
          out.contributions.push_back({id, weight});
        }
        if (!normalised) continue;
        if (average) {
          // Relative to the nearest (whose factor is 1), so no pattern underflows to nothing.
          for (std::size_t c = 0; c < count; ++c) {
            if (!(passing_weight_[c] > 0.0)) continue;
            const std::size_t p = b.pattern[passing[c]];
            // (A context so far out that every distance overflows: all alike.)
            passing_distance_[c] = std::isfinite(pattern_nearest_[p])
                                       ? sharpened(pattern_nearest_[p] / passing_distance_[c])
                                       : 1.0;
            pattern_kappa_[p] += passing_distance_[c];
          }
          if (majority_meaning_) outvote(b, count);
        }
        for (std::size_t c = 0; c < count; ++c) {
          if (!(passing_weight_[c] > 0.0)) continue;
          const std::size_t i = passing[c];
          const double sum = pattern_kappa_[b.pattern[i]];
          const double weight = average     ? passing_weight_[c] * passing_distance_[c] / sum
                                : sum < 1.0 ? passing_weight_[c] / std::max(sum, 1.0 / kMaxScaleUp)
                                            : passing_weight_[c];
          accumulate(b, i, weight, out);
          out.contributions.push_back({b.ids[i], weight});
        }
      }
      sort_heaviest_first(out.contributions);
      break;
    }
    case Kernel::kNaive: {
      out.contributions.reserve(2 * size_);  // twice: the sort's buffer
      for (const Bucket& b : buckets_) {
        for (std::size_t i = 0; i < b.ids.size(); ++i) {
          if (excluding && b.ids[i] == excluded) continue;
          const double weight = 1.0 / (1.0 + std::sqrt(full_distance2(b, i, context, query_sq)));
          accumulate(b, i, weight, out);
          out.contributions.push_back({b.ids[i], weight});
        }
      }
      sort_heaviest_first(out.contributions);
      break;
    }
    case Kernel::kKnn: {
      // A bounded max-heap of (distance^2, location) kept in out.contributions itself (weight
      // holds the distance, id the location until the end), so no scratch allocation. Equal
      // distances are ordered by id.
      const std::size_t available = size_ - (excluding ? 1 : 0);
      const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(knn_k), available);
      if (k == 0) break;
      out.contributions.reserve(k);
      const auto id_at = [&](std::uint64_t at) {
        return buckets_[bucket_of(at)].ids[index_of(at)];
      };
      const auto nearer = [&](const Contribution& a, const Contribution& b) {
        return a.weight != b.weight ? a.weight < b.weight : id_at(a.id) < id_at(b.id);
      };
      auto& heap = out.contributions;
      for (std::size_t bi = 0; bi < buckets_.size(); ++bi) {
        const Bucket& b = buckets_[bi];
        for (std::size_t i = 0; i < b.ids.size(); ++i) {
          if (excluding && b.ids[i] == excluded) continue;
          const Contribution c{(static_cast<std::uint64_t>(bi + 1) << 32) | i,
                               full_distance2(b, i, context, query_sq)};
          if (heap.size() < k) {
            heap.push_back(c);
            std::ranges::push_heap(heap, nearer);
          } else if (nearer(c, heap.front())) {
            std::ranges::pop_heap(heap, nearer);
            heap.back() = c;
            std::ranges::push_heap(heap, nearer);
          }
        }
      }
      std::ranges::sort_heap(heap, nearer);  // nearest first
      const double weight = 1.0 / static_cast<double>(k);
      for (Contribution& c : heap) {
        const std::uint64_t at = c.id;
        accumulate(buckets_[bucket_of(at)], index_of(at), weight, out);
        c = {id_at(at), weight};
      }
      break;
    }
  }
  return {};
}

double ExampleSet::bytes_per_example() const {
  if (size_ == 0) return 0.0;
  std::size_t bytes =
      bytes_of(id_slots_) + bytes_of(passing_) + buckets_.capacity() * sizeof(Bucket);
  for (const Bucket& b : buckets_) {
    bytes += bytes_of(b.ids) + bytes_of(b.masks) + bytes_of(b.pressed_begin) +
             bytes_of(b.pressed_sensor) + bytes_of(b.pressed_value) + bytes_of(b.context) +
             bytes_of(b.change);
  }
  return static_cast<double>(bytes) / static_cast<double>(size_);
}

}  // namespace tbt::interp
