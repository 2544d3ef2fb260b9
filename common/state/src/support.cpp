#include "tbt/state/support.hpp"

#include <algorithm>
#include <limits>

namespace tbt::state {

double cross(const Point2& o, const Point2& a, const Point2& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

namespace {

double distance_to_segment(const Point2& p, const Point2& a, const Point2& b) {
  const Point2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

}  // namespace

Eigen::Vector3d centre_of_mass(const robot::Description& robot,
                               std::span<const Eigen::Isometry3d> poses) {
  Eigen::Vector3d weighted = Eigen::Vector3d::Zero();
  double mass = 0.0;
  for (std::size_t l = 0; l < poses.size() && l < robot.links().size(); ++l) {
    const robot::Inertial& in = robot.links()[l].inertial;
    weighted += in.mass * (poses[l] * in.com);
    mass += in.mass;
  }
  if (mass > 0.0) return weighted / mass;
  return poses.empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(poses.front().translation());
}

void box_corners(const robot::Description& robot, std::span<const Eigen::Isometry3d> poses,
                 std::vector<Eigen::Vector3d>& out) {
  out.clear();
  for (std::size_t l = 0; l < poses.size() && l < robot.links().size(); ++l) {
    for (const robot::Box& box : robot.links()[l].collision) {
      const Eigen::Isometry3d frame = poses[l] * box.origin;
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d local((c & 1 ? 0.5 : -0.5) * box.size.x(),
                                    (c & 2 ? 0.5 : -0.5) * box.size.y(),
                                    (c & 4 ? 0.5 : -0.5) * box.size.z());
        out.push_back(frame * local);
      }
    }
  }
}

std::size_t convex_hull(std::vector<Point2>& points) {
  std::ranges::sort(points, [](const Point2& a, const Point2& b) {
    return a.x() != b.x() ? a.x() < b.x() : a.y() < b.y();
  });
  const auto same = [](const Point2& a, const Point2& b) { return (a - b).norm() < 1e-9; };
  points.erase(std::unique(points.begin(), points.end(), same), points.end());
  const std::size_t n = points.size();
  if (n < 3) return n;
  // The chain is built after the sorted points, in the same vector (capacity 3n: no allocation
  // once the caller's buffer has grown), then moved to the front.
  points.resize(3 * n);
  const auto hull = points.begin() + static_cast<std::ptrdiff_t>(n);
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 1e-12) --k;
    hull[k++] = points[i];
  }
  for (std::size_t i = n - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i]) <= 1e-12) --k;
    hull[k++] = points[i];
  }
  --k;  // the last point repeats the first
  std::copy(hull, hull + static_cast<std::ptrdiff_t>(k), points.begin());
  points.resize(k);
  return k;
}

double depth_in(std::span<const Point2> hull, const Point2& p) {
  if (hull.empty()) return -std::numeric_limits<double>::infinity();
  if (hull.size() == 1) return -(p - hull[0]).norm();
  if (hull.size() == 2) return -distance_to_segment(p, hull[0], hull[1]);
  double depth = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Point2& a = hull[i];
    const Point2& b = hull[(i + 1) % hull.size()];
    depth = std::min(depth, cross(a, b, p) / (b - a).norm());
  }
  return depth;
}

Point2 area_centroid(std::span<const Point2> hull) {
  Point2 mean = Point2::Zero();
  for (const Point2& p : hull) mean += p;
  mean /= static_cast<double>(std::max<std::size_t>(hull.size(), 1));
  if (hull.size() < 3) return mean;
  double area = 0.0;
  Point2 c = Point2::Zero();
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Point2 a = hull[i] - mean;
    const Point2 b = hull[(i + 1) % hull.size()] - mean;
    const double w = a.x() * b.y() - b.x() * a.y();
    area += w;
    c += w * (a + b);
  }
  return area > 0.0 ? Point2(mean + c / (3.0 * area)) : mean;
}

double support_polygon(std::span<const Eigen::Vector3d> corners, double band,
                       std::vector<Point2>& hull, std::size_t* lowest_index) {
  hull.clear();
  double lowest = std::numeric_limits<double>::infinity();
  std::size_t at = 0;
  for (std::size_t i = 0; i < corners.size(); ++i) {
    if (corners[i].z() < lowest) {
      lowest = corners[i].z();
      at = i;
    }
  }
  for (const Eigen::Vector3d& c : corners) {
    if (c.z() <= lowest + band) hull.emplace_back(c.x(), c.y());
  }
  convex_hull(hull);
  if (lowest_index) *lowest_index = at;
  return lowest;
}

void footprint(std::span<const Eigen::Vector3d> corners, double floor, double band,
               std::vector<Point2>& hull) {
  hull.clear();
  for (std::size_t box = 0; box + 8 <= corners.size(); box += 8) {
    const auto of_box = corners.subspan(box, 8);
    if (std::ranges::none_of(of_box, [&](const Eigen::Vector3d& c) { return c.z() <= floor + band; }))
      continue;
    for (const Eigen::Vector3d& c : of_box) hull.emplace_back(c.x(), c.y());
  }
  convex_hull(hull);
}

}  // namespace tbt::state
