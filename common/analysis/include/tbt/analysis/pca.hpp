#pragma once
// PCA reconstruction error of the motor changes, paper 000 (Teaching by Touching: Interpretation of
// Tactile Instructions..., section IV and Table I, "reconstruction error for different number of
// dimensions").
//
// For an example e with change M_e in R^m and orthonormal principal directions v_1 ... v_q,
//   eps_q(e) = || M_e - sum_{i=1..q} (M_e^T v_i) v_i ||_inf          (infinity norm)
// and Table I reports, for q = 1 ... m, the MEAN of eps_q(e) over the examples e ("averaged over
// all the examples e, 1 <= e <= E"). The three columns differ only in the data the directions
// come from:
//   P.E. (previous examples): the PCA of M_1 ... M_{e-1}; the example itself is not in it, so the
//        column measures how well earlier meanings predict the subspace of a new one. e = 1 has
//        no previous example and is left out of the mean (there is no subspace to project on).
//   A.E. (all examples):      the PCA of M_1 ... M_E, the same directions for every e (the example
//        itself included): the best any q-dimensional subspace of these data can do.
//   P.P. (previous postures): the PCA of the postures "the user brought the robot to before
//        teaching M_e" (absolute joint angles, not changes); the change M_e is projected on them.
//        Examples with no posture before them are left out of the mean.
// Reading of the details the paper leaves open, each an option where it matters:
//   - Directions are the right singular vectors of the data rows, ordered by decreasing singular
//     value, NOT centred by default: the paper's error formula projects through the origin (no
//     mean), and its follow-up (paper 002) uses the linear span of keyframe postures, so the
//     subspace is linear. PcaOptions::centre = true takes the covariance's eigenvectors instead
//     (the projection stays through the origin, as the formula is written).
//   - Fewer directions than q (the data have rank r < q, e.g. P.E. for e <= q): the subspace is
//     the data's whole span (r directions) with PcaOptions::complete_basis = false. The paper's
//     Table I shows 0.0 at q = 22 in every column, which needs a full basis even for the first
//     examples (what MATLAB's princomp returns), so the default, complete_basis = true, completes
//     the directions to an orthonormal basis of R^m (deterministically, but the completing
//     directions are arbitrary, so errors for r < q < m then depend on that choice).
// Units: those of the changes (radians from the database; Table I is in degrees: pass a scale of
// 180/pi to to_table()).
#include <Eigen/Core>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "tbt/analysis/example.hpp"
#include "tbt/analysis/table.hpp"
#include "tbt/core/error.hpp"

namespace tbt::analysis {

struct PcaOptions {
  bool centre = false;
  bool complete_basis = true;     // the paper's (0.0 at q = m); false: the data's span only
  double rank_tolerance = 1e-10;  // singular values below this times the largest count as zero
};

// m x r, orthonormal columns, decreasing singular value; r = rank (m with complete_basis).
// `rows` is k x m with k >= 0 (no rows: no directions, or the identity with complete_basis).
// Errors: m = 0, a non-finite value.
Result<Eigen::MatrixXd> principal_directions(const Eigen::MatrixXd& rows,
                                             const PcaOptions& options = {});

// eps_q for q = 1 ... x.size() (vector of length m); q beyond the directions' count uses them all.
// Errors: directions with another row count than x's length, non-finite x.
Result<Eigen::VectorXd> reconstruction_errors(const Eigen::VectorXd& x,
                                              const Eigen::MatrixXd& directions);

struct ReconstructionTable {
  // Per example (row e) and q = 1 ... m (column q-1); NaN where the column has no subspace for e.
  Eigen::MatrixXd previous_examples;
  Eigen::MatrixXd all_examples;
  Eigen::MatrixXd previous_postures;
  // Table I: the mean over the examples that have a value, per q (NaN when none has).
  Eigen::VectorXd previous_examples_mean;
  Eigen::VectorXd all_examples_mean;
  Eigen::VectorXd previous_postures_mean;
  std::size_t previous_examples_count = 0;  // examples in each mean
  std::size_t all_examples_count = 0;
  std::size_t previous_postures_count = 0;
};

// postures_before[e]: the postures (one per row, m columns) known before example e was taught.
// An empty vector (no postures at all) leaves P.P. NaN. Errors: an invalid set, a
// postures_before of another length than the set, a posture matrix with other than m columns or a
// non-finite value.
Result<ReconstructionTable> reconstruction_error_table(
    std::span<const Example> examples, const std::vector<Eigen::MatrixXd>& postures_before,
    const PcaOptions& options = {});

// The postures known before each example from the examples alone: before e, the posture each
// earlier example was taught at and the one its change led to (posture_i, posture_i + change_i,
// i < e), and the posture e itself is taught at (posture_e, where the user brought the robot
// before teaching). Examples without a posture contribute none. A recording knows more (every
// posture the robot was brought to, taught or not); the caller can build postures_before from it.
std::vector<Eigen::MatrixXd> postures_before_examples(std::span<const Example> examples);

// Table I for one user: columns "q", "P.E.", "A.E.", "P.P.", values times `scale`.
Table to_table(const ReconstructionTable& table, double scale = 1.0, int precision = 1);
// Table I for several users side by side: "q", then "<user> P.E.", "<user> A.E.", "<user> P.P."
// per user, in the given order. Users with different m: rows up to the largest, "nan" beyond.
Table reconstruction_table(const std::vector<std::pair<std::string, ReconstructionTable>>& per_user,
                           double scale = 1.0, int precision = 1);

}  // namespace tbt::analysis
