#pragma once
// The interpreter's kernel over its database of examples (common/interp/README.md, "Kernel"),
// usable without DDS. Examples are stored column-wise with a bit mask of pressed sensors each, so
// the subset rule is checked on masks before any arithmetic, and a query allocates nothing once the
// caller's Prediction buffers have grown to size.
//
// Cost of a TbT query: the examples whose lowest pressed sensor is pressed now are scanned (mask
// test), and only those that pass are weighed; the naive and k-NN kernels weigh every example.
// add() is O(dimension) (amortised): the scales are running sums.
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
  // The TbT kernel whose context falloff is relative among the examples of one touch pattern
  // (the same set of pressed sensors): where the pattern's context weights 1/(1 + d_c) sum to
  // less than 1 they are scaled up towards 1 (a Nadaraya-Watson average within the pattern), by
  // at most 2, so a taught touch keeps at least half its size in a posture unlike any taught
  // one. Superposition at full size: the passing patterns that are no part of a larger passing
  // one are the instructions the touch is made of, and for their examples the unmatched-touch
  // term counts only pressure none of them explains (chin and cheek pressed together give both
  // whole, where kTbt gives a third of each); parts of a taught combination that is pressed keep
  // kTbt's term (so does every example of a touch made of more than 64 distinct taught patterns,
  // a near-whole-body press: maximality is worked out pairwise). Pressure ratios and the subset
  // rule stay as in kTbt. tbt-interpreter's default before kTbtAverage.
  kTbtNormalised,
  // The context weighs the examples of one touch pattern against each other only: the pattern's
  // changes, each scaled by its pressure ratio, are averaged with weights (1 + d_c)^-8 normalised
  // to sum 1 (Nadaraya-Watson within the pattern, nearly the nearest example's), times the
  // design's 1 / (1 + unmatched touch), superposed whole as in kTbtNormalised. So a taught touch
  // keeps its full size in any posture; where it was taught different meanings at different
  // postures, the nearest taught posture's wins; one meaning taught again averages instead of
  // adding up. A pressed taught combination means what it was taught, without its parts'
  // meanings; and a pattern of several sensors scales with the geometric mean of their pressure
  // ratios (twice as hard, twice as much). tbt-interpreter's default (the teachers' sweep,
  // teach/README.md).
  kTbtAverage,
};

struct Example {
  std::uint64_t id = 0;
  std::vector<float> touch;  // one intensity per sensor, >= 0; at least one > 0
  std::vector<double>
      context;  // joint angles, then orientation (inclination, azimuth), [+ CoG velocity]
  std::vector<double> change;  // the stored posture change, one per motor, rad
};

// What a contribution's example is to the answer (Interpreter::interpret; the kernel's own
// contributions are all kTaught): the taught example itself, or a part derived from that taught
// touch (derive_parts: the part no smaller taught pattern covers), or a guess split from it
// (split_parts: one sensor's share). The values are the wire's (Interpretation_.example_roles).
enum class Role : std::uint8_t { kTaught = 0, kPart = 1, kSplit = 2 };

struct Contribution {
  std::uint64_t id = 0;  // the taught example's id (for a part or a split guess: its source's)
  double weight = 0.0;
  Role role = Role::kTaught;
};

// Output of a query, owned by the caller and reused: no allocation once grown. Contributions
// with equal weights are ordered by id; k-NN's (all 1/k) come nearest first.
struct Prediction {
  std::vector<double> change;               // one per motor
  std::vector<Contribution> contributions;  // every example with a non-zero weight, heaviest first
  // Interpreter::interpret with push_prior: the pressed sensors nothing taught answers whose
  // change is the push's guess (ascending); the kernel leaves it alone.
  std::vector<std::uint16_t> guessed;
};

// Not thread-safe: predict() is const but reuses mutable scratch buffers, so concurrent predicts
// (or a predict concurrent with add) on one ExampleSet need the caller's lock or one set per
// thread.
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

  // A refinement of the design's normalisation (off by default, 0): no context component's scale
  // below `floor` (rad for joints and tilt). Why: a joint that barely moved over the examples has a
  // spread of a few mrad, so any posture where it differs by a few degrees is "far" from every
  // example and the response fades; and the design's "zero spread counts as 1" makes the scale
  // jump from 1 rad to mrad when the second example differs slightly. With a floor the scale is
  // max(spread, floor), continuous from zero spread on. Recomputes every scale: O(dimension).
  void set_context_floor(double floor);
  // The same with another floor for the last `tail` components (the CoG velocity's three, m/s:
  // a floor in radians does not fit them).
  void set_context_floor(double floor, double tail_floor, std::size_t tail);
  double context_floor() const { return context_floor_; }

  // kTbtAverage only (off by default): each touch pattern weighs the context with scales of its
  // own, fitted to its examples. Along a context component where two of its examples with the
  // same meaning (changes within 60 degrees of each other) lie far apart, the pattern's scale
  // widens by that span, so components the meaning does not depend on stop deciding which
  // example is nearest; a meaning that changes with the posture is then told by the components
  // where it changes. How far to widen (0, 1/4, 1 or 4 times the span) and whether to sharpen
  // (all scales halved) is chosen per pattern by leave-one-out over its latest 128 examples: the
  // choice that predicts each of them best from the others, kept only where it is 10 % better than
  // the global scales. Why: a touch whose meaning changes at a posture threshold (the top of the
  // head squats standing, leans squatting) was judged by whole-body distance, where the arms'
  // and the head's differences between dance figures outweighed the knee. Refitting a pattern
  // costs O(n^2 dimension) at add for its n examples (at most 128); a query O(dimension) more
  // per passing pattern. Turning it on fits every pattern.
  void set_pattern_scales(bool on);
  bool pattern_scales() const { return pattern_scales_; }
  // kTbtAverage only (on by default, the design's): the taught patterns a touch contains answer
  // shrunk by 1 / (1 + the pressure no passing pattern explains). Off, they answer whole whatever
  // else is pressed (Options::damp_unexplained says why).
  void set_unexplained_damping(bool on) { damp_unexplained_ = on; }
  bool unexplained_damping() const { return damp_unexplained_; }
  // kTbtAverage only (off by default here; Options::majority_meaning says why): of each pattern
  // a touch contains, the examples vote on what it means near this context, and those whose
  // change points away (more than 37 degrees) from the best-supported example's are left out —
  // but only where that meaning was added after them: the example added last is never left out.
  // An example's support is the summed closeness, (nearest falloff / its falloff)^2, of the
  // examples agreeing with it; the 32 closest examples of a pattern vote, ties keep every side.
  void set_majority_meaning(bool on) { majority_meaning_ = on; }
  bool majority_meaning() const { return majority_meaning_; }
  // The scale of `pattern`'s context component `index` (the pattern given by a touch that
  // presses exactly its sensors): the global context_scale() unless fitted otherwise.
  Result<double> pattern_context_scale(std::span<const float> pattern, std::size_t index) const;

  // M* = sum_i w_i M_i for the chosen kernel. `exclude` leaves one example's contribution out
  // (the residual option of kTbt, kNaive, kKnn predicts "without me"); for kTbtNormalised and
  // kTbtAverage its pattern still counts as taught when working out which patterns a touch is
  // made of. Rejects wrong lengths and non-finite or negative input.
  Result<void> predict(Kernel kernel, std::span<const float> touch, std::span<const double> context,
                       Prediction& out, int knn_k = 3,
                       std::optional<std::uint64_t> exclude = std::nullopt) const;

  // Which pressed sensors of `touch` lie in a taught pattern that passes the subset rule (one
  // per sensor, 1 = covered), and whether the pressed set itself is a taught pattern.
  // Interpreter::teach's decomposition asks this; it allocates (not a query's path).
  struct Cover {
    std::vector<char> covered;
    bool whole = false;
  };
  // `strict`: only patterns smaller than the pressed set cover (Interpreter's derived parts).
  Result<Cover> cover(std::span<const float> touch, bool strict = false) const;

  // Whether the pressed set of `touch` is itself a taught pattern (false for a wrong length).
  // Allocation-free: the query's path (Interpreter's complete_patterns) asks it.
  bool is_pattern(std::span<const float> touch) const;

  // Bytes held per example (for the memory benchmark), amortised.
  double bytes_per_example() const;

 private:
  // Examples live in buckets by their lowest pressed sensor: an example can pass the subset rule
  // only if that sensor is pressed in the query, so a sparse query scans only the buckets of its
  // own pressed sensors. A bucket holds everything its examples need, column by column (one
  // contiguous run per example), so a query streams through a few small arrays rather than
  // gathering rows from all over the database. The touch is kept sparse only: the pressed
  // sensors and their intensities (it is mostly zeros).
  struct Bucket {
    std::vector<std::uint64_t> ids;
    std::vector<std::uint64_t> masks;             // words_ per example
    std::vector<std::uint32_t> pressed_begin{0};  // size + 1 offsets into pressed_*
    std::vector<std::uint16_t> pressed_sensor;    // ascending per example
    std::vector<float> pressed_value;
    std::vector<double> context;               // context_size_ per example
    std::vector<double> change;                // motors_ per example
    std::vector<std::uint32_t> pattern;        // per example: index of its mask among the distinct
    std::vector<std::uint64_t> pattern_masks;  // ones of this bucket (words_ each)
    // set_pattern_scales: per pattern, the largest squared difference along each context
    // component between two of its examples with the same meaning (context_size_ each), and the
    // fitted widening of that span and factor on the squared scales (1: none).
    std::vector<double> pattern_span;
    std::vector<double> pattern_widen;
    std::vector<double> pattern_sharpen;
  };

  // (bucket + 1) << 32 | index in the bucket; 0 = absent.
  std::uint64_t locate(std::uint64_t id) const;
  void insert_id(std::uint64_t id, std::uint64_t location);
  // Fills the scratch query (scaled touch, mask, pressed list); returns sum_{s in Psi*} q_s^2.
  double load_query(std::span<const float> touch) const;
  double full_distance2(const Bucket& b, std::size_t i, std::span<const double> context,
                        double query_sq) const;
  // set_majority_meaning: leaves out (passing weight 0) the outvoted passing examples of bucket
  // b, whose `count` passing indices are in passing_ with their context factors.
  void outvote(const Bucket& b, std::size_t count) const;
  void accumulate(const Bucket& b, std::size_t i, double weight, Prediction& out) const;
  // The context scales from the running sums, the floor and the count.
  void update_context_scales();
  // Fits pattern `p` of bucket `b` (set_pattern_scales).
  void fit_pattern(Bucket& b, std::size_t p);
  // The inverse context scales of pattern `p` of bucket `b` into `inv` (context_size_ values).
  void pattern_inverse_scales(const Bucket& b, std::size_t p, double* inv) const;
  // True when one of the first `patterns` masks of passing_patterns_ strictly contains `mask`.
  bool has_strict_superset(const std::uint64_t* mask, std::size_t patterns) const;

  std::size_t sensors_;
  std::size_t context_size_;
  std::size_t motors_;
  std::size_t words_;  // 64-bit mask words per example: ceil(sensors / 64)
  std::size_t size_ = 0;
  std::vector<Bucket> buckets_;  // one per sensor

  // id -> location, open addressing with linear probing, at most half full.
  std::vector<std::uint64_t> id_slots_;

  // Running sums for the population standard deviation, shifted by a reference value per
  // component (0 for touch, the first example's value for context) against cancellation.
  std::vector<double> touch_sum_;
  std::vector<double> touch_sum2_;
  std::vector<double> context_ref_;
  std::vector<double> context_sum_;
  std::vector<double> context_sum2_;
  std::vector<double> inv_touch_scale_;    // 1 / touch_scale(s)
  std::vector<double> inv_context_scale_;  // 1 / context_scale(j)
  double context_floor_ = 0.0;
  double tail_floor_ = 0.0;  // for the last tail_ components
  std::size_t tail_ = 0;
  bool pattern_scales_ = false;
  bool damp_unexplained_ = true;
  bool majority_meaning_ = false;

  // Query scratch, sized at construction (predict is const and allocation-free).
  mutable std::vector<double> query_scaled_;  // t*_s / sigma_s, dense
  mutable std::vector<std::uint64_t> query_mask_;
  mutable std::vector<std::uint16_t> query_pressed_;
  mutable std::vector<std::uint32_t> passing_;    // indices in one bucket, sized by add()
  mutable std::vector<double> passing_weight_;    // kTbtNormalised: weight of each passing one
  mutable std::vector<double> passing_distance_;  // kTbtAverage: its 1 + d_c, then its factor
  mutable std::vector<double> pattern_kappa_;     // sum of 1 / (1 + d_c) per pattern, by add()
  mutable std::vector<double> pattern_nearest_;   // kTbtAverage: smallest 1 + d_c per pattern
  mutable std::vector<char> pattern_maximal_;     // per pattern of a bucket: no passing superset
  mutable std::vector<std::uint64_t> passing_patterns_;     // masks of the passing patterns,
  mutable std::vector<std::uint32_t> passing_pattern_ref_;  // their index in their bucket,
  mutable std::vector<char> passing_maximal_;               // whether no other one contains them,
  mutable std::vector<std::uint32_t> bucket_start_;         // and where each bucket's begin
  mutable std::vector<std::uint64_t> explained_;            // union of the maximal ones
  mutable std::vector<double> pattern_inv_;        // set_pattern_scales: inverse scales per pattern
  mutable std::vector<std::uint32_t> vote_order_;  // majority: passing ones grouped by pattern
  mutable std::vector<std::uint32_t> vote_start_;  // where each pattern's group begins
  mutable std::vector<char> vote_agrees_;          // whether each of a group agrees with its winner
  mutable std::vector<double> vote_norm_;          // the voters' |change|
  mutable std::vector<double> vote_closeness_;     // their closeness squared
  mutable std::vector<double> vote_support_;       // and their support
  std::size_t total_patterns_ = 0;
};

}  // namespace tbt::interp
