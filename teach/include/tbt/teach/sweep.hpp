#pragma once
// The evaluation matrix (teach/README.md): interpreter configurations (kernel x refinements) x
// teachers x seeds in fast mode, and its outputs — one CSV row per run, a Markdown table of mean ±
// sd per (configuration, teacher), and the learning curves (taught/touch ratio over the session).
#include <cstdint>
#include <string>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/interp/interpreter.hpp"
#include "tbt/teach/fast.hpp"
#include "tbt/teach/profile.hpp"
#include "tbt/teach/teacher.hpp"

namespace tbt::teach {

struct Config {
  std::string name;  // e.g. "tbt+residual+gamma"
  interp::Options options;
  // Not an interpreter: the protocol read exactly (read_protocol), a floor for the others; never
  // the best configuration.
  bool protocol = false;
};

// "tbt", "naive" or "knn" plus the refinements asked for; the name lists them in a fixed order.
// The context floor (interp::Options::context_floor, rad) is tbt-interpreter's default unless
// given: 0 adds "+nofloor" to the name, another value "+floor=<value>". `decompose` (tbt-norm and
// tbt-avg only; interp::Options::decompose) adds "+decompose" before the floor, `pattern_scales`
// (tbt-avg only; interp::Options::pattern_scales) "+pscale" after it, `derive_parts` (tbt-norm and
// tbt-avg; interp::Options::derive_parts) "+derive" after that, `cog_velocity`
// (interp::Options::cog_velocity: the context carries the CoG velocity) "+cog" last.
// `refresh_parts`, `split_parts` and `share_parts` (interp::Options; derived parts only) add
// "+refresh", "+split" and "+share" after "+derive"; `near_patches` (interp::Options) "+near"
// after those; `undamped` (tbt-avg only; interp::Options::damp_unexplained off) "+undamped" after
// that. Without it a configuration damps as the design does, so that every name means what it
// meant before the default changed. `majority` (tbt-avg only; interp::Options::majority_meaning)
// "+majority" after "+undamped"; without it every example of a pattern answers, as before.
// `complete` (with near_patches only; interp::Options::complete_patterns) "+complete" after
// "+majority"; without it a missed patch is read as the nearest taught one, as before. `push`
// (interp::Options::push_prior) "+push" after "+complete".
// What a configuration of the matrix turns on, each field the interp::Options one it names.
struct Refinements {
  bool residual = false;
  double gamma = -1.0;  // the projection's penalty, rad^2; < 0: no projection
  bool symmetry = false;
  bool balance = false;
  double context_floor = interp::kDefaultContextFloor;
  bool decompose = false;
  bool pattern_scales = false;
  bool derive_parts = false;
  bool cog_velocity = false;
  bool refresh_parts = false;
  bool split_parts = false;
  bool share_parts = false;
  bool near_patches = false;
  bool undamped = false;  // interp::Options::damp_unexplained off
  bool majority = false;  // interp::Options::majority_meaning
  bool complete = false;  // interp::Options::complete_patterns
  bool push = false;      // interp::Options::push_prior
  bool accept = false;    // interp::Options::accept_inferred
  bool operator==(const Refinements&) const = default;
};
Result<Config> make_config(const std::string& kernel, const Refinements& refinements = {});

// interp::recommended_options() as a configuration of the matrix ("tbt-avg"): the one this
// sweep chose (teach/README.md, Results). Symmetry is for symmetric motions, on request.
Config recommended_config();

// The matrix: each kernel with no refinement, each refinement alone, residual with each other
// one, and all of them (gamma is the projection's penalty, in rad^2), all with the default
// context floor (or the one given); then the plain kernel, tbt-norm with residual storage and
// the default without the floor; tbt-norm and tbt-avg decomposing; tbt-avg with pattern scales,
// alone and decomposing; tbt-avg deriving parts, alone and decomposing; the default with the CoG
// velocity in the context; tbt-avg deriving parts refreshed, and split; tbt-avg reading near
// patches, alone and with split and shared parts; those undamped, with the majority meaning, and
// completing patterns (the default); last the protocol read
// exactly (a floor, not an interpreter).
std::vector<Config> standard_configs(double gamma,
                                     double context_floor = interp::kDefaultContextFloor);

struct RunRow {
  std::string config;
  std::string teacher;
  double tolerance = 0.0;
  std::uint64_t seed = 0;
  RunMetrics metrics;
};

// Runs every (config, profile, seed): seeds are profile.seed + 0 ... seeds - 1. `jobs` threads.
// Rows come back in matrix order whatever the threads did.
Result<std::vector<RunRow>> run_sweep(const std::vector<Profile>& profiles,
                                      const robot::Description& robot,
                                      const std::vector<Config>& configs, int seeds, int jobs,
                                      Measurement measurement = {});

// The goals (teach/README.md) for one run: the last quarter's ratio below half of the first
// quarter's, the whole session below 11 % (the papers: 96 instructions for 868 touches), the final
// error within the tolerance.
struct Goals {
  bool falling = false;
  bool below_papers = false;
  bool within_tolerance = false;
};
Goals goals_of(const RunRow& row);

std::string runs_csv(const std::vector<RunRow>& rows);
// Reads runs_csv()'s text back (the per-touch logs are not in it): to summarise a sweep again
// without running it. `profiles` give each teacher's tolerance. Errors name the line.
Result<std::vector<RunRow>> parse_runs_csv(std::string_view text,
                                           const std::vector<Profile>& profiles);
// The kind of a generated teacher, from its name `<kind>-<seed>` (teach/population); "" for
// another name.
std::string teacher_kind(std::string_view name);
// One section per teacher (rows: configurations; columns: means ± sd), then an overview over all
// teachers (total teachings, goals met) and the default-versus-naive comparison for `best`.
std::string summary_markdown(const std::vector<RunRow>& rows, const std::vector<Config>& configs,
                             const std::vector<Profile>& profiles, const std::string& best);
// The configuration with the fewest teachings (sum over teachers of the mean over seeds) among
// those where at least 90 % of the runs end within 1.5 x the tolerance: a run that ends a hair
// outside after the teacher gave up at one keyframe must not disqualify a configuration; one that
// often fails, or fails far, must. If none qualifies, `qualified` is false and the configuration
// is the one with the most runs within (then the fewest teachings): the summary says so.
struct BestConfig {
  std::string name;
  bool qualified = false;
  int runs = 0, within = 0;  // of `name`: its runs, and those within 1.5 x the tolerance
};
BestConfig best_config(const std::vector<RunRow>& rows, const std::vector<Config>& configs);
// The sentence a summary gives for `best`.
std::string best_config_sentence(const BestConfig& best);

// Learning curves: the session's touches cut into `bins` equal parts by touch index; in each
// the ratio taught/touches; mean and sd over seeds per (config, teacher).
struct CurvePoint {
  std::string config;
  std::string teacher;
  double percent = 0.0;  // the bin's end, % of the session's touches
  double mean = 0.0;
  double sd = 0.0;
};
std::vector<CurvePoint> learning_curves(const std::vector<RunRow>& rows, int bins);
std::string curves_csv(const std::vector<CurvePoint>& curves);
// One plot per teacher, a line per listed configuration.
Result<std::string> curves_svg(const std::vector<CurvePoint>& curves, const std::string& teacher,
                               const std::vector<std::string>& configs);

}  // namespace tbt::teach
