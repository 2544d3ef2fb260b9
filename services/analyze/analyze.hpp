#pragma once
// The analyses of tbt-analyze, per user, written under one output directory with an index.md.
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "inputs.hpp"
#include "tbt/core/error.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::analyze {

struct Options {
  std::filesystem::path out;
  std::string user;            // empty: every user
  double window = 300.0;       // s, the learning curve's window
  std::vector<double> alphas;  // elastic-net mixing values, each in [0, 1]
  std::vector<double> gammas;  // keyframe-projection penalties (rad^2), each >= 0
  double lambda = 0.01;        // elastic-net penalty (rad)
  // Table I's directions completed to a basis of R^m (the paper's: 0.0 at q = m), or the span of
  // the data only (--basis span).
  bool complete_basis = true;
};

// The keyframes before each of one user's examples (in their order), from that user's own
// motions: the latest rt/tbt/motion at or before the example that the user published (the
// editor's user then), or, where the recording does not say whose a motion is, one of the
// example's motion name; the last such motion when none came before; from the examples alone
// (keyframes_before_examples()) when the user has none. `note` says which.
std::vector<std::vector<std::vector<double>>> keyframes_for(
    const Dataset& data, std::span<const analysis::Example> examples, std::string& note);

// Defaults when the command line gives none: alpha 0, 0.1 ... 1; gamma 0, 0.0005 ... 0.004 rad^2
// (the papers' 3.52 in degrees^2 is about 0.0011 rad^2).
std::vector<double> default_alphas();
std::vector<double> default_gammas();

struct Summary {
  std::vector<std::string> users;    // analysed, in order
  std::vector<std::string> files;    // written, relative to Options::out
  std::vector<std::string> skipped;  // "user: analysis: why" for analyses that could not run
  std::vector<std::string> notes;    // "user: ...": what was left out, several optima
};

// Errors (nothing useful written): no examples (for the user), an invalid example set, examples
// whose sensor or motor count differs from the robot's, an output directory that cannot be made
// or written. An analysis that cannot run on one user's data (one example only, no touch times)
// is skipped and listed in Summary::skipped and index.md.
Result<Summary> run(const Dataset& data, const robot::Description& robot, const Options& options);

}  // namespace tbt::analyze
