#pragma once
// Refinements applied to a predicted posture change, each optional (common/interp/README.md,
// "Refinements"): keyframe-subspace projection with an L1 penalty, left/right mirror symmetry,
// joint limits and a maximum change per instruction, and keeping the centre of mass over the
// support polygon.
#include <Eigen/Core>
#include <span>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::interp {

// Minimises ||change - G rho||^2 + gamma ||rho||_1 over rho, G = [keyframe postures as columns]
// (papers: gamma ~ 3.5 best), and replaces `change` by G rho. No keyframes: unchanged.
// Returns rho. gamma <= 0 is least squares (minimum-norm rho if the keyframes are dependent);
// otherwise exactly (an active-set method on the dual, refine.cpp). A keyframe of another length
// than `change` is a programming error (std::invalid_argument).
Eigen::VectorXd project_onto_keyframes(std::span<double> change,
                                       const std::vector<std::vector<double>>& keyframes,
                                       double gamma);

// Left/right partners derived from the description's geometry (a joint whose origin and axis are
// the mirror image, through the x-z plane, of another's), with the sign that maps one angle onto
// the other. A joint on the plane of symmetry (e.g. neck yaw) is its own partner.
// Geometry at the zero posture: partners' world positions mirror y -> -y within 1 mm; a rotation
// axis mirrors as a pseudo-vector (x, y, z) -> (-x, y, -z), a prismatic one as (x, -y, z); the
// sign is +1 if the partner's axis equals that image, -1 if its negation. Indices are motor
// indices; joints without a mirror image are left out. Each motor appears in one pair at most.
struct MirrorPair {
  int a = -1;
  int b = -1;
  double sign = 1.0;  // posture_b = sign * posture_a for a symmetric posture
};
std::vector<MirrorPair> mirror_pairs(const robot::Description& robot);

// Makes posture + change symmetric (each pair averaged), changing `change` only. A self-paired
// joint with sign -1 (a yaw on the plane) goes to 0.
void symmetrize(std::span<const double> posture, std::span<double> change,
                const std::vector<MirrorPair>& pairs);

// Clamps each |change| to max_change (<= 0: no such limit) and posture + change into the joint
// limits (the limits win where the two disagree).
void clamp_change(const robot::Description& robot, std::span<const double> posture,
                  std::span<double> change, double max_change);

// Centre of mass of the robot at `posture` with its root at `root` (world frame).
Eigen::Vector3d centre_of_mass(const robot::Description& robot, std::span<const double> posture,
                               const Eigen::Isometry3d& root = Eigen::Isometry3d::Identity());

// If the projection of the centre of mass at posture + change falls outside the support polygon
// of the feet (the lowest boxes' bottom faces at the new posture, shrunk by `margin` m), adjusts
// `change` (least-squares on the leg joints) until it is inside. Returns false when it cannot.
// Model: root upright at the identity; the support is the convex hull in x-y of the collision-box
// corners within 3 mm of the lowest; the leg joints are those on the paths from the root to the
// supporting boxes. Damped Gauss-Newton with a numerical Jacobian moves the COM projection a
// millimetre deeper than `margin` while keeping the supporting soles flat (a sole the requested
// change tilted is flattened), never past a joint limit. Only leg joints change; on failure
// `change` holds the best posture found.
bool keep_balance(const robot::Description& robot, std::span<const double> posture,
                  std::span<double> change, double margin = 0.005);

}  // namespace tbt::interp
