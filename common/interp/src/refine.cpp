#include "tbt/interp/refine.hpp"

#include "tbt/state/support.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

namespace tbt::interp {
namespace {

void require(bool condition, const char* what) {
  if (!condition) throw std::invalid_argument(what);
}

double soft_threshold(double x, double t) {
  return x > t ? x - t : (x < -t ? x + t : 0.0);
}

// ---- the support polygon (geometry in tbt/state/support.hpp) -----------------------------

using Point = state::Point2;
using state::area_centroid;
using state::cross;
using state::depth_in;

Eigen::Vector3d com_of(const robot::Description& robot,
                       const std::vector<Eigen::Isometry3d>& poses) {
  return state::centre_of_mass(robot, poses);
}

// The support at a posture with the root upright at the origin: the hull of the box corners
// within kSupportBand of the lowest one, the boxes they belong to, and the COM projection.
constexpr double kSupportBand = 0.003;

// A box that carries the support, and which of its axes (box frame) points down when it rests
// flat: the one closest to world down at the description's zero posture (a standing pose: see
// Description::standing_height), so a sole tilted by more than 45 degrees is still a sole.
struct Sole {
  std::size_t link = 0;
  std::size_t box = 0;
  Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
  double half_length = 0.0;  // largest half-extent of the sole face, m
};

void find_sole_axes(const robot::Description& robot, std::vector<Sole>& soles) {
  const std::vector<Eigen::Isometry3d> zero = robot.forward_kinematics();
  for (Sole& sole : soles) {
    const robot::Box& box = robot.links()[sole.link].collision[sole.box];
    const Eigen::Matrix3d r = (zero[sole.link] * box.origin).linear();
    Eigen::Index axis = 0;
    r.row(2).cwiseAbs().maxCoeff(&axis);  // world z of each box axis
    sole.down = Eigen::Vector3d::Zero();
    sole.down(axis) = r(2, axis) < 0.0 ? 1.0 : -1.0;
    sole.half_length = 0.0;
    for (Eigen::Index k = 0; k < 3; ++k) {
      if (k != axis) sole.half_length = std::max(sole.half_length, 0.5 * box.size(k));
    }
  }
}

struct Support {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<Point> hull;
  std::vector<Sole> soles;
  Point com = Point::Zero();
};

Support support_at(const robot::Description& robot, std::span<const double> posture) {
  Support s;
  s.poses = robot.forward_kinematics(posture);
  struct Corner {
    Eigen::Vector3d p;
    std::size_t link;
    std::size_t box;
  };
  std::vector<Corner> corners;
  double lowest = std::numeric_limits<double>::infinity();
  for (std::size_t l = 0; l < robot.links().size(); ++l) {
    const auto& boxes = robot.links()[l].collision;
    for (std::size_t b = 0; b < boxes.size(); ++b) {
      const Eigen::Isometry3d frame = s.poses[l] * boxes[b].origin;
      for (int i = 0; i < 8; ++i) {
        const Eigen::Vector3d local((i & 1 ? 0.5 : -0.5) * boxes[b].size.x(),
                                    (i & 2 ? 0.5 : -0.5) * boxes[b].size.y(),
                                    (i & 4 ? 0.5 : -0.5) * boxes[b].size.z());
        corners.push_back({frame * local, l, b});
        lowest = std::min(lowest, corners.back().p.z());
      }
    }
  }
  std::vector<Point> points;
  for (const Corner& c : corners) {
    if (c.p.z() > lowest + kSupportBand) continue;
    points.emplace_back(c.p.x(), c.p.y());
    if (std::ranges::none_of(s.soles,
                             [&](const Sole& o) { return o.link == c.link && o.box == c.box; })) {
      s.soles.push_back({c.link, c.box});
    }
  }
  state::convex_hull(points);
  s.hull = std::move(points);
  s.com = com_of(robot, s.poses).head<2>();
  return s;
}

// Where the COM should go: itself if already `goal` deep in the polygon, else the first point
// on the way to the polygon's centroid that is (or the centroid, if the polygon is too small).
// Each edge's depth is affine along that segment, so the point is exact and moves smoothly.
Point balance_target(const Support& s, double goal) {
  if (depth_in(s.hull, s.com) >= goal) return s.com;
  const Point centre = area_centroid(s.hull);
  if (s.hull.size() < 3 || depth_in(s.hull, centre) <= goal) return centre;
  double t = 0.0;
  for (std::size_t i = 0; i < s.hull.size(); ++i) {
    const Point& a = s.hull[i];
    const Point& b = s.hull[(i + 1) % s.hull.size()];
    const double len = (b - a).norm();
    const double d0 = cross(a, b, s.com) / len;
    const double d1 = cross(a, b, centre) / len;
    if (d0 < goal) t = std::max(t, (goal - d0) / (d1 - d0));
  }
  return s.com + std::min(t, 1.0) * (centre - s.com);
}

// ---- the keyframe projection's lasso: min ||y - G rho||^2 + gamma |rho|_1 -----------------

// Its optimality conditions, to a relative tolerance: |g_j . r| <= gamma/2 for every keyframe,
// = sign(rho_j) gamma/2 where rho_j != 0 (r = y - G rho).
bool lasso_optimal(const Eigen::MatrixXd& g, const Eigen::VectorXd& y, double gamma,
                   const Eigen::VectorXd& rho) {
  const Eigen::VectorXd r = y - g * rho;
  const double bound = 0.5 * gamma;
  for (Eigen::Index j = 0; j < g.cols(); ++j) {
    const double slack = 1e-6 * (bound + g.col(j).norm() * y.norm());
    const double c = g.col(j).dot(r);
    if (std::abs(c) > bound + slack) return false;
    if (rho(j) != 0.0 && std::abs(c - std::copysign(bound, rho(j))) > slack) return false;
  }
  return true;
}

// The lasso's dual: the residual r = y - G rho is the point of the polytope
// {u : |g_j . u| <= gamma / 2 for every keyframe j} nearest y, and rho_j is the multiplier of
// keyframe j's constraint (its sign the side that holds). A primal active-set method from
// u = 0 (feasible): at most M constraints are active, so each step solves at most an M x M
// system (by QR of the active normals, not their Gram matrix, which squares the conditioning)
// and the whole takes a few dozen steps however many the keyframes — cyclic coordinate descent
// crawled there (25 ms a call for 54 keyframes, seconds for hundreds). A constraint whose normal
// is nearly a combination of the active ones (nearly parallel keyframes) is not added: it would
// make the system singular and the method cycle; it may then be exceeded by a hair. Nothing when
// it cycles all the same or reaches its step bound.
std::optional<Eigen::VectorXd> lasso_active_set(const Eigen::MatrixXd& g, const Eigen::VectorXd& y,
                                                double gamma) {
  constexpr double kDependent = 1e-6;  // relative residual of a normal on the active ones' span
  const Eigen::Index m = g.rows();
  const Eigen::Index k = g.cols();
  const double bound = 0.5 * gamma;
  const double eps = 1e-13 * (1.0 + y.norm());
  Eigen::VectorXd u = Eigen::VectorXd::Zero(m);
  std::vector<Eigen::Index> active;  // keyframe of each active constraint
  std::vector<double> side;          // +1: g_j . u = bound, -1: g_j . u = -bound
  std::vector<char> ignored(static_cast<std::size_t>(k), 0);  // dependent on the active ones
  Eigen::MatrixXd normals;           // side * g_j of each active constraint, as columns
  Eigen::HouseholderQR<Eigen::MatrixXd> qr;
  const auto refactor = [&] {
    const auto n = static_cast<Eigen::Index>(active.size());
    normals.resize(m, n);
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto at = static_cast<std::size_t>(i);
      normals.col(i) = side[at] * g.col(active[at]);
    }
    if (n > 0) qr.compute(normals);
  };
  // The multipliers of the nearest point to y on the active planes: N^T N l = N^T y - bound,
  // i.e. R^T R l = N^T y - bound with N = Q R.
  const auto multipliers = [&] {
    const auto n = static_cast<Eigen::Index>(active.size());
    if (n == 0) return Eigen::VectorXd();
    const auto r = qr.matrixQR().topLeftCorner(n, n).triangularView<Eigen::Upper>();
    Eigen::VectorXd l = normals.transpose() * y - Eigen::VectorXd::Constant(n, bound);
    r.transpose().solveInPlace(l);
    r.solveInPlace(l);
    return l;
  };
  const auto dependent = [&](Eigen::Index j) {
    if (active.empty()) return false;
    const Eigen::VectorXd c = qr.solve(Eigen::VectorXd(g.col(j)));
    return (g.col(j) - normals * c).norm() <= kDependent * g.col(j).norm();
  };
  Eigen::Index dropped = -1;  // the constraint the last step left
  const int max_steps = 10 * static_cast<int>(k + m);
  for (int step = 0; step < max_steps; ++step) {
    const Eigen::VectorXd lambda = multipliers();
    const Eigen::VectorXd direction =
        (active.empty() ? Eigen::VectorXd(y) : Eigen::VectorXd(y - normals * lambda)) - u;
    if (direction.norm() <= eps) {
      // At the minimum on these planes: optimal unless a constraint pulls the wrong way.
      Eigen::Index worst = -1;
      for (Eigen::Index i = 0; i < lambda.size(); ++i) {
        if (lambda(i) < 0.0 && (worst < 0 || lambda(i) < lambda(worst))) worst = i;
      }
      if (worst < 0) {
        Eigen::VectorXd rho = Eigen::VectorXd::Zero(k);
        for (std::size_t i = 0; i < active.size(); ++i) {
          rho(active[i]) = side[i] * lambda(static_cast<Eigen::Index>(i));
        }
        return rho;
      }
      dropped = active[static_cast<std::size_t>(worst)];
      active.erase(active.begin() + worst);
      side.erase(side.begin() + worst);
      std::ranges::fill(ignored, 0);
      refactor();
      continue;
    }
    // Walk towards it until a constraint blocks (an independent one: the active ones are all
    // orthogonal to the direction).
    double alpha = 1.0;
    Eigen::Index blocking = -1;
    double blocking_side = 0.0;
    while (true) {
      alpha = 1.0;
      blocking = -1;
      for (Eigen::Index j = 0; j < k; ++j) {
        const double along = g.col(j).dot(direction);
        if (ignored[static_cast<std::size_t>(j)] != 0 || std::abs(along) <= eps * g.col(j).norm() ||
            std::ranges::find(active, j) != active.end()) {
          continue;
        }
        const double s = along > 0.0 ? 1.0 : -1.0;
        const double room = std::max(0.0, bound - s * g.col(j).dot(u));
        if (room < alpha * std::abs(along)) {
          alpha = room / std::abs(along);
          blocking = j;
          blocking_side = s;
        }
      }
      if (blocking < 0 || !dependent(blocking)) break;
      ignored[static_cast<std::size_t>(blocking)] = 1;
    }
    if (alpha == 0.0 && blocking == dropped) return std::nullopt;  // cycling at a vertex
    u += alpha * direction;
    if (blocking >= 0) {
      active.push_back(blocking);
      side.push_back(blocking_side);
      refactor();
    }
    dropped = -1;
  }
  return std::nullopt;
}

// Cyclic coordinate descent keeping r = y - G rho (O(M) a coordinate), from rho = 0: slow on
// dependent keyframes but every sweep lowers the objective, so it never returns worse than no
// projection. The active-set method's fallback.
Eigen::VectorXd lasso_coordinate_descent(const Eigen::MatrixXd& g, const Eigen::VectorXd& y,
                                         double gamma) {
  const Eigen::Index k = g.cols();
  const Eigen::VectorXd norm2 = g.colwise().squaredNorm().transpose();
  const double tolerance = 1e-12 * (1.0 + y.norm());
  Eigen::VectorXd rho = Eigen::VectorXd::Zero(k);
  Eigen::VectorXd r = y;
  for (int sweep = 0; sweep < 2000; ++sweep) {
    double largest = 0.0;
    for (Eigen::Index j = 0; j < k; ++j) {
      if (!(norm2(j) > 0.0)) continue;  // an all-zero keyframe cannot help
      const double c = g.col(j).dot(r) + norm2(j) * rho(j);
      const double next = soft_threshold(c, 0.5 * gamma) / norm2(j);
      const double delta = next - rho(j);
      if (delta == 0.0) continue;
      r.noalias() -= delta * g.col(j);
      rho(j) = next;
      largest = std::max(largest, std::abs(delta) * std::sqrt(norm2(j)));
    }
    if (largest <= tolerance) break;
  }
  return rho;
}

Eigen::VectorXd lasso(const Eigen::MatrixXd& g, const Eigen::VectorXd& y, double gamma) {
  std::optional<Eigen::VectorXd> rho = lasso_active_set(g, y, gamma);
  if (rho && lasso_optimal(g, y, gamma, *rho)) return *rho;
  return lasso_coordinate_descent(g, y, gamma);
}

}  // namespace

Eigen::VectorXd project_onto_keyframes(std::span<double> change,
                                       const std::vector<std::vector<double>>& keyframes,
                                       double gamma) {
  const auto k = static_cast<Eigen::Index>(keyframes.size());
  if (k == 0) return {};
  const auto m = static_cast<Eigen::Index>(change.size());
  Eigen::MatrixXd g(m, k);
  for (Eigen::Index j = 0; j < k; ++j) {
    require(keyframes[static_cast<std::size_t>(j)].size() == change.size(),
            "project_onto_keyframes: a keyframe's length differs from the change's");
    g.col(j) = Eigen::Map<const Eigen::VectorXd>(keyframes[static_cast<std::size_t>(j)].data(), m);
  }
  const Eigen::Map<Eigen::VectorXd> y(change.data(), m);
  Eigen::VectorXd rho = Eigen::VectorXd::Zero(k);
  if (!(gamma > 0.0)) {
    // Least squares; the minimum-norm solution when keyframes are linearly dependent.
    rho = g.completeOrthogonalDecomposition().solve(y);
  } else {
    rho = lasso(g, y, gamma);
  }
  const Eigen::VectorXd projected = g * rho;
  std::ranges::copy(projected, change.begin());
  return rho;
}

std::vector<MirrorPair> mirror_pairs(const robot::Description& robot) {
  constexpr double kPositionTolerance = 0.001;  // m
  constexpr double kAxisTolerance = 1e-6;       // on the cosine
  const std::vector<Eigen::Isometry3d> poses = robot.forward_kinematics();
  const std::size_t n = robot.motor_count();
  std::vector<Eigen::Vector3d> position(n);
  std::vector<Eigen::Vector3d> axis(n);
  for (std::size_t i = 0; i < n; ++i) {
    const robot::Joint& j = robot.motor_joint(i);
    const Eigen::Isometry3d frame = poses[static_cast<std::size_t>(j.parent_link)] * j.origin;
    position[i] = frame.translation();
    axis[i] = (frame.linear() * j.axis).normalized();
  }
  std::vector<MirrorPair> pairs;
  std::vector<bool> used(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    if (used[i]) continue;
    const robot::JointType type = robot.motor_joint(i).type;
    const Eigen::Vector3d mirrored_position(position[i].x(), -position[i].y(), position[i].z());
    // A rotation axis is a pseudo-vector: mirroring through x-z flips its x and z; a
    // translation axis is an ordinary vector and flips y.
    const Eigen::Vector3d& a = axis[i];
    const Eigen::Vector3d mirrored_axis = type == robot::JointType::kPrismatic
                                              ? Eigen::Vector3d(a.x(), -a.y(), a.z())
                                              : Eigen::Vector3d(-a.x(), a.y(), -a.z());
    int best = -1;
    double best_distance = kPositionTolerance;
    double best_sign = 1.0;
    for (std::size_t j = i; j < n; ++j) {
      if (used[j] || (robot.motor_joint(j).type == robot::JointType::kPrismatic) !=
                         (type == robot::JointType::kPrismatic)) {
        continue;
      }
      const double distance = (position[j] - mirrored_position).norm();
      const double cosine = axis[j].dot(mirrored_axis);
      if (distance > best_distance || std::abs(cosine) < 1.0 - kAxisTolerance) continue;
      best = static_cast<int>(j);
      best_distance = distance;
      best_sign = cosine > 0.0 ? 1.0 : -1.0;
    }
    if (best < 0) continue;  // no mirror image: left out of symmetrisation
    used[i] = used[static_cast<std::size_t>(best)] = true;
    pairs.push_back({static_cast<int>(i), best, best_sign});
  }
  return pairs;
}

void symmetrize(std::span<const double> posture, std::span<double> change,
                const std::vector<MirrorPair>& pairs) {
  require(posture.size() == change.size(), "symmetrize: posture and change lengths differ");
  for (const MirrorPair& pair : pairs) {
    require(pair.a >= 0 && pair.b >= 0 && static_cast<std::size_t>(pair.a) < change.size() &&
                static_cast<std::size_t>(pair.b) < change.size(),
            "symmetrize: a pair's index is out of range");
    const auto a = static_cast<std::size_t>(pair.a);
    const auto b = static_cast<std::size_t>(pair.b);
    // Average a with the mirror image of b (for a == b with sign -1 this is 0: centred).
    const double mean = 0.5 * ((posture[a] + change[a]) + pair.sign * (posture[b] + change[b]));
    change[a] = mean - posture[a];
    if (b != a) change[b] = pair.sign * mean - posture[b];
  }
}

void clamp_change(const robot::Description& robot, std::span<const double> posture,
                  std::span<double> change, double max_change) {
  require(posture.size() == robot.motor_count() && change.size() == robot.motor_count(),
          "clamp_change: lengths differ from the motor count");
  for (std::size_t i = 0; i < change.size(); ++i) {
    double c = change[i];
    if (max_change > 0.0) c = std::clamp(c, -max_change, max_change);
    // The joint limits win over the speed limit (a posture outside them is never commanded). A
    // measured posture a hair outside a limit (servo noise) is not pulled in: no change is made
    // up where none was predicted; the change may only not go further out.
    const robot::Joint& j = robot.motor_joint(i);
    const double lo = std::min(j.lower, posture[i]);
    const double hi = std::max(j.upper, posture[i]);
    change[i] = std::clamp(posture[i] + c, lo, hi) - posture[i];
  }
}

Eigen::Vector3d centre_of_mass(const robot::Description& robot, std::span<const double> posture,
                               const Eigen::Isometry3d& root) {
  return com_of(robot, robot.forward_kinematics(posture, root));
}

bool keep_balance(const robot::Description& robot, std::span<const double> posture,
                  std::span<double> change, double margin) {
  const std::size_t n = robot.motor_count();
  require(posture.size() == n && change.size() == n,
          "keep_balance: lengths differ from the motor count");
  constexpr int kIterations = 30;
  constexpr int kHalvings = 8;
  constexpr double kStep = 1e-6;       // rad, numerical derivative
  constexpr double kDamping = 1e-3;    // m: keeps steps bounded near singular postures
  constexpr double kMaxStep = 0.3;     // rad, largest joint move per iteration
  const double goal = margin + 0.001;  // aim a millimetre deeper than required

  std::vector<double> q(n);
  for (std::size_t i = 0; i < n; ++i) q[i] = posture[i] + change[i];
  Support s = support_at(robot, q);
  if (depth_in(s.hull, s.com) >= margin) return true;

  // The soles that carry the robot now, and the leg joints: those on the paths from the root
  // to their links.
  std::vector<Sole> soles = s.soles;
  find_sole_axes(robot, soles);
  std::vector<std::size_t> legs;
  for (const Sole& sole : soles) {
    for (int joint = robot.links()[sole.link].parent_joint; joint >= 0;) {
      const robot::Joint& j = robot.joints()[static_cast<std::size_t>(joint)];
      if (j.motor >= 0 &&
          std::ranges::find(legs, static_cast<std::size_t>(j.motor)) == legs.end()) {
        legs.push_back(static_cast<std::size_t>(j.motor));
      }
      joint = robot.links()[static_cast<std::size_t>(j.parent_link)].parent_joint;
    }
  }
  if (legs.empty()) return false;
  const auto limit = [&](std::size_t motor, double value) {
    const robot::Joint& j = robot.motor_joint(motor);
    return std::clamp(value, j.lower, j.upper);
  };
  for (std::size_t motor : legs) q[motor] = limit(motor, q[motor]);

  // The residual, in metres: the COM projection minus its target (both move with the legs: the
  // root stays put, the feet move), and for each sole the horizontal part of its down axis times
  // its half-length (the height its edges differ by), so that balancing keeps the soles flat
  // instead of rolling onto an edge, and flattens a sole the requested change tilted.
  const auto rows = static_cast<Eigen::Index>(2 + 2 * soles.size());
  const auto residual = [&](const std::vector<double>& at, Support& out) {
    out = support_at(robot, at);
    Eigen::VectorXd r(rows);
    r.head<2>() = out.com - balance_target(out, goal);
    for (std::size_t k = 0; k < soles.size(); ++k) {
      const Sole& sole = soles[k];
      const robot::Box& box = robot.links()[sole.link].collision[sole.box];
      const Eigen::Vector3d down = (out.poses[sole.link] * box.origin).linear() * sole.down;
      r.segment<2>(static_cast<Eigen::Index>(2 + 2 * k)) = sole.half_length * down.head<2>();
    }
    return r;
  };
  Eigen::VectorXd r = residual(q, s);
  const auto m = static_cast<Eigen::Index>(legs.size());
  Eigen::MatrixXd jac(rows, m);
  std::vector<double> trial(n);
  Support scratch;
  for (int iteration = 0; iteration < kIterations && depth_in(s.hull, s.com) < margin;
       ++iteration) {
    for (Eigen::Index c = 0; c < m; ++c) {
      trial = q;
      const std::size_t motor = legs[static_cast<std::size_t>(c)];
      const double h = q[motor] + kStep <= robot.motor_joint(motor).upper ? kStep : -kStep;
      trial[motor] += h;
      jac.col(c) = (residual(trial, scratch) - r) / h;
    }
    // Damped least squares, dq = -J^T (J J^T + lambda^2 I)^-1 r, with the joints that sit at a
    // limit and would be pushed past it taken out (their column zeroed) until none is.
    Eigen::VectorXd dq;
    const Eigen::MatrixXd damping = kDamping * kDamping * Eigen::MatrixXd::Identity(rows, rows);
    for (Eigen::Index pass = 0; pass <= m; ++pass) {
      dq = -jac.transpose() * (jac * jac.transpose() + damping).ldlt().solve(r);
      bool blocked = false;
      for (Eigen::Index c = 0; c < m; ++c) {
        const std::size_t motor = legs[static_cast<std::size_t>(c)];
        const robot::Joint& j = robot.motor_joint(motor);
        if ((dq(c) > 0.0 && q[motor] >= j.upper) || (dq(c) < 0.0 && q[motor] <= j.lower)) {
          jac.col(c).setZero();
          blocked = true;
        }
      }
      if (!blocked) break;
    }
    if (dq.cwiseAbs().maxCoeff() > kMaxStep) dq *= kMaxStep / dq.cwiseAbs().maxCoeff();
    bool improved = false;
    for (int halving = 0; halving < kHalvings && !improved; ++halving, dq *= 0.5) {
      trial = q;
      for (Eigen::Index c = 0; c < m; ++c) {
        const std::size_t motor = legs[static_cast<std::size_t>(c)];
        trial[motor] = limit(motor, q[motor] + dq(c));
      }
      const Eigen::VectorXd next = residual(trial, scratch);
      if (next.norm() < r.norm()) {
        q = trial;
        r = next;
        s = std::move(scratch);
        improved = true;
      }
    }
    if (!improved) break;  // stuck (at the limits, or the target cannot be reached)
  }
  // On failure the change keeps the best posture found: closer to balanced than requested.
  for (std::size_t motor : legs) change[motor] = q[motor] - posture[motor];
  return depth_in(s.hull, s.com) >= margin;
}

}  // namespace tbt::interp
