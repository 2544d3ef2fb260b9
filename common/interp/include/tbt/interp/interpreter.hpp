#pragma once
// The touch interpreter: the kernel over the examples plus the optional refinements, configured
// once, for one robot description. No DDS and no disk here (tbt-interpreter adds both), so tests,
// the analysis tools and simulated teachers use exactly what the service uses.
#include <Eigen/Core>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "tbt/interp/example_set.hpp"
#include "tbt/interp/refine.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::interp {

// tbt-interpreter's default context floor (Options::context_floor): measured joints never repeat
// exactly, so without a floor a joint held still over the examples has a spread of a fraction of
// a milliradian and any posture 0.1 rad away is thousands of spreads "far" (found by tbt-teach's
// DDS mode, teach/README.md). 0.1 rad (6 degrees) is what the teachers' sweep chose (floors 0.02,
// 0.05, 0.1, 0.2 rad: 436, 433, 397, 378 teachings against 486 without, 3 seeds); it keeps
// posture-dependent meanings (standing and squatting differ by 0.35 rad and more) apart.
inline constexpr double kDefaultContextFloor = 0.1;
// The CoG velocity's floor (Options::cog_floor), m/s: a humanoid of this size barely sways faster
// than this standing still.
inline constexpr double kDefaultCogFloor = 0.01;
// Options::near_patches: how far from the patch pressed the patch it is read as may lie, m (a
// patch is 3-5 cm across, so this reaches the patches around it, not the next ones).
inline constexpr double kNearReach = 0.06;
// push_prior: rad per unit of pressure (full scale) before any example is taught.
inline constexpr double kPushStep = 0.5;

// Default-constructed, the options are the recommended configuration (recommended_options()).
struct Options {
  Kernel kernel = Kernel::kTbtAverage;
  int knn_k = 3;
  bool residual = false;  // store shown - prediction, so a taught example reproduces exactly
  double projection_gamma = -1.0;  // >= 0: project onto the motion's keyframes with this L1 penalty
  bool symmetry = false;           // left/right mirror symmetry of the resulting posture
  double max_change = 0.0;         // rad per joint per instruction; <= 0: none
  bool clamp_limits = true;        // resulting posture within the joint limits
  bool balance = false;            // keep the centre of mass over the support polygon
  double context_floor = kDefaultContextFloor;  // rad: no context scale below this
                                                // (ExampleSet::set_context_floor)
  bool cog_velocity = false;  // context carries the CoG velocity (3 more values), as in the
                              // papers' touch-duration variant
  // m/s: the CoG velocity's components get this floor instead of context_floor (which is in
  // radians). 0.1 "rad" as m/s was the fast squat's whole CoG speed, so a slow squat's 0.01-0.03
  // m/s going down and up barely counted (teach/README.md, touches while playing).
  double cog_floor = kDefaultCogFloor;
  // tbt-norm, tbt-avg: a touch made partly of taught patterns and partly of sensors no taught
  // pattern covers teaches only the rest: the example stored is the uncovered sensors' touch with
  // the shown change minus what the covered part predicts (Interpreter::teach). Why: taught whole,
  // "cheek + chin + an untaught forehead" became a pattern of its own that never told what the
  // forehead means alone, and every later touch with the forehead had to be taught whole again.
  bool decompose = false;
  // tbt-avg: each touch pattern weighs the posture with context scales fitted to its own examples
  // (ExampleSet::set_pattern_scales): the components along which one meaning was taught far apart
  // stop deciding which taught posture is nearest, so a meaning that changes with the posture is
  // told by the joints where it changes.
  bool pattern_scales = false;
  // tbt-norm, tbt-avg: what a taught touch says about its parts is kept, apart, for the parts
  // nothing taught covers. Whenever a touch made of several sensors is taught, or one of its parts
  // is, the part no smaller taught pattern covers is derived: its sensors' touch with the
  // touch's change minus what the covered part predicts, at the touch's posture. A derived part
  // answers only sensors that no taught pattern covers, and a taught example of it shadows it.
  // Why: two instructions first pressed together and taught whole never became known alone, and
  // each alone had to be taught again. Derived parts are not stored: adding the examples again in
  // their order (a database loaded, or reloaded after an edit) derives them again.
  // The default since the teachers' population (teach/README.md): on both train splits no worse
  // than without for any kind of teacher by more than 0.4 points of corrections per touch, 0.7
  // points better on the exact teachers' mean.
  bool derive_parts = true;
  // derive_parts: the derived parts are kept up to date with what is taught. Each taught touch
  // keeps one derived part, the one its cover now gives: when a pattern inside it is taught
  // again (or first taught), the part is derived anew from the covered part's present
  // prediction and the part derived before is dropped. Without it a part is derived once per
  // (touch, uncovered sensors) and kept: "hug + an arm" taught whole while the hug's two patches
  // were known only alone keeps "the arm = the whole minus both patches' meanings" after the hug
  // itself is taught.
  bool refresh_parts = false;
  // derive_parts (implies refresh_parts): the part of a taught touch that nothing taught covers,
  // when it has several sensors (or is the whole touch: nothing of it taught yet), is also split
  // into its sensors, each joint's change shared among them by how near the sensor is to the
  // joint in the body (16^-d for d moving joints between the sensor's link and the joint's):
  // the weighted minimum-norm solution of "the sensors' meanings add up to the change". These
  // guesses answer only sensors that neither a taught pattern nor a derived part covers. Why:
  // two instructions first pressed together (both unknown) and taught whole left each alone
  // answering nothing, so each had to be taught again (the population's cascade).
  // Default with share_parts since the teachers' population (teach/README.md): together they
  // were 0.58 points of corrections per touch better on the exact train split (18.0 % against
  // 18.6 %) and 0.19 on the person-like one, no kind worse by more than 0.4 points.
  bool split_parts = true;
  // derive_parts (implies refresh_parts): a derived part keeps, of each joint's residual (the
  // whole's change minus the covered part's prediction), only its own sensors' share by body
  // nearness among all the whole's sensors (as split_parts shares it). Why: the covered part's
  // prediction at the whole's posture is itself off (a to_target rule taught elsewhere), and
  // without it the derived part took that error over as moving the covered part's limbs.
  bool share_parts = true;
  // A pressed sensor that no taught touch has ever pressed is read as the nearest one that a
  // taught touch has pressed, within kNearReach on the body (at the zero posture), unless that
  // one is pressed too. Why: a finger that misses its patch lands on a neighbour that means
  // nothing yet, and the robot answered nothing (or a guess) where a person would have taken the
  // touch for the patch beside it; every such press had to be undone and made again, or taught
  // to the neighbour as the meaning of its patch. The touch is stored as read all the same.
  // Default since the teachers' population (teach/README.md): 1.6 points of corrections per
  // touch better on both train splits (16.4 % against 18.0 %, the person-like 16.7 against 18.3),
  // no kind worse by more than 0.1 points.
  bool near_patches = true;
  // With near_patches: a touch of several patches, one of which no taught touch has pressed (so
  // no taught pattern explains it), is read as the taught pattern that moving one finger, from
  // such a patch to a taught one within kNearReach, makes of it (the nearest such move first);
  // where there is none, as near_patches reads it. Why: a finger that misses one patch of a taught
  // combination lands beside it, and the patch nearest to where it landed need not be the one it
  // missed; the combination the rest of the touch completes is. A lone press is read as
  // near_patches reads it (moved to a patch taught alone it answered worse: a lone sensor known
  // only inside taught touches answers through their parts). On by default since the teachers'
  // population (teach/README.md): 0.22 points of corrections per touch better on the exact train
  // split (14.8 % against 15.0 %; the combinations teachers 22.7 % against 23.3 %), 0.09 on the
  // person-like one, no kind worse by more than 0.2 points.
  bool complete_patterns = true;
  // tbt-avg: the taught patterns a touch contains are shrunk by the pressure on sensors that no
  // taught pattern of the touch explains (the design's 1 / (1 + unmatched touch), as tbt and
  // tbt-norm keep it). Why off: an instruction superposed with one the robot does not know yet
  // (or knows only as a derived part or split guess, which answer that pressure anyway) came
  // out at a half or a third of its size, was judged too small or wrong, and the whole touch was
  // taught as a pattern of its own, whose fixed proportions then answered every later press of
  // the same instructions at other pressures. Off by default since the teachers' population
  // (teach/README.md): 0.65 points of corrections per touch better on the exact train split
  // (15.8 % against 16.4 %; the combinations teachers 23.4 % against 27.3 %), 0.17 on the
  // person-like one, no kind worse by more than 0.3 points.
  bool damp_unexplained = false;
  // tbt-avg: of each pattern a touch contains, the examples whose change points away from the
  // meaning best supported near this context are left out, where that meaning was taught after
  // them (ExampleSet::set_majority_meaning). Why: a clumsy teacher's finger on a neighbouring
  // patch, unnoticed, teaches that neighbour the meaning of the patch meant; averaged with the
  // neighbour's own examples, the stray one answered every later press near where it was taught
  // (too small or wrong: 7 % of the clumsy teachers' touches were taught again on patches taught
  // so). Why only after them: what the teacher showed last must answer, or a correction would be
  // outvoted by what it corrects (a held-out run never reached its target so). A meaning that
  // changes with the posture keeps both: the vote weighs the examples by their closeness to this
  // context. On by default since the teachers' population (teach/README.md): 0.72 points of
  // corrections per touch better on the exact train split (15.0 % against 15.8 %; the clumsy
  // teachers 18.3 % against 21.2 %), 0.64 on the person-like one, no kind worse by more than 0.2.
  bool majority_meaning = true;
  // A pressed sensor that nothing taught answers (no taught pattern, derived part or split guess
  // of the touch covers it) moves the joint a push there would move: the first moving joint up
  // the body from the patch's link that the push turns with at least half its lever (else the one
  // of the first three it turns most), the way the push turns it, by the taught examples' typical
  // size per unit of pressure (the geometric mean of largest change over largest pressure;
  // kPushStep before any) times the press. Where the next interpretation comes without a
  // teaching in between, the push was kept: that patch then means its push, and near_patches no
  // longer reads it as a taught neighbour (a push undone by the page's undo, not taught, counts
  // as kept: the next press is taught). Why: a touch nobody had taught answered nothing and had
  // to be taught, though most people's instructions are the push's own direction (the front of
  // the upper arm moves the arm back, the cheek turns the head away). Off by default: on the
  // teachers' population (teach/README.md) it takes 0.51 points off the exact train split's
  // corrections per touch (14.3 % against 14.8 %) and 1.07 off the person-like one, but only by
  // adding touches: a kept push answers at the typical size, not the one wanted, and is never
  // taught its own, so the teacher presses more often (98 more touches a session on train, 65
  // held-out), the corrections a session do not fall (+2.1 on train, +5.7 held-out) and the
  // modelled session takes 4-6 minutes longer. Kept pushes are not stored: a database loaded
  // again knows only what was taught.
  bool push_prior = false;
  // A response made partly of what the interpreter inferred (inferred(): a derived part or a
  // split guess answered) that the teacher let stand is taught as an example of its own: the
  // touch, its context and the change applied, as if shown (the caller learns it stood from
  // the teaching loop: tbt::session's Outbox::accepted, and calls teach()). Why: an inferred
  // answer is recomputed from whatever is taught later, and the one that was right once drifted
  // away from it; inferred answers were taught again 2-5 times as often as taught ones. On by
  // default since the teachers' population (teach/README.md): 0.49 points of corrections per
  // touch better on the exact train split (14.3 % against 14.8 %; the combinations teachers 1.7
  // points), 0.18 on the person-like one, no kind worse by more than 0.2 points.
  bool accept_inferred = true;

  // One line naming every option, stored with each example taught under it.
  std::string describe() const;
};

// The configuration the simulated teachers' sweep recommends (teach/README.md, Results), which
// tbt-interpreter and tbt-teach default to; it is Options{}. Over the four shipped teachers, 5
// seeds each, it needed 310 teachings against 953 for the papers' kernel (tbt with the floor; 773
// without), 446 for the previous default (tbt-norm storing residuals), 819 for k-NN and 2971 for
// the naive kernel:
// - kernel tbt-avg: the examples of one touch pattern averaged by context, so a taught touch keeps
//   its whole size in any posture and the nearest taught posture's meaning wins; instructions
//   pressed together superpose whole; a pattern scales with the geometric mean of its pressure
//   ratios (common/interp/README.md, Kernel);
// - the shown changes stored as such (no residual): with averaging, residual storage no longer
//   pays (313 against 310) and the database then holds what the users showed;
// - the context floor kDefaultContextFloor (389 teachings without it);
// - no projection, symmetry, balance or cap on the change: projection saved 5 %, within a seed's
//   spread and mixed per teacher, and needs keyframes spanning what a touch could mean; symmetry
//   helps only symmetric motions; balance costs teachings wherever nothing falls;
// - the joint limits clamped;
// - derived parts (the population's train split: 18.6 % corrections per touch against 19.3 %,
//   the person-like one 18.50 against 18.52; decompose and pattern scales were not better),
//   split and shared by body nearness (split_parts, share_parts: 18.0 % against 18.6 %, the
//   person-like 18.3 against 18.5; refresh_parts alone, split_parts alone and share_parts alone
//   were within a run's spread of derived parts);
// - a press beside a taught patch read as that patch (near_patches: 16.4 % against 18.0 %, the
//   person-like 16.7 against 18.3), and among other presses as the patch that completes a taught
//   combination with them (complete_patterns: 14.8 % against 15.0 %, the person-like 15.8
//   against 15.9);
// - the taught patterns of a touch answering whole beside pressure nothing taught explains (no
//   damp_unexplained: 15.8 % against 16.4 %, the person-like 16.5 against 16.7);
// - of a pattern's examples, only those agreeing with the meaning best supported near the touch's
//   context, taught after the examples it leaves out (majority_meaning: 15.0 % against 15.8 %,
//   the person-like 15.9 against 16.5).
inline Options recommended_options() {
  return Options{};
}

// Whether some of `p` was inferred (Options::accept_inferred): a derived part or a split guess
// answered, and no push guess (a kept push is already kept, and its size is nobody's choice).
bool inferred(const Prediction& p);

// Parses a kernel name: "tbt", "tbt-norm", "tbt-avg", "naive", "knn" (kernel_name's inverse).
Result<Kernel> parse_kernel(const std::string& name);
const char* kernel_name(Kernel kernel);

// The orientation part of the context from the accelerometer's specific force (sensor frame): the
// papers' inclination from vertical θ and its azimuth φ, as the tilt vector θ·(cos φ, sin φ) (rad).
// Why not (θ, φ) as such: upright, φ is the angle of sensor noise, anywhere in (-π, π], and two
// touches of a robot standing still would look as far apart as standing and lying.
Eigen::Vector2d orientation_from_accelerometer(const Eigen::Vector3d& specific_force);

class Interpreter {
 public:
  Interpreter(const robot::Description& robot, Options options);

  const Options& options() const { return options_; }
  const robot::Description& robot() const { return robot_; }
  std::size_t context_size() const;  // motors + 2 (+ 3 with cog_velocity)
  const ExampleSet& examples() const { return examples_; }
  const ExampleSet& derived() const { return derived_; }  // derive_parts: the derived parts
  const ExampleSet& split() const { return split_; }      // split_parts: the split guesses
  // near_patches: the touch as the kernel reads it (the input moved to known neighbours); the
  // input itself when nothing moves. `out` is the caller's buffer.
  std::span<const float> read_near(std::span<const float> touch, std::vector<float>& out) const;
  // complete_patterns: whether one finger moved makes `touch` a taught pattern; `out` is then it.
  bool complete_pattern(std::span<const float> touch, std::vector<float>& out) const;

  // Adds a stored example (e.g. loaded from the database). Rejects bad input, changes nothing then.
  // With derive_parts, derives what teaching it would have (so a database loaded in the order it
  // was taught gives the derived parts its teaching gave).
  Result<void> add(const Example& example);
  // Keyframe postures of the motion being edited (for the projection refinement).
  void set_keyframes(std::vector<std::vector<double>> keyframes) {
    keyframes_ = std::move(keyframes);
  }

  // Kernel, then the enabled refinements. The posture is the first motors() values of the context.
  // With push_prior a call also settles the pushes the previous one answered (kept, unless a
  // teach() came between), so the calls are the touches in their order, as the service makes them.
  // `out.contributions`: the taught examples answering (Role::kTaught), then those whose derived
  // parts (kPart) and split guesses (kSplit) answer the rest, each block heaviest first; a taught
  // example may appear in more than one role. `out.guessed`: the sensors the push prior answered.
  Result<void> interpret(std::span<const float> touch, std::span<const double> context,
                         Prediction& out) const;

  struct Taught {
    std::vector<double> prediction_before;  // what interpret() gave before this example
    std::vector<double> stored;             // the change stored in the kernel's database
    std::vector<float> touch;               // the touch it is stored under (decompose: a part)
  };
  // Adds the example `id` for a correction: the teacher showed `shown` for this touch in this
  // context. With the residual option the stored change is shown minus what the other examples
  // predict at this input (normalised with this example included), so that the kernel alone
  // reproduces `shown` exactly here. With the decompose option a touch partly covered by taught
  // patterns (and not itself one) is stored as its uncovered part, with shown minus the covered
  // part's kernel prediction, so that the whole touch reproduces `shown` here too.
  // With derive_parts, the parts the example tells (Options::derive_parts) are derived after it
  // is stored.
  Result<Taught> teach(std::uint64_t id, std::span<const float> touch,
                       std::span<const double> context, std::span<const double> shown);

 private:
  // derive_parts: the parts of example `id` that no smaller taught pattern covers, derived from
  // it (once per example and part).
  Result<void> derive_from(std::uint64_t id);
  // derive_parts: after example `id` (pressing `touch`) is stored: its parts and those of every
  // taught touch it is part of.
  Result<void> derive_after(std::uint64_t id, std::span<const float> touch);
  // derive_parts: the pressed sensors of every taught example, by id, to find the touches a new
  // pattern is part of without reading every example.
  std::vector<std::pair<std::uint64_t, std::vector<std::uint16_t>>> pressed_of_;
  // Per sensor, the positions in pressed_of_ of the touches pressing it (ascending): a touch
  // holding a pattern holds the pattern's rarest sensor, so only those are read.
  std::vector<std::vector<std::uint32_t>> touches_with_;
  std::vector<std::pair<std::uint64_t, std::vector<std::uint16_t>>> derived_from_;
  ExampleSet derived_;
  std::uint64_t next_derived_id_ = 1;
  // The taught example each derived part and split guess comes from: what interpret() names as
  // their contribution. Part ids are handed out in order (next_derived_id_), so entry i is the
  // source of id part_source_base_ + i: a lookup per contribution is an index, not a hash.
  std::uint64_t part_source_base_ = 1;
  std::vector<std::uint64_t> part_source_;
  std::uint64_t new_part_id(std::uint64_t source);
  std::uint64_t part_source(std::uint64_t part_id) const;
  // refresh_parts, split_parts, share_parts: the parts each taught touch gives now (with their
  // ids in derived_ and split_), by its id; derived_ and split_ are rebuilt from them when a part
  // is dropped or covers other sensors (parts_stale_), updated in place otherwise.
  struct LiveParts {
    std::uint64_t source = 0;
    std::vector<Example> derived;  // at most one: the uncovered rest as one part
    std::vector<Example> split;    // split_parts: each sensor of a rest of several alone
  };
  Result<void> derive_live(std::uint64_t id);
  Result<void> rebuild_parts();
  std::vector<LiveParts> live_;
  std::unordered_map<std::uint64_t, std::size_t> live_index_;  // source id -> position in live_
  bool parts_stale_ = false;
  ExampleSet split_;
  // split_parts: per sensor, per motor, the share weight 16^-d (d: moving joints between them).
  std::vector<std::vector<double>> affinity_;

  // near_patches: per sensor, the sensors within kNearReach, nearest first; and per sensor
  // whether a taught touch has pressed it.
  std::vector<std::vector<int>> near_;
  std::vector<char> known_;
  // push_prior: per sensor, the motor a push there turns (-1: none) and which way (+1, -1); the
  // sensors the last interpretation answered by their push (pending until the next one, which
  // keeps them unless a teaching came first) and those kept; the sum of log(largest change /
  // largest pressure) over the taught examples, and their count.
  std::vector<int> push_motor_;
  std::vector<double> push_sign_;
  mutable std::vector<char> push_pending_;
  mutable std::vector<char> push_kept_;
  mutable bool push_pending_any_ = false;
  double push_log_sum_ = 0.0;
  std::size_t push_count_ = 0;
  void note_step(std::span<const float> touch, std::span<const double> change);
  // The push's guess for the pressed sensors of `rest` (nothing taught answers them), added to
  // `change`; the sensors go to `guessed`.
  void add_push(std::span<const float> rest, std::span<double> change,
                std::vector<std::uint16_t>& guessed) const;
  // keep: the pending pushes become kept; else they are dropped (the touch was taught).
  void settle_pushes(bool keep) const;
  mutable std::vector<float> near_touch_;
  void mark_known(std::span<const float> touch);
  // near_patches: whether a lone press on sensor s may be read as a neighbour: no taught touch
  // pressed it, and no push there was kept (push_prior: it means that push).
  bool movable(std::size_t s) const {
    return known_[s] == 0 && (push_kept_.empty() || push_kept_[s] == 0);
  }

  const robot::Description& robot_;
  Options options_;
  ExampleSet examples_;
  std::vector<MirrorPair> mirror_;
  std::vector<std::vector<double>> keyframes_;
  mutable Prediction scratch_;
};

}  // namespace tbt::interp
