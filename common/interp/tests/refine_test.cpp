// Refinements of a predicted change (common/interp/README.md, "Refinements") on the shipped
// M3-Neony model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "tbt/interp/refine.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::interp {
namespace {

class RefineTest : public ::testing::Test {
 protected:
  static const robot::Description& robot() { return robot::Description::shipped(); }
  static std::size_t motor(const std::string& name) {
    auto i = robot().motor_index(name);
    EXPECT_TRUE(i.has_value()) << name;
    return static_cast<std::size_t>(i.value_or(0));
  }
  static std::vector<double> posture(
      std::initializer_list<std::pair<std::string, double>> joints = {}) {
    std::vector<double> p(robot().motor_count(), 0.0);
    for (const auto& [name, value] : joints) p[motor(name)] = value;
    return p;
  }
};

std::vector<double> pseudo_random(std::size_t n, std::uint64_t seed) {
  std::vector<double> v(n);
  for (double& x : v) {
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    x = static_cast<double>(seed >> 11) / 9007199254740992.0 - 0.5;
  }
  return v;
}

// ---- keyframe projection ----------------------------------------------------------------

TEST_F(RefineTest, LeastSquaresProjectionOfAVectorInTheSpanIsExact) {
  const std::vector<std::vector<double>> frames = {pseudo_random(22, 1), pseudo_random(22, 2),
                                                   pseudo_random(22, 3)};
  std::vector<double> change(22);
  for (std::size_t j = 0; j < 22; ++j) {
    change[j] = 0.3 * frames[0][j] - 0.7 * frames[1][j] + 0.1 * frames[2][j];
  }
  const std::vector<double> before = change;
  const Eigen::VectorXd rho = project_onto_keyframes(change, frames, 0.0);
  ASSERT_EQ(rho.size(), 3);
  EXPECT_NEAR(rho(0), 0.3, 1e-12);
  EXPECT_NEAR(rho(1), -0.7, 1e-12);
  EXPECT_NEAR(rho(2), 0.1, 1e-12);
  for (std::size_t j = 0; j < 22; ++j) EXPECT_NEAR(change[j], before[j], 1e-12);
}

TEST_F(RefineTest, LeastSquaresProjectionLeavesAResidualOrthogonalToTheKeyframes) {
  const std::vector<std::vector<double>> frames = {pseudo_random(22, 4), pseudo_random(22, 5)};
  const std::vector<double> y = pseudo_random(22, 6);
  std::vector<double> change = y;
  project_onto_keyframes(change, frames, 0.0);
  for (const auto& f : frames) {
    double dot = 0.0;
    for (std::size_t j = 0; j < 22; ++j) dot += (y[j] - change[j]) * f[j];
    EXPECT_NEAR(dot, 0.0, 1e-12);
  }
}

TEST_F(RefineTest, LargeGammaProjectsToZero) {
  const std::vector<std::vector<double>> frames = {pseudo_random(22, 7), pseudo_random(22, 8)};
  std::vector<double> change = pseudo_random(22, 9);
  const Eigen::VectorXd rho = project_onto_keyframes(change, frames, 1e3);
  EXPECT_EQ(rho.norm(), 0.0);
  for (double v : change) EXPECT_EQ(v, 0.0);
}

TEST_F(RefineTest, LassoSolutionSatisfiesItsOptimalityConditions) {
  // 2 G^T (y - G rho) = gamma sign(rho_j) where rho_j != 0, |.| <= gamma where rho_j == 0.
  const std::vector<std::vector<double>> frames = {pseudo_random(22, 10), pseudo_random(22, 11),
                                                   pseudo_random(22, 12), pseudo_random(22, 13)};
  const std::vector<double> y = pseudo_random(22, 14);
  std::vector<double> change = y;
  const double gamma = 0.35;
  const Eigen::VectorXd rho = project_onto_keyframes(change, frames, gamma);
  int zeros = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    double g = 0.0;
    for (std::size_t j = 0; j < 22; ++j) g += 2.0 * frames[k][j] * (y[j] - change[j]);
    const auto r = rho(static_cast<Eigen::Index>(k));
    if (r != 0.0) {
      EXPECT_NEAR(g, gamma * (r > 0.0 ? 1.0 : -1.0), 1e-9) << "keyframe " << k;
    } else {
      EXPECT_LE(std::abs(g), gamma + 1e-9) << "keyframe " << k;
      ++zeros;
    }
  }
  EXPECT_LT(zeros, 4);  // some, not all, shrunk away at this gamma
}

// The teachers' long sessions: hundreds of keyframes over 22 joints, many repeated or scaled
// copies of each other, only some joints moving (a rank-deficient, badly conditioned G) — where
// coordinate descent stopped far from the optimum. The optimality conditions must still hold.
TEST_F(RefineTest, LassoOverManyDependentKeyframesIsOptimal) {
  std::vector<std::vector<double>> frames;
  for (std::uint64_t f = 0; f < 60; ++f) {
    std::vector<double> v = pseudo_random(22, 100 + f);
    for (std::size_t j = 15; j < 22; ++j) v[j] = 0.0;  // joints no keyframe moves
    frames.push_back(v);
  }
  for (std::size_t f = 0; f < 180; ++f) {
    std::vector<double> v = frames[f % 60];
    for (double& x : v) x *= 0.8 + 0.1 * static_cast<double>(f % 3);  // 0.8, 0.9, 1.0 (a duplicate)
    frames.push_back(v);
  }
  for (const double gamma : {0.001, 0.05, 0.35}) {
    const std::vector<double> y = pseudo_random(22, 999);
    std::vector<double> change = y;
    const Eigen::VectorXd rho = project_onto_keyframes(change, frames, gamma);
    int nonzero = 0;
    for (std::size_t k = 0; k < frames.size(); ++k) {
      double g = 0.0;
      for (std::size_t j = 0; j < 22; ++j) g += 2.0 * frames[k][j] * (y[j] - change[j]);
      const auto r = rho(static_cast<Eigen::Index>(k));
      if (r != 0.0) {
        EXPECT_NEAR(g, gamma * (r > 0.0 ? 1.0 : -1.0), 1e-9)
            << "gamma " << gamma << " keyframe " << k;
        ++nonzero;
      } else {
        EXPECT_LE(std::abs(g), gamma + 1e-9) << "gamma " << gamma << " keyframe " << k;
      }
    }
    EXPECT_LE(nonzero, 15) << "at most as many keyframes as the dimension they span";
    EXPECT_GT(nonzero, 0);
    for (std::size_t j = 15; j < 22; ++j) EXPECT_EQ(change[j], 0.0);  // outside the span
  }
}

// Nearly parallel keyframes (pairs differing in one joint by 1e-2 ... 1e-8 rad, or not at all)
// make degenerate vertices of the dual, where an active-set method can cycle (a first version
// returned changes 4e4 times the input): the result must be the optimum — and so never worse
// than no projection, the projected change never longer than the change (0 is feasible).
TEST_F(RefineTest, LassoOverNearlyParallelKeyframesStaysOptimal) {
  int optimal = 0, cases = 0;
  std::uint64_t seed = 5000;
  for (const double offset : {1e-2, 1e-4, 1e-6, 1e-8, 0.0}) {
    for (const double gamma : {0.001, 0.05, 1.0}) {
      for (int trial = 0; trial < 10; ++trial) {
        std::vector<std::vector<double>> frames;
        for (int f = 0; f < 20; ++f) {
          std::vector<double> v = pseudo_random(22, ++seed);
          frames.push_back(v);
          v[static_cast<std::size_t>(seed % 22)] += offset;
          frames.push_back(v);
        }
        const std::vector<double> y = pseudo_random(22, ++seed);
        std::vector<double> change = y;
        const Eigen::VectorXd rho = project_onto_keyframes(change, frames, gamma);
        double y2 = 0.0, c2 = 0.0, r2 = 0.0;
        for (std::size_t j = 0; j < 22; ++j) {
          y2 += y[j] * y[j];
          c2 += change[j] * change[j];
          r2 += (y[j] - change[j]) * (y[j] - change[j]);
        }
        EXPECT_LE(c2, y2 * (1.0 + 1e-9)) << "offset " << offset << " gamma " << gamma;
        EXPECT_LE(r2 + gamma * rho.lpNorm<1>(), y2 * (1.0 + 1e-9)) << "worse than no projection";
        // The optimality conditions, as in LassoSolutionSatisfiesItsOptimalityConditions.
        bool kkt = true;
        for (std::size_t k = 0; k < frames.size(); ++k) {
          double g = 0.0;
          for (std::size_t j = 0; j < 22; ++j) g += 2.0 * frames[k][j] * (y[j] - change[j]);
          const auto r = rho(static_cast<Eigen::Index>(k));
          kkt = kkt && (r != 0.0 ? std::abs(g - gamma * (r > 0.0 ? 1.0 : -1.0)) <= 1e-6
                                 : std::abs(g) <= gamma + 1e-6);
        }
        optimal += kkt ? 1 : 0;
        ++cases;
      }
    }
  }
  EXPECT_EQ(optimal, cases) << "cases not at the optimum";
}

TEST_F(RefineTest, OrthonormalKeyframesGiveTheSoftThreshold) {
  std::vector<std::vector<double>> frames(2, std::vector<double>(22, 0.0));
  frames[0][0] = 1.0;
  frames[1][1] = 1.0;
  std::vector<double> change(22, 0.0);
  change[0] = 2.0;
  change[1] = -0.5;
  change[2] = 9.0;  // outside the span: dropped
  const Eigen::VectorXd rho = project_onto_keyframes(change, frames, 3.5);
  EXPECT_NEAR(rho(0), 2.0 - 1.75, 1e-14);
  EXPECT_EQ(rho(1), 0.0);
  EXPECT_NEAR(change[0], 0.25, 1e-14);
  EXPECT_EQ(change[1], 0.0);
  EXPECT_EQ(change[2], 0.0);
}

TEST_F(RefineTest, NoKeyframesLeaveTheChangeAlone) {
  std::vector<double> change = pseudo_random(22, 15);
  const std::vector<double> before = change;
  EXPECT_EQ(project_onto_keyframes(change, {}, 3.5).size(), 0);
  EXPECT_EQ(change, before);
}

// ---- mirror symmetry --------------------------------------------------------------------

TEST_F(RefineTest, MirrorPairsOfTheShippedModelComeFromItsGeometry) {
  const std::vector<MirrorPair> pairs = mirror_pairs(robot());
  struct Expected {
    const char* a;
    const char* b;
    double sign;
  };
  // Axes are not mirrored in the URDF: yaw (z) and roll (x) flip sign, pitch (y) keeps it.
  const std::vector<Expected> expected = {
      {"m00.neckY", "m00.neckY", -1.0},   {"m01.neckP", "m01.neckP", 1.0},
      {"m02.waistY", "m02.waistY", -1.0}, {"m03.waistP", "m03.waistP", 1.0},
      {"m04.lHipY", "m10.rHipY", -1.0},   {"m05.lHipR", "m11.rHipR", -1.0},
      {"m06.lHipP", "m12.rHipP", 1.0},    {"m07.lKnee", "m13.rKnee", 1.0},
      {"m08.lAnkP", "m14.rAnkP", 1.0},    {"m09.lAnkR", "m15.rAnkR", -1.0},
      {"m16.lShP", "m19.rShP", 1.0},      {"m17.lShR", "m20.rShR", -1.0},
      {"m18.lElbow", "m21.rElbow", 1.0},
  };
  ASSERT_EQ(pairs.size(), expected.size());
  for (const Expected& e : expected) {
    const auto a = static_cast<int>(motor(e.a));
    const auto b = static_cast<int>(motor(e.b));
    const auto it = std::ranges::find_if(pairs, [&](const MirrorPair& p) {
      return (p.a == a && p.b == b) || (p.a == b && p.b == a);
    });
    ASSERT_NE(it, pairs.end()) << e.a << " <-> " << e.b;
    EXPECT_EQ(it->sign, e.sign) << e.a << " <-> " << e.b;
  }
  // Every motor in exactly one pair.
  std::vector<int> seen(robot().motor_count(), 0);
  for (const MirrorPair& p : pairs) {
    ++seen[static_cast<std::size_t>(p.a)];
    if (p.b != p.a) ++seen[static_cast<std::size_t>(p.b)];
  }
  for (int count : seen) EXPECT_EQ(count, 1);
}

TEST_F(RefineTest, SymmetrizeYieldsASymmetricPosture) {
  const std::vector<MirrorPair> pairs = mirror_pairs(robot());
  const std::vector<double> start = pseudo_random(robot().motor_count(), 16);
  std::vector<double> change = pseudo_random(robot().motor_count(), 17);
  symmetrize(start, change, pairs);
  for (const MirrorPair& p : pairs) {
    const auto a = static_cast<std::size_t>(p.a);
    const auto b = static_cast<std::size_t>(p.b);
    EXPECT_NEAR(start[b] + change[b], p.sign * (start[a] + change[a]), 1e-15);
  }
  EXPECT_NEAR(start[motor("m00.neckY")] + change[motor("m00.neckY")], 0.0, 1e-15);
  // Already symmetric: unchanged.
  const std::vector<double> again = change;
  symmetrize(start, change, pairs);
  for (std::size_t j = 0; j < change.size(); ++j) EXPECT_NEAR(change[j], again[j], 1e-15);
}

TEST_F(RefineTest, SymmetrizeAveragesALeftOnlyBend) {
  const std::vector<MirrorPair> pairs = mirror_pairs(robot());
  const std::vector<double> start = posture();
  std::vector<double> change = posture({{"m07.lKnee", 0.6}, {"m04.lHipY", 0.2}});
  symmetrize(start, change, pairs);
  EXPECT_DOUBLE_EQ(change[motor("m07.lKnee")], 0.3);
  EXPECT_DOUBLE_EQ(change[motor("m13.rKnee")], 0.3);
  EXPECT_DOUBLE_EQ(change[motor("m04.lHipY")], 0.1);
  EXPECT_DOUBLE_EQ(change[motor("m10.rHipY")], -0.1);  // toes turned out on both sides
}

// ---- limits ----------------------------------------------------------------------------

TEST_F(RefineTest, ClampChangeRespectsTheMaximumChangeAndTheJointLimits) {
  const std::vector<double> start = posture({{"m07.lKnee", 2.2}});
  std::vector<double> change = posture({{"m07.lKnee", 0.5},   // limit 2.4
                                        {"m00.neckY", -0.9},  // max change 0.3
                                        {"m13.rKnee", -0.2},  // limit 0
                                        {"m01.neckP", 0.1}});
  clamp_change(robot(), start, change, 0.3);
  EXPECT_NEAR(change[motor("m07.lKnee")], 0.2, 1e-15);
  EXPECT_EQ(change[motor("m00.neckY")], -0.3);
  EXPECT_EQ(change[motor("m13.rKnee")], 0.0);
  EXPECT_EQ(change[motor("m01.neckP")], 0.1);
  // No speed limit: only the joint limits.
  std::vector<double> big = posture({{"m00.neckY", -0.9}, {"m01.neckP", 5.0}});
  clamp_change(robot(), posture(), big, 0.0);
  EXPECT_EQ(big[motor("m00.neckY")], -0.9);
  EXPECT_EQ(big[motor("m01.neckP")], robot().motor_joint(motor("m01.neckP")).upper);
}

// ---- balance ---------------------------------------------------------------------------

// The soles' corners (the lowest box corners) of a posture, root at identity.
std::vector<Eigen::Vector3d> lowest_corners(const robot::Description& robot,
                                            const std::vector<double>& q) {
  const auto poses = robot.forward_kinematics(q);
  std::vector<Eigen::Vector3d> corners;
  for (std::size_t l = 0; l < robot.links().size(); ++l) {
    for (const robot::Box& box : robot.links()[l].collision) {
      for (int i = 0; i < 8; ++i) {
        const Eigen::Vector3d local((i & 1 ? 0.5 : -0.5) * box.size.x(),
                                    (i & 2 ? 0.5 : -0.5) * box.size.y(),
                                    (i & 4 ? 0.5 : -0.5) * box.size.z());
        corners.push_back(poses[l] * box.origin * local);
      }
    }
  }
  double lowest = 1e9;
  for (const auto& c : corners) lowest = std::min(lowest, c.z());
  std::erase_if(corners, [&](const Eigen::Vector3d& c) { return c.z() > lowest + 0.003; });
  return corners;
}

TEST_F(RefineTest, CentreOfMassAtTheZeroPostureIsAboveTheFeet) {
  const Eigen::Vector3d com = centre_of_mass(robot(), posture());
  const auto soles = lowest_corners(robot(), posture());
  ASSERT_EQ(soles.size(), 8u);  // four bottom corners of each foot
  double min_x = 1e9, max_x = -1e9, min_y = 1e9, max_y = -1e9;
  for (const auto& c : soles) {
    min_x = std::min(min_x, c.x());
    max_x = std::max(max_x, c.x());
    min_y = std::min(min_y, c.y());
    max_y = std::max(max_y, c.y());
    EXPECT_NEAR(c.z(), -robot().standing_height(), 1e-9);
  }
  EXPECT_GT(com.x(), min_x + 0.02);
  EXPECT_LT(com.x(), max_x - 0.02);
  EXPECT_NEAR(com.y(), 0.0, 1e-9);  // the model is left/right symmetric
  EXPECT_GT(com.y(), min_y);
  EXPECT_LT(com.y(), max_y);
  EXPECT_GT(com.z(), -robot().standing_height() + 0.1);
  // The root pose carries it along.
  Eigen::Isometry3d root = Eigen::Isometry3d::Identity();
  root.translation() = Eigen::Vector3d(0.1, -0.2, robot().standing_height());
  EXPECT_TRUE(centre_of_mass(robot(), posture(), root).isApprox(com + root.translation(), 1e-12));
  // Lifting the arms forward moves it forward.
  EXPECT_GT(centre_of_mass(robot(), posture({{"m16.lShP", -1.5}, {"m19.rShP", -1.5}})).x(),
            com.x() + 0.005);
}

TEST_F(RefineTest, KeepBalanceLeavesABalancedPostureAlone) {
  const std::vector<double> start = posture();
  std::vector<double> change = posture({{"m16.lShP", -0.5}, {"m00.neckY", 0.3}});
  const std::vector<double> before = change;
  EXPECT_TRUE(keep_balance(robot(), start, change));
  EXPECT_EQ(change, before);
}

// Leaning: both hip pitches far forward swing the feet ahead of the body (the root stays put),
// so the centre of mass falls behind the heels. Balancing must bring it back over the feet
// without touching anything but the legs and without leaving the joint limits.
TEST_F(RefineTest, KeepBalanceBringsALeaningPostureBackOverTheFeet) {
  const std::vector<double> start = posture();
  std::vector<double> change =
      posture({{"m06.lHipP", -0.9}, {"m12.rHipP", -0.9}, {"m16.lShP", -0.4}, {"m19.rShP", -0.4}});
  const std::vector<double> requested = change;
  ASSERT_TRUE(keep_balance(robot(), start, change, 0.005));
  std::vector<double> q(change.size());
  for (std::size_t j = 0; j < q.size(); ++j) q[j] = start[j] + change[j];
  for (std::size_t j = 0; j < q.size(); ++j) {
    const robot::Joint& joint = robot().motor_joint(j);
    EXPECT_GE(q[j], joint.lower) << joint.name;
    EXPECT_LE(q[j], joint.upper) << joint.name;
  }
  // Arms, neck and waist untouched.
  for (const char* name : {"m00.neckY", "m01.neckP", "m02.waistY", "m03.waistP", "m16.lShP",
                           "m17.lShR", "m18.lElbow", "m19.rShP", "m20.rShR", "m21.rElbow"}) {
    EXPECT_EQ(change[motor(name)], requested[motor(name)]) << name;
  }
  // The COM projection is inside the feet's bounding box, 5 mm in.
  const Eigen::Vector3d com = centre_of_mass(robot(), q);
  const auto soles = lowest_corners(robot(), q);
  ASSERT_GE(soles.size(), 3u);
  double min_x = 1e9, max_x = -1e9;
  for (const auto& c : soles) {
    min_x = std::min(min_x, c.x());
    max_x = std::max(max_x, c.x());
  }
  EXPECT_GT(com.x(), min_x + 0.005 - 1e-9);
  EXPECT_LT(com.x(), max_x - 0.005 + 1e-9);
}

TEST_F(RefineTest, KeepBalanceMovesTheStanceFootUnderTheBodyOnOneLeg) {
  // Left knee lifted forward: the right foot alone carries the robot, its sole 1 cm or more to
  // the side of the COM. Only the right leg's joints may move, and its sole stays flat.
  const std::vector<double> start = posture();
  std::vector<double> change = posture({{"m06.lHipP", -1.2}, {"m07.lKnee", 1.2}});
  const std::vector<double> requested = change;
  ASSERT_TRUE(keep_balance(robot(), start, change, 0.005));
  for (std::size_t j = 0; j < change.size(); ++j) {
    const std::string& name = robot().motor_joint(j).name;
    if (name.find(".r") == std::string::npos || j < motor("m10.rHipY") || j > motor("m15.rAnkR")) {
      EXPECT_EQ(change[j], requested[j]) << name;
    }
  }
  std::vector<double> q(change.size());
  for (std::size_t j = 0; j < q.size(); ++j) q[j] = start[j] + change[j];
  const auto soles = lowest_corners(robot(), q);
  ASSERT_EQ(soles.size(), 4u);  // the whole right sole, flat
  double min_y = 1e9, max_y = -1e9;
  for (const auto& c : soles) {
    min_y = std::min(min_y, c.y());
    max_y = std::max(max_y, c.y());
  }
  const Eigen::Vector3d com = centre_of_mass(robot(), q);
  EXPECT_GT(com.y(), min_y + 0.005 - 1e-9);
  EXPECT_LT(com.y(), max_y - 0.005 + 1e-9);
}

TEST_F(RefineTest, KeepBalanceReportsWhatItCannotFix) {
  // A margin wider than the feet themselves: no point of the support is that deep inside, so it
  // must say so (and still stay within the joint limits).
  const std::vector<double> start = posture();
  std::vector<double> change = posture({{"m06.lHipP", -0.5}, {"m12.rHipP", -0.5}});
  EXPECT_FALSE(keep_balance(robot(), start, change, 0.2));
  for (std::size_t j = 0; j < change.size(); ++j) {
    const robot::Joint& joint = robot().motor_joint(j);
    EXPECT_GE(start[j] + change[j], joint.lower) << joint.name;
    EXPECT_LE(start[j] + change[j], joint.upper) << joint.name;
  }
}

}  // namespace
}  // namespace tbt::interp
