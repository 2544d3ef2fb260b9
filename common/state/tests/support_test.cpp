// The support polygon's geometry and the robot's support at its standing posture.
#include "tbt/state/support.hpp"

#include <gtest/gtest.h>

namespace tbt::state {
namespace {

TEST(Support, HullIsCounterClockwiseWithoutInnerOrCollinearPoints) {
  std::vector<Point2> points = {{0, 0}, {1, 0}, {0.5, 0}, {1, 1}, {0, 1}, {0.5, 0.5}, {1, 1}};
  ASSERT_EQ(convex_hull(points), 4u);
  ASSERT_EQ(points.size(), 4u);
  double area = 0.0;
  for (std::size_t i = 0; i < 4; ++i) {
    const Point2& a = points[i];
    const Point2& b = points[(i + 1) % 4];
    area += a.x() * b.y() - b.x() * a.y();
  }
  EXPECT_NEAR(area / 2.0, 1.0, 1e-12);  // positive: counter-clockwise
}

TEST(Support, DepthIsTheDistanceInsideAndNegativeOutside) {
  std::vector<Point2> square = {{0, 0}, {2, 0}, {2, 2}, {0, 2}};
  convex_hull(square);
  EXPECT_NEAR(depth_in(square, {1, 1}), 1.0, 1e-12);
  EXPECT_NEAR(depth_in(square, {1.5, 1}), 0.5, 1e-12);
  EXPECT_NEAR(depth_in(square, {3, 1}), -1.0, 1e-12);
  // A segment (standing on an edge): any point off it is outside.
  const std::vector<Point2> edge = {{0, 0}, {0, 2}};
  EXPECT_NEAR(depth_in(edge, {-0.5, 1}), -0.5, 1e-12);
  EXPECT_LT(depth_in({}, {0, 0}), -1e300);
  EXPECT_NEAR(area_centroid(square).x(), 1.0, 1e-12);
}

TEST(Support, TheStandingRobotStandsOnItsSolesWithItsCentreOfMassBetweenThem) {
  const auto& robot = robot::Description::shipped();
  const Eigen::Isometry3d root(Eigen::Translation3d(0, 0, robot.standing_height()));
  const auto poses = robot.forward_kinematics({}, root);
  std::vector<Eigen::Vector3d> corners;
  box_corners(robot, poses, corners);
  std::size_t boxes = 0;
  for (const auto& l : robot.links()) boxes += l.collision.size();
  ASSERT_EQ(corners.size(), 8 * boxes);
  std::vector<Point2> hull;
  std::size_t lowest = 0;
  EXPECT_NEAR(support_polygon(corners, 0.003, hull, &lowest), 0.0, 1e-9);  // on the floor
  EXPECT_NEAR(corners[lowest].z(), 0.0, 1e-9);
  EXPECT_GE(hull.size(), 4u);
  const Eigen::Vector3d com = centre_of_mass(robot, poses);
  EXPECT_GT(com.z(), 0.05);
  EXPECT_GT(depth_in(hull, com.head<2>()), 0.005);  // well inside the feet
}

}  // namespace
}  // namespace tbt::state
