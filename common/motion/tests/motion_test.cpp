// Edits, undo/redo and interpolation of tbt::motion::Motion.
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "tbt/motion/motion.hpp"

namespace tbt::motion {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr Interpolation kLin = Interpolation::kLinear;
constexpr Interpolation kSmooth = Interpolation::kSmooth;

Motion three_joints() {
  return Motion("wave", {"l_arm", "head", "r_arm"});
}

std::vector<double> at(const Motion& m, double t, Interpolation i) {
  auto p = m.posture_at(t, i);
  EXPECT_TRUE(p.has_value()) << (p ? "" : p.error().message);
  return p ? *p : std::vector<double>{};
}

TEST(Motion, InsertKeepsSortedAndReturnsIndex) {
  Motion m = three_joints();
  auto r = m.insert_keyframe({2.0, {1, 2, 3}, {}});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(*r, 0u);
  EXPECT_EQ(*m.insert_keyframe({0.5, {4, 5, 6}, {}}), 0u);
  EXPECT_EQ(*m.insert_keyframe({1.0, {7, 8, 9}, {}}), 1u);
  ASSERT_EQ(m.keyframes().size(), 3u);
  EXPECT_EQ(m.keyframes()[0].time, 0.5);
  EXPECT_EQ(m.keyframes()[1].time, 1.0);
  EXPECT_EQ(m.keyframes()[2].time, 2.0);
  EXPECT_EQ(m.duration(), 2.0);
  EXPECT_EQ(m.find_keyframe(1.0), 1u);
  EXPECT_FALSE(m.find_keyframe(1.5).has_value());
}

TEST(Motion, ConstructorRejectsDuplicateJointNames) {
  EXPECT_THROW(Motion("x", {"a", "a"}), std::invalid_argument);
  EXPECT_THROW(Motion("x", {""}), std::invalid_argument);
  EXPECT_NO_THROW(Motion("x", {}));
}

TEST(Motion, BadEditsChangeNothing) {
  Motion m = three_joints();
  ASSERT_TRUE(m.insert_keyframe({1.0, {1, 2, 3}, {}}));
  ASSERT_TRUE(m.insert_keyframe({2.0, {1, 2, 3}, {true, false, true}}));
  const auto before = m.keyframes();
  EXPECT_FALSE(m.insert_keyframe({3.0, {1, 2}, {}}));                        // short position
  EXPECT_FALSE(m.insert_keyframe({3.0, {1, 2, 3}, {true}}));                 // short mask
  EXPECT_FALSE(m.insert_keyframe({3.0, {1, kNaN, 3}, {}}));                  // NaN value
  EXPECT_FALSE(m.insert_keyframe({kNaN, {1, 2, 3}, {}}));                    // NaN time
  EXPECT_FALSE(m.insert_keyframe({-0.1, {1, 2, 3}, {}}));                    // negative time
  EXPECT_FALSE(m.insert_keyframe({1.0, {1, 2, 3}, {}}));                     // duplicate time
  EXPECT_FALSE(m.insert_keyframe({1.0 + 1e-9, {1, 2, 3}, {}}));              // too close
  EXPECT_FALSE(m.insert_keyframe({3.0, {1, 2, 3}, {false, false, false}}));  // sets nothing
  EXPECT_FALSE(m.move_keyframe(0, 2.0));  // onto another keyframe
  EXPECT_FALSE(m.move_keyframe(0, -1.0));
  EXPECT_FALSE(m.move_keyframe(0, kNaN));
  EXPECT_FALSE(m.move_keyframe(5, 3.0));  // no such keyframe
  EXPECT_FALSE(m.delete_keyframe(2));
  const JointValue bad_joint[] = {{0, 1.0}, {3, 1.0}};
  const JointValue bad_value[] = {{0, 1.0}, {1, kNaN}};
  EXPECT_FALSE(m.set_joints(0, bad_joint));
  EXPECT_FALSE(m.set_joints(0, bad_value));
  EXPECT_FALSE(m.set_joints(0, {}));
  const JointValue ok[] = {{0, 1.0}};
  EXPECT_FALSE(m.set_joints(9, ok));
  const MirrorPair out_of_range[] = {{0, 3, -1.0}};
  const MirrorPair twice[] = {{0, 2, 1.0}, {2, 1, 1.0}};
  const MirrorPair nan_sign[] = {{0, 2, kNaN}};
  EXPECT_FALSE(m.mirror_keyframe(0, out_of_range));
  EXPECT_FALSE(m.mirror_keyframe(0, twice));
  EXPECT_FALSE(m.mirror_keyframe(0, nan_sign));
  EXPECT_EQ(m.keyframes(), before);
  // The two good inserts are the whole history: failed edits recorded nothing.
  EXPECT_TRUE(m.undo());
  EXPECT_TRUE(m.undo());
  EXPECT_FALSE(m.undo());
}

TEST(Motion, MoveReSortsAndKeepsPosture) {
  Motion m = three_joints();
  ASSERT_TRUE(m.insert_keyframe({0.0, {0, 0, 0}, {}}));
  ASSERT_TRUE(m.insert_keyframe({1.0, {1, 1, 1}, {}}));
  ASSERT_TRUE(m.insert_keyframe({2.0, {2, 2, 2}, {}}));
  auto moved = m.move_keyframe(0, 3.0);
  ASSERT_TRUE(moved);
  EXPECT_EQ(*moved, 2u);
  EXPECT_EQ(m.keyframes()[2].time, 3.0);
  EXPECT_EQ(m.keyframes()[2].position, (std::vector<double>{0, 0, 0}));
  EXPECT_EQ(m.duration(), 3.0);
  // Moving a keyframe to (nearly) its own time is allowed.
  EXPECT_TRUE(m.move_keyframe(2, 3.0));
}

TEST(Motion, SetJointsPartialAndMaskGrows) {
  Motion m = three_joints();
  ASSERT_TRUE(m.insert_keyframe({1.0, {1, 2, 3}, {true, false, false}}));
  const JointValue values[] = {{2, 9.0}};
  ASSERT_TRUE(m.set_joints(0, values));
  EXPECT_EQ(m.keyframes()[0].position, (std::vector<double>{1, 2, 9}));
  EXPECT_EQ(m.keyframes()[0].mask, (std::vector<bool>{true, false, true}));
}

TEST(Motion, MirrorSwapsPairsAndSignsCentre) {
  Motion m = three_joints();
  ASSERT_TRUE(m.insert_keyframe({1.0, {10, 4, -3}, {true, true, false}}));
  const MirrorPair pairs[] = {{0, 2, -1.0}, {1, 1, -1.0}};
  ASSERT_TRUE(m.mirror_keyframe(0, pairs));
  EXPECT_EQ(m.keyframes()[0].position, (std::vector<double>{3, -4, -10}));
  EXPECT_EQ(m.keyframes()[0].mask, (std::vector<bool>{false, true, true}));
  // Mirroring twice with sign -1 gives back the original.
  ASSERT_TRUE(m.mirror_keyframe(0, pairs));
  EXPECT_EQ(m.keyframes()[0].position, (std::vector<double>{10, 4, -3}));
  EXPECT_EQ(m.keyframes()[0].mask, (std::vector<bool>{true, true, false}));
}

TEST(Motion, EveryEditUndoesAndRedoesExactly) {
  Motion m = three_joints();
  std::vector<std::vector<Keyframe>> states{m.keyframes()};
  std::vector<std::string> names{m.name()};
  std::vector<Interpolation> interps{m.interpolation()};
  auto record = [&] {
    states.push_back(m.keyframes());
    names.push_back(m.name());
    interps.push_back(m.interpolation());
  };
  ASSERT_TRUE(m.insert_keyframe({0.0, {0.1, 0.2, 0.3}, {}}));
  record();
  ASSERT_TRUE(m.insert_keyframe({1.5, {1, 2, 3}, {false, true, true}}));
  record();
  ASSERT_TRUE(m.move_keyframe(1, 2.5));
  record();
  const JointValue values[] = {{0, -7.25}, {1, 0.125}};
  ASSERT_TRUE(m.set_joints(1, values));
  record();
  const MirrorPair pairs[] = {{0, 2, -1.0}};
  ASSERT_TRUE(m.mirror_keyframe(0, pairs));
  record();
  ASSERT_TRUE(m.set_name("wave2"));
  record();
  m.set_interpolation(kSmooth);
  record();
  ASSERT_TRUE(m.delete_keyframe(0));
  record();

  for (std::size_t i = states.size() - 1; i > 0; --i) {
    ASSERT_TRUE(m.undo());
    EXPECT_EQ(m.keyframes(), states[i - 1]) << "after undoing edit " << i;
    EXPECT_EQ(m.name(), names[i - 1]);
    EXPECT_EQ(m.interpolation(), interps[i - 1]);
  }
  EXPECT_FALSE(m.undo());
  for (std::size_t i = 1; i < states.size(); ++i) {
    ASSERT_TRUE(m.redo());
    EXPECT_EQ(m.keyframes(), states[i]) << "after redoing edit " << i;
    EXPECT_EQ(m.name(), names[i]);
    EXPECT_EQ(m.interpolation(), interps[i]);
  }
  EXPECT_FALSE(m.redo());
}

TEST(Motion, NewEditClearsRedo) {
  Motion m = three_joints();
  ASSERT_TRUE(m.insert_keyframe({0.0, {0, 0, 0}, {}}));
  ASSERT_TRUE(m.insert_keyframe({1.0, {1, 1, 1}, {}}));
  ASSERT_TRUE(m.undo());
  EXPECT_TRUE(m.can_redo());
  ASSERT_TRUE(m.insert_keyframe({2.0, {2, 2, 2}, {}}));
  EXPECT_FALSE(m.can_redo());
  EXPECT_FALSE(m.redo());
  ASSERT_EQ(m.keyframes().size(), 2u);
  EXPECT_EQ(m.keyframes()[1].time, 2.0);
}

TEST(Motion, HistoryIsBounded) {
  Motion m("m", {"j"});
  for (std::size_t i = 0; i < kMaxHistory + 5; ++i) {
    ASSERT_TRUE(m.insert_keyframe({static_cast<double>(i), {0.0}, {}}));
  }
  std::size_t undone = 0;
  while (m.undo()) ++undone;
  EXPECT_EQ(undone, kMaxHistory);
  EXPECT_EQ(m.keyframes().size(), 5u);  // the 5 oldest edits can no longer be undone
}

TEST(Interpolation, LinearMidpointAndHoldAtEnds) {
  Motion m("m", {"a", "b"});
  ASSERT_TRUE(m.insert_keyframe({1.0, {0.0, 10.0}, {}}));
  ASSERT_TRUE(m.insert_keyframe({3.0, {4.0, -10.0}, {}}));
  EXPECT_EQ(at(m, 2.0, kLin), (std::vector<double>{2.0, 0.0}));
  EXPECT_EQ(at(m, 1.5, kLin), (std::vector<double>{1.0, 5.0}));
  EXPECT_EQ(at(m, 0.0, kLin), (std::vector<double>{0.0, 10.0}));   // hold before first
  EXPECT_EQ(at(m, 9.0, kLin), (std::vector<double>{4.0, -10.0}));  // hold after last
  EXPECT_EQ(at(m, 3.0, kLin), (std::vector<double>{4.0, -10.0}));
}

TEST(Interpolation, PartialKeyframesSkipUnsetJoints) {
  Motion m("m", {"a", "b"});
  ASSERT_TRUE(m.insert_keyframe({0.0, {0.0, 0.0}, {}}));
  ASSERT_TRUE(m.insert_keyframe({1.0, {100.0, 8.0}, {false, true}}));  // sets only b
  ASSERT_TRUE(m.insert_keyframe({2.0, {2.0, 0.0}, {}}));
  // a interpolates 0 -> 2 over [0, 2], ignoring the 100 stored in the partial keyframe.
  EXPECT_EQ(at(m, 1.0, kLin), (std::vector<double>{1.0, 8.0}));
  EXPECT_EQ(at(m, 0.5, kLin), (std::vector<double>{0.5, 4.0}));
  // A joint set only by a later partial keyframe holds that value before it.
  Motion p("p", {"a", "b", "c"});
  ASSERT_TRUE(p.insert_keyframe({0.0, {1.0, 0.0, 0.0}, {true, false, false}}));
  ASSERT_TRUE(p.insert_keyframe({2.0, {0.0, 6.0, 0.0}, {false, true, false}}));
  EXPECT_EQ(at(p, 1.0, kLin), (std::vector<double>{1.0, 6.0, 0.0}));  // c: set by none -> 0
}

TEST(Interpolation, ErrorsOnEmptyMotionOrNaN) {
  Motion m("m", {"a"});
  EXPECT_FALSE(m.posture_at(0.0, kLin));
  ASSERT_TRUE(m.insert_keyframe({0.0, {1.0}, {}}));
  EXPECT_FALSE(m.posture_at(kNaN, kLin));
  EXPECT_EQ(at(m, 5.0, kSmooth), (std::vector<double>{1.0}));  // single keyframe: hold
}

TEST(Interpolation, SmoothPassesThroughKeyframesAndIsContinuous) {
  Motion m("m", {"a", "b"});
  const std::vector<Keyframe> keys = {{0.0, {0.0, 1.0}, {}},
                                      {0.7, {2.0, -1.0}, {}},
                                      {1.0, {3.0, 0.5}, {true, false}},
                                      {2.5, {-1.0, 4.0}, {}},
                                      {3.0, {-1.5, 4.0}, {}}};
  for (const auto& k : keys) ASSERT_TRUE(m.insert_keyframe(k));
  for (const auto& k : keys) {
    const auto p = at(m, k.time, kSmooth);
    for (std::size_t j = 0; j < 2; ++j) {
      if (k.sets(j)) {
        EXPECT_DOUBLE_EQ(p[j], k.position[j]) << "t=" << k.time << " j=" << j;
      }
    }
  }
  // Continuity of value and slope: fine sampling, no jumps in value, slopes change gradually.
  const double dt = 1e-4;
  double max_step = 0.0;
  double max_slope_jump = 0.0;
  std::vector<double> prev = at(m, -0.5, kSmooth);
  std::vector<double> prev_slope(2, 0.0);
  for (double t = -0.5 + dt; t < 3.5; t += dt) {
    const auto p = at(m, t, kSmooth);
    for (std::size_t j = 0; j < 2; ++j) {
      const double slope = (p[j] - prev[j]) / dt;
      max_step = std::max(max_step, std::abs(p[j] - prev[j]));
      max_slope_jump = std::max(max_slope_jump, std::abs(slope - prev_slope[j]));
      prev_slope[j] = slope;
    }
    prev = p;
  }
  EXPECT_LT(max_step, 2e-3);        // slopes here stay below ~15 units/s
  EXPECT_LT(max_slope_jump, 0.05);  // a C0-only curve would jump by O(1) at a keyframe
  // Linear, by contrast, has slope jumps at keyframes (checks the test can see a kink).
  const double slope_before = (at(m, 2.5, kLin)[0] - at(m, 2.5 - dt, kLin)[0]) / dt;  // -8/3
  const double slope_after = (at(m, 2.5 + dt, kLin)[0] - at(m, 2.5, kLin)[0]) / dt;   // -1
  EXPECT_GT(std::abs(slope_after - slope_before), 0.5);
}

TEST(Interpolation, SmoothDoesNotOvershoot) {
  Motion m("m", {"a"});
  ASSERT_TRUE(m.insert_keyframe({0.0, {0.0}, {}}));
  ASSERT_TRUE(m.insert_keyframe({1.0, {1.0}, {}}));
  ASSERT_TRUE(m.insert_keyframe({1.1, {1.0}, {}}));
  ASSERT_TRUE(m.insert_keyframe({3.0, {0.0}, {}}));
  for (double t = 0.0; t <= 3.0; t += 0.01) {
    const double v = at(m, t, kSmooth)[0];
    EXPECT_GE(v, -1e-12);
    EXPECT_LE(v, 1.0 + 1e-12);
  }
  // Two-keyframe smooth segment with zero end slopes: the classic smoothstep at the midpoint.
  Motion two("two", {"a"});
  ASSERT_TRUE(two.insert_keyframe({0.0, {0.0}, {}}));
  ASSERT_TRUE(two.insert_keyframe({2.0, {4.0}, {}}));
  EXPECT_DOUBLE_EQ(at(two, 1.0, kSmooth)[0], 2.0);
  EXPECT_DOUBLE_EQ(at(two, 0.5, kSmooth)[0], 4.0 * (3 * 0.0625 - 2 * 0.015625));
}

// A paste: several keyframes written as one edit, one undo step whatever their number.
TEST(WriteKeyframes, ABatchIsOneEditUndoneAndRedoneWhole) {
  Motion m = three_joints();
  ASSERT_TRUE(m.insert_keyframe({0.0, {0, 0, 0}, {}}));
  ASSERT_TRUE(m.insert_keyframe({1.0, {1, 1, 1}, {}}));
  const auto before = m.keyframes();
  const Keyframe batch[] = {{2.5, {5, 5, 5}, {}}, {0.5, {2, 2, 2}, {}}, {2.0, {4, 4, 4}, {}}};
  auto r = m.write_keyframes(batch);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(*r, (std::vector<std::size_t>{4, 1, 3}));  // each one's index afterwards, in order
  ASSERT_EQ(m.keyframes().size(), 5u);
  EXPECT_EQ(m.keyframes()[1], batch[1]);
  EXPECT_EQ(m.keyframes()[3], batch[2]);
  EXPECT_EQ(m.keyframes()[4], batch[0]);
  const auto after = m.keyframes();
  ASSERT_TRUE(m.undo());
  EXPECT_EQ(m.keyframes(), before) << "one undo takes the whole batch back";
  EXPECT_TRUE(m.can_undo()) << "and no more than the batch";
  ASSERT_TRUE(m.redo());
  EXPECT_EQ(m.keyframes(), after) << "one redo puts it all back";
  EXPECT_FALSE(m.can_redo());
  ASSERT_TRUE(m.undo());
  ASSERT_TRUE(m.undo());
  ASSERT_TRUE(m.undo());
  EXPECT_TRUE(m.keyframes().empty()) << "the two inserts were an undo step each";
}

// A selection deleted or moved together is one edit: one undo takes it all back.
TEST(SelectionEdits, DeletingOrMovingSeveralKeyframesIsOneUndoStep) {
  Motion m = three_joints();
  for (double t : {0.0, 1.0, 2.0, 3.0}) ASSERT_TRUE(m.insert_keyframe({t, {t, t, t}, {}}));
  const auto before = m.keyframes();
  const std::size_t gone[] = {3, 1};
  ASSERT_TRUE(m.delete_keyframes(gone));
  ASSERT_EQ(m.keyframes().size(), 2u);
  EXPECT_EQ(m.keyframes()[0].time, 0.0);
  EXPECT_EQ(m.keyframes()[1].time, 2.0);
  ASSERT_TRUE(m.undo());
  EXPECT_EQ(m.keyframes(), before) << "one undo brings both back";

  // Moved together past a keyframe that stays: they keep their spacing and land in time order.
  const std::size_t moved[] = {1, 0};
  auto r = m.move_keyframes(moved, 2.5);
  ASSERT_TRUE(r) << r.error().message;
  const auto& k = m.keyframes();
  ASSERT_EQ(k.size(), 4u);
  EXPECT_EQ((std::vector<double>{k[0].time, k[1].time, k[2].time, k[3].time}),
            (std::vector<double>{2.0, 2.5, 3.0, 3.5}));
  EXPECT_EQ(*r, (std::vector<std::size_t>{3, 1})) << "each one's index afterwards, in order";
  EXPECT_EQ(k[3].position[0], 1.0) << "the keyframe from 1 s is at 3.5 s";
  EXPECT_EQ(k[1].position[0], 0.0) << "the keyframe from 0 s is at 2.5 s";
  ASSERT_TRUE(m.undo());
  EXPECT_EQ(m.keyframes(), before) << "one undo moves both back";
  ASSERT_TRUE(m.redo());
  EXPECT_EQ(m.keyframes()[3].time, 3.5);
  ASSERT_TRUE(m.undo());

  // Whole or nothing, naming the keyframe: each refusal leaves the motion and its history.
  struct Case {
    std::vector<std::size_t> indices;
    double shift;
    const char* says;
  };
  const std::vector<Case> cases = {
      {{0, 1}, 1.0, "indices[1] (the keyframe at 1 s): would land on the keyframe at 2 s"},
      {{2, 0}, -0.5, "indices[1] (the keyframe at 0 s): keyframe time -0.5"},
      {{1, 4}, 0.1, "indices[1]: keyframe index 4 out of range"},
      {{1, 1}, 0.1, "indices[1]: keyframe 1 given twice"},
      {{1}, kNaN, "not finite"},
      {{}, 0.1, "no keyframe given"},
  };
  const std::size_t redo_marker = m.keyframes().size();
  for (const auto& c : cases) {
    auto bad = m.move_keyframes(c.indices, c.shift);
    ASSERT_FALSE(bad) << c.says;
    EXPECT_NE(bad.error().message.find(c.says), std::string::npos) << bad.error().message;
    EXPECT_EQ(m.keyframes(), before);
    EXPECT_TRUE(m.can_redo()) << "a refusal keeps the redo step: " << c.says;
  }
  EXPECT_EQ(m.keyframes().size(), redo_marker);
  const std::size_t out[] = {0, 9};
  auto bad = m.delete_keyframes(out);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("indices[1]: keyframe index 9"), std::string::npos)
      << bad.error().message;
  EXPECT_EQ(m.keyframes(), before);
}

// Where a keyframe already is: a whole one replaces it, a partial one sets only its joints
// there (they become set in a partial keyframe); where none is, a partial one is made.
TEST(WriteKeyframes, AWholeKeyframeReplacesAPartialOneSetsItsJointsOrIsMadePartial) {
  Motion m = three_joints();
  ASSERT_TRUE(m.insert_keyframe({0.0, {0, 0, 0}, {}}));
  ASSERT_TRUE(m.insert_keyframe({1.0, {1, 1, 1}, {true, false, false}}));
  ASSERT_TRUE(m.insert_keyframe({2.0, {2, 2, 2}, {}}));
  const std::vector<bool> arm_only{false, false, true};
  const Keyframe batch[] = {
      {0.0, {7, 7, 7}, arm_only},  // into a whole keyframe: it stays whole, one joint changed
      {1.0 + 1e-7, {8, 8, 8}, arm_only},  // into the partial one (the same instant): joint set
      {2.0, {9, 9, 9}, {}},               // whole over whole: replaced
      {3.0, {6, 6, 6}, arm_only}};        // none there: a partial keyframe
  auto r = m.write_keyframes(batch);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(*r, (std::vector<std::size_t>{0, 1, 2, 3}));
  const auto& k = m.keyframes();
  ASSERT_EQ(k.size(), 4u);
  EXPECT_EQ(k[0], (Keyframe{0.0, {0, 0, 7}, {}}));
  EXPECT_EQ(k[1], (Keyframe{1.0, {1, 1, 8}, {true, false, true}})) << "its time is kept";
  EXPECT_EQ(k[2], (Keyframe{2.0, {9, 9, 9}, {}}));
  EXPECT_EQ(k[3], (Keyframe{3.0, {6, 6, 6}, arm_only}));
  // At the new partial keyframe only its joint is its own: the others hold the whole one's.
  EXPECT_EQ(at(m, 3.0, kLin), (std::vector<double>{9, 9, 6}));
  EXPECT_EQ(at(m, 0.5, kLin), (std::vector<double>{0.5, 2.25, 7.5}));
}

// One bad keyframe refuses the whole batch, naming it; nothing changes, history included.
TEST(WriteKeyframes, ABadKeyframeRefusesTheWholeBatchNamingIt) {
  Motion m = three_joints();
  ASSERT_TRUE(m.insert_keyframe({0.0, {0, 0, 0}, {}}));
  const auto before = m.keyframes();
  struct Case {
    std::vector<Keyframe> batch;
    const char* names;
  };
  const std::vector<Case> cases = {
      {{{1.0, {1, 1, 1}, {}}, {2.0, {1, 1}, {}}}, "keyframes[1] at 2 s: "},
      {{{1.0, {1, 1, 1}, {}}, {2.0, {1, kNaN, 1}, {}}}, "keyframes[1] at 2 s: "},
      {{{1.0, {1, 1, 1}, {true}}}, "keyframes[0] at 1 s: "},
      {{{1.0, {1, 1, 1}, {false, false, false}}}, "keyframes[0] at 1 s: "},
      {{{1.0, {1, 1, 1}, {}}, {-1.0, {1, 1, 1}, {}}}, "keyframes[1] at -1 s: "},
      {{{1.0, {1, 1, 1}, {}}, {1e12, {1, 1, 1}, {}}}, "keyframes[1] at 1e+12 s: "},
      {{{1.0, {1, 1, 1}, {}}, {2.0, {1, 1, 1}, {}}, {1.0 + 1e-7, {2, 2, 2}, {}}},
       "keyframes[2] at 1.0000001 s: at the same instant as keyframes[0]"},
      {{{0.0, {1, 1, 1}, {}}, {1.5e-6, {1, 1, 1}, {}}, {0.7e-6, {1, 1, 1}, {}}},
       "keyframes[2] at 7e-07 s: at the same instant as keyframes[0]"},
      {{}, "no keyframe given"},
  };
  for (const auto& c : cases) {
    auto r = m.write_keyframes(c.batch);
    ASSERT_FALSE(r) << c.names;
    EXPECT_NE(r.error().message.find(c.names), std::string::npos) << r.error().message;
    EXPECT_EQ(m.keyframes(), before) << r.error().message;
    EXPECT_TRUE(m.can_undo());
    EXPECT_FALSE(m.can_redo());
  }
  const Keyframe day[] = {{1e12, {1, 1, 1}, {}}};
  EXPECT_EQ(m.write_keyframes(day).error().code, ErrorCode::kOutOfRange);
  // Two writes 1 us apart that straddle one keyframe (each within 1 us of it) land on it both.
  ASSERT_TRUE(m.insert_keyframe({1.0, {1, 1, 1}, {}}));
  const auto with_one = m.keyframes();
  const Keyframe straddle[] = {{1.0 - 0.6e-6, {2, 2, 2}, {}}, {1.0 + 0.6e-6, {3, 3, 3}, {}}};
  auto r = m.write_keyframes(straddle);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("keyframes[1] at 1.0000006 s: lands on the keyframe at 1 s, "
                                   "as keyframes[0] does"),
            std::string::npos)
      << r.error().message;
  EXPECT_EQ(m.keyframes(), with_one);
  ASSERT_TRUE(m.undo());
  EXPECT_EQ(m.keyframes(), before) << "the refusals left the history as it was";
}

TEST(WriteKeyframes, ABatchClearsRedoAndIsBoundedLikeAnyEdit) {
  Motion m = three_joints();
  ASSERT_TRUE(m.insert_keyframe({0.0, {0, 0, 0}, {}}));
  ASSERT_TRUE(m.undo());
  ASSERT_TRUE(m.can_redo());
  const Keyframe one[] = {{1.0, {1, 1, 1}, {}}};
  ASSERT_TRUE(m.write_keyframes(one));
  EXPECT_FALSE(m.can_redo()) << "a new edit clears the redo stack";
  for (std::size_t e = 0; e < kMaxHistory + 5; ++e) {
    const Keyframe k[] = {{1.0, {0.001 * static_cast<double>(e), 0, 0}, {}}};
    ASSERT_TRUE(m.write_keyframes(k));
  }
  std::size_t undone = 0;
  while (m.undo()) ++undone;
  EXPECT_EQ(undone, kMaxHistory);
}

TEST(Motion, AKeyframePastADayIsRefused) {
  Motion m("m", {"a"});
  auto r = m.insert_keyframe({1e12, {0.0}, {}});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kOutOfRange);
  EXPECT_TRUE(m.insert_keyframe({kMaxKeyframeTime, {0.0}, {}}));
  EXPECT_FALSE(m.move_keyframe(0, kMaxKeyframeTime + 1.0));
}

// Undo keeps whole snapshots: for a large motion their bytes, not their count, bound the history.
TEST(Motion, UndoHistoryIsBoundedInBytes) {
  std::string text = R"({"format": "tbt-motion", "version": 1, "name": "big", "joints": [)";
  for (int j = 0; j < 22; ++j) text += (j ? ",\"j" : "\"j") + std::to_string(j) + "\"";
  text += R"(], "keyframes": [)";
  for (int k = 0; k < 20000; ++k) {
    text += (k ? ",{\"time\":" : "{\"time\":") + std::to_string(k * 0.01) + ",\"position\":[";
    for (int j = 0; j < 22; ++j) text += j ? ",0.1" : "0.1";
    text += "]}";
  }
  text += "]}";
  auto big = Motion::from_json_text(text, "big");
  ASSERT_TRUE(big) << big.error().message;
  for (int e = 0; e < 40; ++e) {
    const JointValue v{0, 0.001 * e};
    ASSERT_TRUE(big->set_joints(0, std::span<const JointValue>(&v, 1)));
  }
  int undone = 0;
  while (big->undo()) ++undone;
  // About 4.6 MB a snapshot: 64 MiB hold a dozen or so of the 40 edits, and at least one.
  EXPECT_GE(undone, 1);
  EXPECT_LT(undone, 40);
  EXPECT_LE(static_cast<std::size_t>(undone) * 20000 * 22 * sizeof(double), kMaxHistoryBytes);
}

}  // namespace
}  // namespace tbt::motion
