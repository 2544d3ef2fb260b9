#pragma once
// The robot's support on the floor, as a real robot can know it: the centre of mass of the links
// at their poses (from the URDF's masses), the collision-box corners nearest the floor, and the
// 2-D convex geometry of the support polygon. Pure: no clock, no DDS; shared by the interpreter's
// balance refinement, the CoG estimator and the simulator's ground truth.
#include <Eigen/Geometry>
#include <span>
#include <vector>

#include "tbt/robot/description.hpp"

namespace tbt::state {

using Point2 = Eigen::Vector2d;

// Centre of mass of the links at `poses` (indexed like robot.links(); any common frame).
Eigen::Vector3d centre_of_mass(const robot::Description& robot,
                               std::span<const Eigen::Isometry3d> poses);

// Every collision box's 8 corners at `poses`, appended to `out` (cleared first) in a fixed order:
// link by link, box by box, corner c at (±x, ±y, ±z)/2 with bit 0, 1, 2 of c giving +. The same
// index is the same body point at any posture.
void box_corners(const robot::Description& robot, std::span<const Eigen::Isometry3d> poses,
                 std::vector<Eigen::Vector3d>& out);

// (a - o) x (b - o): twice the signed area of the triangle o, a, b (> 0 counter-clockwise);
// cross(a, b, p) / |b - a| is p's signed distance from the line a -> b (> 0 on its left: inside).
double cross(const Point2& o, const Point2& a, const Point2& b);

// Andrew's monotone chain over `points` (reordered in place): the hull, counter-clockwise, with
// no repeated or collinear vertices, in the first returned-count entries. Fewer than 3 distinct
// points come back as they are (1 or 2: a corner or an edge).
std::size_t convex_hull(std::vector<Point2>& points);

// How far inside the polygon `hull` (counter-clockwise) p lies: the distance to the nearest edge's
// line, the least over the edges (inside: the distance to the boundary; outside: negative, the
// farthest violated edge line, at most the distance to the polygon; affine along a segment within
// one edge's reach, which the balance refinement relies on); for a hull of 1 or 2 points (no
// area), minus the distance to it; -infinity for an empty hull.
double depth_in(std::span<const Point2> hull, const Point2& p);

// The area centroid of a convex polygon (the mean of the points when it has no area).
Point2 area_centroid(std::span<const Point2> hull);

// Of `corners` (z up), those within `band` of the lowest: their x-y hull into `hull`, and the
// index of the lowest corner. Returns the lowest z.
double support_polygon(std::span<const Eigen::Vector3d> corners, double band,
                       std::vector<Point2>& hull, std::size_t* lowest_index = nullptr);

// The footprint of what carries the robot: the x-y hull of every box (8 consecutive entries of
// `corners`, as box_corners gives them) with a corner within `band` of `floor`, all its corners.
// Standing on its toes, the whole foot: the CoM over it rocks back onto the sole; beyond it, the
// robot falls.
void footprint(std::span<const Eigen::Vector3d> corners, double floor, double band,
               std::vector<Point2>& hull);

}  // namespace tbt::state
