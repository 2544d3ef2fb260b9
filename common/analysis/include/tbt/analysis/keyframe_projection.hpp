#pragma once
// Projection of a predicted change onto the keyframe subspace with an L1 penalty, paper 002
// (A study on the use of tactile instructions..., section 3.2, eq. (4)-(5), Figs. 8-10).
//
// Gamma_e = [F_1 ... F_k'] holds, as columns, the keyframe postures available before example
// e + 1 is taught; the prediction p_{e+1} is replaced by q_{e+1} = Gamma_e rho_{e+1} with
//   rho_{e+1} = argmin_rho || p_{e+1} - Gamma_e rho ||_2^2 + gamma || rho ||_1        (eq. 4)
// (tbt::interp::project_onto_keyframes, the interpreter's own refinement; gamma = 0 is least
// squares), and for each gamma the sweep reports the means over the cases of: G(rho_{e+1})
// (Fig. 8), G(q_{e+1}) (Fig. 9; all-zero vectors left out of both Gini means) and
//   delta_e = || M_{e+1} - Gamma_e rho_{e+1} ||_2                                   (eq. 5, Fig.
//   10)
// (the paper writes Gamma_{e+1} in eq. 5; the frames are those before e + 1 is taught, Gamma_e),
// beside the unprojected error || M_{e+1} - p_{e+1} ||_2 for comparison. The papers found
// gamma ~ 3.52 best on their data. A case with no keyframe is left out (nothing to project on).
#include <Eigen/Core>
#include <span>
#include <vector>

#include "tbt/analysis/elastic_net.hpp"
#include "tbt/analysis/example.hpp"
#include "tbt/analysis/table.hpp"
#include "tbt/core/error.hpp"

namespace tbt::analysis {

// One evaluation: a prediction, the change the teacher actually showed, the frames before it.
struct ProjectionCase {
  Eigen::VectorXd prediction;               // p_{e+1}, length m
  Eigen::VectorXd target;                   // M_{e+1}, length m
  std::vector<std::vector<double>> frames;  // keyframe postures (each length m), may be empty
};

struct GammaPoint {
  double gamma = 0.0;
  double coefficient_gini = 0.0;     // mean G(rho)
  double projection_gini = 0.0;      // mean G(q)
  double error = 0.0;                // mean delta
  double unprojected_error = 0.0;    // mean || M - p ||_2 over the same cases
  std::size_t cases = 0;             // cases with at least one frame
  std::size_t zero_rho = 0;          // rho left out of its Gini mean (zero, kGiniZeroTolerance)
  std::size_t zero_projections = 0;  // q left out of its Gini mean
};

// Errors: no cases, sizes that disagree, non-finite values, no gammas, a negative or non-finite
// gamma, no case with a frame.
Result<std::vector<GammaPoint>> keyframe_projection_sweep(std::span<const ProjectionCase> cases,
                                                          std::span<const double> gammas);

// frames_before[e]: the keyframe postures available before example e is taught.
// Cases for e = 2 ... E (0-based 1 ... E-1) from the elastic-net one-step predictions.
// Errors: an invalid set, frames_before of another length, options (as one_step_predictions()).
Result<std::vector<ProjectionCase>> projection_cases(
    std::span<const Example> examples,
    const std::vector<std::vector<std::vector<double>>>& frames_before,
    const ElasticNetOptions& options);

// Keyframes from the examples alone: before example e, the latest posture reached
// (posture_i + change_i) at each (motion, keyframe) of the examples i < e; an example with no
// keyframe (-1) adds its reached posture as a frame of its own. Examples without a posture add
// nothing. The motion file (or a recording's rt/tbt/motion) knows the real keyframes, including
// those never taught; prefer it when there is one.
std::vector<std::vector<std::vector<double>>> keyframes_before_examples(
    std::span<const Example> examples);

// Columns "gamma", "coefficient_gini", "projection_gini", "error", "unprojected_error", "cases",
// "zero_rho", "zero_projections" (the counts as integers).
Table to_table(std::span<const GammaPoint> points, int precision = 4);

}  // namespace tbt::analysis
