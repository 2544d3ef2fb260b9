#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "tbt/interp/interpreter.hpp"

namespace tbt::interp {
namespace {

const robot::Description& robot() {
  return robot::Description::shipped();
}

std::vector<float> touch(std::initializer_list<std::pair<int, float>> pressed) {
  std::vector<float> t(robot().sensor_count(), 0.0f);
  for (auto [s, v] : pressed) t[s] = v;
  return t;
}

std::vector<double> context(double knee = 0.0) {
  std::vector<double> c(robot().motor_count() + 2, 0.0);
  c[*robot().motor_index("m07.lKnee")] = knee;
  return c;
}

std::vector<double> change(std::initializer_list<std::pair<const char*, double>> moves) {
  std::vector<double> m(robot().motor_count(), 0.0);
  for (auto [name, v] : moves) m[*robot().motor_index(name)] = v;
  return m;
}

// Without the residual option, a second example that overlaps a first one is not reproduced: the
// first still contributes at the second's input. With it, the kernel gives exactly what was shown.
TEST(Interpreter, ResidualOptionReproducesATaughtChangeExactly) {
  const auto t1 = touch({{0, 0.5f}});
  const auto t2 = touch({{0, 0.5f}, {1, 0.4f}});
  const auto c = context(0.2);
  const auto shown1 = change({{"m06.lHipP", 0.3}});
  const auto shown2 = change({{"m06.lHipP", -0.1}, {"m07.lKnee", 0.4}});
  for (bool residual : {false, true}) {
    Options o;
    o.kernel = Kernel::kTbt;  // the papers' kernel: the first example pulls at the second's input
    o.context_floor = 0.0;
    o.residual = residual;
    o.clamp_limits = false;  // compare the kernel's output itself
    Interpreter in(robot(), o);
    ASSERT_TRUE(in.teach(1, t1, c, shown1));
    auto taught = in.teach(2, t2, c, shown2);
    ASSERT_TRUE(taught) << taught.error().message;
    Prediction p;
    ASSERT_TRUE(in.interpret(t2, c, p));
    double err = 0.0;
    for (std::size_t j = 0; j < p.change.size(); ++j)
      err = std::max(err, std::abs(p.change[j] - shown2[j]));
    if (residual) {
      EXPECT_LT(err, 1e-9) << "the residual option must reproduce the taught change";
      // What was stored is the shown change minus what the first example predicted there.
      EXPECT_NE(taught->stored, shown2);
    } else {
      EXPECT_GT(err, 0.05) << "without the residual the first example should still pull";
      EXPECT_EQ(taught->stored, shown2);
    }
    // The prediction before teaching is recorded: the first example's share at that input.
    EXPECT_GT(std::abs(taught->prediction_before[*robot().motor_index("m06.lHipP")]), 0.0);
  }
}

// The same for the normalised kernel, whose weights change when an example joins its pattern.
TEST(Interpreter, ResidualOptionReproducesExactlyWithTheNormalisedKernel) {
  Options o;
  o.kernel = Kernel::kTbtNormalised;
  o.context_floor = 0.0;
  o.residual = true;
  o.clamp_limits = false;
  Interpreter in(robot(), o);
  const auto t = touch({{0, 0.5f}});
  // Three examples of one pattern at three postures, then a fourth elsewhere: each reproduces.
  double knee = 0.0;
  for (std::uint64_t id = 1; id <= 4; ++id, knee += 0.4) {
    const auto c = context(knee);
    const auto s = change({{"m06.lHipP", 0.1 * static_cast<double>(id)}, {"m07.lKnee", 0.05}});
    ASSERT_TRUE(in.teach(id, t, c, s));
    Prediction p;
    ASSERT_TRUE(in.interpret(t, c, p));
    for (std::size_t j = 0; j < p.change.size(); ++j) EXPECT_NEAR(p.change[j], s[j], 1e-9) << id;
  }
}

// The defaults are the sweep's recommendation, and the line stored with every example says so.
TEST(Interpreter, DefaultOptionsAreTheRecommendedConfiguration) {
  const Options o = recommended_options();
  EXPECT_EQ(o.kernel, Kernel::kTbtAverage);
  EXPECT_FALSE(o.residual);
  EXPECT_EQ(o.context_floor, kDefaultContextFloor);
  EXPECT_LT(o.projection_gamma, 0.0);
  EXPECT_FALSE(o.symmetry);
  EXPECT_FALSE(o.balance);
  EXPECT_TRUE(o.clamp_limits);
  EXPECT_EQ(o.describe(), Options{}.describe());
  EXPECT_EQ(o.describe(),
            "kernel=tbt-avg residual=0 gamma=-1 symmetry=0 max_change=0 clamp=1 balance=0 "
            "context_floor=0.1 cog_velocity=0 decompose=0 derive_parts=1 split_parts=1 "
            "share_parts=1 near_patches=1 complete_patterns=1 undamped=1 majority=1 "
            "accept_inferred=1");
  EXPECT_FALSE(o.decompose);
  EXPECT_FALSE(o.pattern_scales);
  EXPECT_TRUE(o.derive_parts);
  EXPECT_FALSE(o.refresh_parts);  // implied by the two below
  EXPECT_TRUE(o.split_parts);
  EXPECT_TRUE(o.share_parts);
  EXPECT_TRUE(o.near_patches);
  EXPECT_TRUE(o.complete_patterns);
  EXPECT_FALSE(o.damp_unexplained);
  EXPECT_TRUE(o.majority_meaning);
  EXPECT_TRUE(o.accept_inferred);
}

// A touch made of a taught pattern and an untaught sensor teaches the untaught sensor alone: what
// the shown change adds to the taught part's meaning. The whole touch then reproduces what was
// shown, and the new sensor pressed alone means its part.
TEST(Interpreter, DecomposeTeachesOnlyThePartNoTaughtPatternCovers) {
  const auto a = touch({{3, 0.5f}});
  const auto ab = touch({{3, 0.5f}, {40, 0.6f}});
  const auto c = context(0.2);
  const auto meaning_a = change({{"m06.lHipP", 0.3}});
  const auto shown = change({{"m06.lHipP", 0.3}, {"m00.neckY", -0.2}});
  for (bool decompose : {false, true}) {
    Options o;
    o.decompose = decompose;
    o.derive_parts = false;  // (what it would tell of the part alone: the next test)
    o.clamp_limits = false;
    Interpreter in(robot(), o);
    ASSERT_TRUE(in.teach(1, a, c, meaning_a));
    auto taught = in.teach(2, ab, c, shown);
    ASSERT_TRUE(taught) << taught.error().message;
    Prediction whole;
    ASSERT_TRUE(in.interpret(ab, c, whole));
    Prediction alone;
    ASSERT_TRUE(in.interpret(touch({{40, 0.6f}}), c, alone));
    const std::size_t hip = *robot().motor_index("m06.lHipP");
    const std::size_t neck = *robot().motor_index("m00.neckY");
    EXPECT_NEAR(whole.change[hip], 0.3, 1e-9);
    EXPECT_NEAR(whole.change[neck], -0.2, 1e-9);
    if (decompose) {
      EXPECT_EQ(taught->touch, touch({{40, 0.6f}})) << "stored under the uncovered sensor only";
      EXPECT_NEAR(taught->stored[hip], 0.0, 1e-9);
      EXPECT_NEAR(alone.change[neck], -0.2, 1e-9) << "the part means what it added";
      EXPECT_NEAR(alone.change[hip], 0.0, 1e-9);
    } else {
      EXPECT_EQ(taught->touch, ab);
      EXPECT_EQ(taught->stored, shown);
      EXPECT_TRUE(std::ranges::all_of(alone.change, [](double v) { return v == 0.0; }))
          << "taught whole, the new sensor alone means nothing";
    }
  }
  // Nothing to split: a touch no taught pattern covers, and one taught before as a whole.
  Options o;
  o.decompose = true;
  Interpreter in(robot(), o);
  ASSERT_TRUE(in.teach(1, ab, c, shown));
  auto again = in.teach(2, ab, c, shown);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->touch, ab);
  auto first = in.examples().get(1);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->touch, ab);
}

// Two instructions first pressed together are taught whole; later one of them is taught alone.
// With derived parts the other alone then means what the whole added to it (the whole minus the
// part, at the whole's posture), until it is taught itself; without, it means nothing.
TEST(Interpreter, DerivedPartsTellAnInstructionFirstTaughtTogetherWithAnother) {
  const auto a = touch({{3, 0.5f}});
  const auto b = touch({{40, 0.6f}});
  const auto ab = touch({{3, 0.5f}, {40, 0.6f}});
  const auto c = context(0.2);
  const std::size_t hip = *robot().motor_index("m06.lHipP");
  const std::size_t neck = *robot().motor_index("m00.neckY");
  const auto both = change({{"m06.lHipP", 0.3}, {"m00.neckY", -0.2}});
  for (bool derive : {false, true}) {
    Options o;
    o.derive_parts = derive;
    o.split_parts = false;  // derived parts alone (the split is tested below)
    o.share_parts = false;
    o.clamp_limits = false;
    Interpreter in(robot(), o);
    ASSERT_TRUE(in.teach(1, ab, c, both));
    Prediction alone;
    ASSERT_TRUE(in.interpret(b, c, alone));
    EXPECT_TRUE(std::ranges::all_of(alone.change, [](double v) { return v == 0.0; }))
        << "nothing is known of either part yet";
    ASSERT_TRUE(in.teach(2, a, context(0.4), change({{"m06.lHipP", 0.3}})));
    ASSERT_TRUE(in.interpret(b, context(0.4), alone));
    if (!derive) {
      EXPECT_TRUE(std::ranges::all_of(alone.change, [](double v) { return v == 0.0; }));
      EXPECT_EQ(in.derived().size(), 0u);
      continue;
    }
    EXPECT_NEAR(alone.change[neck], -0.2, 1e-9) << "the whole minus the part taught alone";
    EXPECT_NEAR(alone.change[hip], 0.0, 1e-9);
    ASSERT_EQ(alone.contributions.size(), 1u);
    EXPECT_EQ(alone.contributions[0].id, 1u) << "the whole it is a part of";
    EXPECT_EQ(alone.contributions[0].role, Role::kPart);
    // The whole still means itself, the taught part too (the derived one fills no covered sensor).
    Prediction whole;
    ASSERT_TRUE(in.interpret(ab, c, whole));
    EXPECT_NEAR(whole.change[hip], 0.3, 1e-9);
    EXPECT_NEAR(whole.change[neck], -0.2, 1e-9);
    // Taught otherwise, the part's own example shadows the derived one.
    ASSERT_TRUE(in.teach(3, b, c, change({{"m00.neckY", 0.1}})));
    ASSERT_TRUE(in.interpret(b, c, alone));
    EXPECT_NEAR(alone.change[neck], 0.1, 1e-9);
    ASSERT_EQ(alone.contributions.size(), 1u);
    EXPECT_EQ(alone.contributions[0].id, 3u);
    EXPECT_EQ(alone.contributions[0].role, Role::kTaught);
    EXPECT_EQ(in.derived().size(), 1u) << "derived once";
  }
  // A database loaded in its order (a restart, a reload after an edit) knows the derived part too.
  Options o;
  o.derive_parts = true;
  o.split_parts = false;
  o.share_parts = false;
  o.clamp_limits = false;
  Interpreter taught(robot(), o);
  ASSERT_TRUE(taught.teach(1, ab, c, both));
  ASSERT_TRUE(taught.teach(2, a, context(0.4), change({{"m06.lHipP", 0.3}})));
  Interpreter loaded(robot(), o);
  for (std::uint64_t id : {1u, 2u}) ASSERT_TRUE(loaded.add(*taught.examples().get(id)));
  Prediction from_taught, from_loaded;
  ASSERT_TRUE(taught.interpret(b, context(0.3), from_taught));
  ASSERT_TRUE(loaded.interpret(b, context(0.3), from_loaded));
  EXPECT_EQ(from_loaded.change, from_taught.change);
  EXPECT_NEAR(from_loaded.change[neck], -0.2, 1e-9);
}

// A combination taught after a touch that contained it: without refresh_parts the part derived
// from that touch stays "the whole minus the combination's patches each alone"; refreshed, it is
// the whole minus what the combination itself now means.
TEST(Interpreter, RefreshedPartsFollowACombinationTaughtLater) {
  const auto a = touch({{3, 0.5f}});
  const auto b = touch({{40, 0.6f}});
  const auto ab = touch({{3, 0.5f}, {40, 0.6f}});
  const auto c_alone = touch({{82, 0.5f}});
  const auto abc = touch({{3, 0.5f}, {40, 0.6f}, {82, 0.5f}});
  const auto x = context(0.2);
  const std::size_t hip = *robot().motor_index("m06.lHipP");
  const std::size_t waist = *robot().motor_index("m02.waistY");
  const std::size_t neck = *robot().motor_index("m01.neckP");
  // a: the hip, b: the waist; a and b together: a squat (both knees), c: the neck.
  const auto hug_and_c = change({{"m07.lKnee", 0.4}, {"m13.rKnee", 0.4}, {"m01.neckP", 0.25}});
  for (bool refresh : {false, true}) {
    Options o;
    o.refresh_parts = refresh;
    o.split_parts = false;
    o.share_parts = false;
    o.clamp_limits = false;
    Interpreter in(robot(), o);
    ASSERT_TRUE(in.teach(1, a, x, change({{"m06.lHipP", 0.3}})));
    ASSERT_TRUE(in.teach(2, b, x, change({{"m02.waistY", -0.2}})));
    ASSERT_TRUE(in.teach(3, abc, x, hug_and_c));
    Prediction p;
    ASSERT_TRUE(in.interpret(c_alone, x, p));
    EXPECT_NEAR(p.change[hip], -0.3, 1e-9) << "before the combination: minus both parts";
    EXPECT_NEAR(p.change[neck], 0.25, 1e-9);
    ASSERT_TRUE(in.teach(4, ab, x, change({{"m07.lKnee", 0.4}, {"m13.rKnee", 0.4}})));
    ASSERT_TRUE(in.interpret(c_alone, x, p));
    EXPECT_NEAR(p.change[neck], 0.25, 1e-9);
    if (refresh) {
      EXPECT_NEAR(p.change[hip], 0.0, 1e-9) << "the whole minus the combination taught";
      EXPECT_NEAR(p.change[waist], 0.0, 1e-9);
      EXPECT_NEAR(p.change[*robot().motor_index("m07.lKnee")], 0.0, 1e-9);
      EXPECT_EQ(in.derived().size(), 1u) << "one live part per taught touch";
    } else {
      EXPECT_NEAR(p.change[hip], -0.3, 1e-9) << "derived once, kept";
      EXPECT_NEAR(p.change[waist], 0.2, 1e-9);
    }
  }
}

// Two instructions first pressed together, neither known: with split_parts each alone answers
// its own limb's share (the left upper arm's patch the left shoulder), and a part derived later
// from a taught example shadows the guess.
TEST(Interpreter, SplitPartsShareAWholeTaughtTouchByNearness) {
  const int left = *robot().sensor_index("s61.lUpArmB");
  const int right = *robot().sensor_index("s71.rUpArmB");
  const auto l = touch({{left, 0.5f}});
  const auto r = touch({{right, 0.5f}});
  const auto both = touch({{left, 0.5f}, {right, 0.5f}});
  const auto x = context(0.2);
  const std::size_t lsh = *robot().motor_index("m16.lShP");
  const std::size_t rsh = *robot().motor_index("m19.rShP");
  const auto shown = change({{"m16.lShP", 0.3}, {"m19.rShP", -0.2}});
  for (bool split : {false, true}) {
    Options o;
    o.split_parts = split;
    o.share_parts = false;
    o.clamp_limits = false;
    Interpreter in(robot(), o);
    ASSERT_TRUE(in.teach(1, both, x, shown));
    Prediction p;
    ASSERT_TRUE(in.interpret(l, context(0.3), p));
    if (!split) {
      EXPECT_TRUE(std::ranges::all_of(p.change, [](double v) { return v == 0.0; }));
      EXPECT_EQ(in.split().size(), 0u);
      continue;
    }
    EXPECT_EQ(in.split().size(), 2u);
    EXPECT_GT(p.change[lsh], 0.29) << "the left shoulder is the left arm's";
    EXPECT_LT(std::abs(p.change[rsh]), 0.01);
    ASSERT_EQ(p.contributions.size(), 1u);
    EXPECT_EQ(p.contributions[0].id, 1u) << "the whole it is split from";
    EXPECT_EQ(p.contributions[0].role, Role::kSplit);
    ASSERT_TRUE(in.interpret(r, x, p));
    EXPECT_LT(p.change[rsh], -0.19);
    EXPECT_LT(std::abs(p.change[lsh]), 0.01);
    // The whole still means itself, exactly.
    ASSERT_TRUE(in.interpret(both, x, p));
    EXPECT_NEAR(p.change[lsh], 0.3, 1e-12);
    EXPECT_NEAR(p.change[rsh], -0.2, 1e-12);
    // The left arm taught alone as something else: the right arm is the whole minus it, exactly.
    ASSERT_TRUE(in.teach(2, l, x, change({{"m16.lShP", 0.1}, {"m19.rShP", 0.05}})));
    ASSERT_TRUE(in.interpret(r, x, p));
    EXPECT_NEAR(p.change[rsh], -0.25, 1e-9);
    EXPECT_NEAR(p.change[lsh], 0.2, 1e-9) << "the derived part, not the split guess";
    ASSERT_EQ(p.contributions.size(), 1u);
    EXPECT_EQ(p.contributions[0].id, 1u);
    EXPECT_EQ(p.contributions[0].role, Role::kPart);
    EXPECT_EQ(in.split().size(), 0u) << "nothing left to guess";
  }
}

// A patch taught once with another patch's meaning (a finger on the wrong patch, unnoticed) is
// outvoted by its own meaning once that is taught after it, even where the stray one was taught
// nearest; what was taught last is never outvoted; a meaning that changes with the posture keeps
// both sides, each where it was taught.
TEST(Interpreter, AMeaningTaughtOnceAgainstTheMajorityIsOutvoted) {
  const int arm = *robot().sensor_index("s61.lUpArmB");
  const auto pressed = touch({{arm, 0.5f}});
  const std::size_t shoulder = *robot().motor_index("m16.lShP");
  const std::size_t elbow = *robot().motor_index("m18.lElbow");
  const auto forward = change({{"m16.lShP", -0.3}});
  Options o;
  o.clamp_limits = false;
  ASSERT_TRUE(o.majority_meaning) << "the default";
  Interpreter majority(robot(), o);
  o.majority_meaning = false;
  Interpreter every(robot(), o);
  Prediction p;
  for (Interpreter* in : {&majority, &every}) {
    std::uint64_t id = 1;
    for (const double knee : {0.22, 0.25, 0.28}) {
      ASSERT_TRUE(in->teach(id++, pressed, context(knee), forward));
    }
    ASSERT_TRUE(in->teach(id++, pressed, context(0.2), change({{"m18.lElbow", 0.3}})));
    ASSERT_TRUE(in->interpret(pressed, context(0.2), p));
    EXPECT_GT(p.change[elbow], 0.15) << "the last taught, nearest, answers";
    ASSERT_TRUE(in->teach(id++, pressed, context(0.3), forward));
  }
  ASSERT_TRUE(majority.interpret(pressed, context(0.2), p));
  EXPECT_NEAR(p.change[shoulder], -0.3, 1e-9);
  EXPECT_NEAR(p.change[elbow], 0.0, 1e-12) << "outvoted by the meaning taught after it";
  ASSERT_TRUE(every.interpret(pressed, context(0.2), p));
  EXPECT_GT(p.change[elbow], 0.15) << "every example answering: the nearest one's meaning";
  EXPECT_GT(p.change[shoulder], -0.15);

  // Squat standing, lean squatting: two examples each, far apart in the knee.
  const int head = *robot().sensor_index("s80.headTopF");
  const auto top = touch({{head, 0.5f}});
  const auto squat = change({{"m07.lKnee", 0.3}, {"m13.rKnee", 0.3}});
  const auto lean = change({{"m06.lHipP", -0.3}});
  std::uint64_t id = 10;
  for (const double knee : {0.0, 0.05})
    ASSERT_TRUE(majority.teach(id++, top, context(knee), squat));
  for (const double knee : {1.0, 1.05}) ASSERT_TRUE(majority.teach(id++, top, context(knee), lean));
  ASSERT_TRUE(majority.interpret(top, context(0.02), p));
  EXPECT_NEAR(p.change[*robot().motor_index("m07.lKnee")], 0.3, 0.01);
  EXPECT_NEAR(p.change[*robot().motor_index("m06.lHipP")], 0.0, 0.01);
  ASSERT_TRUE(majority.interpret(top, context(1.02), p));
  EXPECT_NEAR(p.change[*robot().motor_index("m06.lHipP")], -0.3, 0.01);
  EXPECT_NEAR(p.change[*robot().motor_index("m07.lKnee")], 0.0, 0.01);
}

// An instruction pressed together with a patch nothing taught explains answers whole: the arm's
// forward swing is the arm's forward swing whatever the heel does. Damped as the design damps, it
// came out shrunk by the heel's pressure. tbt-norm keeps the design's term either way.
TEST(Interpreter, AnInstructionBesideAnUnexplainedPatchAnswersWhole) {
  const int arm = *robot().sensor_index("s61.lUpArmB");
  const int heel = *robot().sensor_index("s16.lHeelIn");
  const auto x = context(0.2);
  const std::size_t lsh = *robot().motor_index("m16.lShP");
  const auto forward = change({{"m16.lShP", -0.3}});
  const auto both = touch({{arm, 0.5f}, {heel, 0.5f}});
  Options o;
  o.clamp_limits = false;
  ASSERT_FALSE(o.damp_unexplained) << "the default answers whole";
  Interpreter whole(robot(), o);
  o.damp_unexplained = true;
  Interpreter damped(robot(), o);
  o.kernel = Kernel::kTbtNormalised;
  o.damp_unexplained = false;
  Interpreter norm(robot(), o);
  for (Interpreter* in : {&whole, &damped, &norm}) {
    ASSERT_TRUE(in->teach(1, touch({{arm, 0.5f}}), x, forward));
  }
  Prediction p;
  ASSERT_TRUE(whole.interpret(both, x, p));
  EXPECT_NEAR(p.change[lsh], -0.3, 1e-12);
  ASSERT_TRUE(damped.interpret(both, x, p));
  EXPECT_GT(p.change[lsh], -0.2) << "shrunk by the heel's pressure";
  EXPECT_LT(p.change[lsh], -0.01);
  ASSERT_TRUE(norm.interpret(both, x, p));
  EXPECT_GT(p.change[lsh], -0.2) << "tbt-norm damps as the design does";
  // Alone, damped or not, the arm means what was taught.
  for (Interpreter* in : {&whole, &damped}) {
    ASSERT_TRUE(in->interpret(touch({{arm, 0.5f}}), x, p));
    EXPECT_NEAR(p.change[lsh], -0.3, 1e-12);
  }
}

// A finger that misses a taught patch and lands on a neighbour nothing was taught for moves the
// robot as the taught patch would; a neighbour with a meaning of its own keeps it, a patch out of
// reach answers nothing, and so does a miss when the taught patch is pressed as well.
// With nothing taught, a press moves the joint a push there would turn, the way it turns it:
// the front of the upper arm moves the arm back, the forearm's front opens the elbow, the right
// cheek turns the head left, the back pushes the trunk forward; by kPushStep per unit of pressure
// until something is taught, then by the taught examples' typical size.
TEST(Interpreter, AnUntaughtPressMovesTheJointThePushTurns) {
  Options o;
  o.clamp_limits = false;
  Interpreter off(robot(), o);
  o.push_prior = true;
  Interpreter in(robot(), o);
  EXPECT_NE(in.options().describe().find(" push_prior=1"), std::string::npos);
  const auto x = context(0.0);
  const struct {
    const char* sensor;
    const char* joint;
    double sign;
  } pushes[] = {{"s60.lUpArmF", "m16.lShP", 1.0},    {"s61.lUpArmB", "m16.lShP", -1.0},
                {"s62.lUpArmOut", "m17.lShR", -1.0}, {"s64.lForearmF", "m18.lElbow", -1.0},
                {"s85.rCheek", "m00.neckY", 1.0},    {"s43.upBack", "m03.waistP", 1.0},
                {"s06.lShinF", "m07.lKnee", 1.0}};
  for (const auto& push : pushes) {
    const auto t = touch({{*robot().sensor_index(push.sensor), 0.4f}});
    Prediction p, q;
    ASSERT_TRUE(in.interpret(t, x, p));
    EXPECT_EQ(p.guessed, std::vector<std::uint16_t>{
                             static_cast<std::uint16_t>(*robot().sensor_index(push.sensor))});
    EXPECT_TRUE(p.contributions.empty());
    const auto expected = change({{push.joint, push.sign * kPushStep * 0.4}});
    for (std::size_t j = 0; j < p.change.size(); ++j) {
      EXPECT_NEAR(p.change[j], expected[j], 1e-6) << push.sensor << " motor " << j;
    }
    ASSERT_TRUE(off.interpret(t, x, q));
    EXPECT_TRUE(std::ranges::all_of(q.change, [](double v) { return v == 0.0; }))
        << "off: " << push.sensor << " means nothing untaught";
    EXPECT_TRUE(q.guessed.empty());
  }
  // Taught: the taught patch answers what was shown, the untaught ones the examples' size
  // (0.3 rad at pressure 0.5: 0.6 per unit of pressure).
  const int chin = *robot().sensor_index("s83.chin");
  ASSERT_TRUE(in.teach(1, touch({{chin, 0.5f}}), x, change({{"m01.neckP", 0.3}})));
  Prediction p;
  ASSERT_TRUE(in.interpret(touch({{chin, 0.25f}}), x, p));
  EXPECT_NEAR(p.change[*robot().motor_index("m01.neckP")], 0.15, 1e-9);
  EXPECT_TRUE(p.guessed.empty()) << "a taught press is no guess";
  ASSERT_TRUE(in.interpret(touch({{*robot().sensor_index("s43.upBack"), 0.5f}}), x, p));
  EXPECT_NEAR(p.change[*robot().motor_index("m03.waistP")], 0.3, 1e-6);
  // Beside a taught instruction the untaught patch adds its push.
  ASSERT_TRUE(
      in.interpret(touch({{chin, 0.5f}, {*robot().sensor_index("s85.rCheek"), 0.5f}}), x, p));
  EXPECT_NEAR(p.change[*robot().motor_index("m01.neckP")], 0.3, 1e-9);
  EXPECT_NEAR(p.change[*robot().motor_index("m00.neckY")], 0.3, 1e-6);
  EXPECT_EQ(p.guessed, std::vector<std::uint16_t>{
                           static_cast<std::uint16_t>(*robot().sensor_index("s85.rCheek"))});
  ASSERT_EQ(p.contributions.size(), 1u);
  EXPECT_EQ(p.contributions[0].id, 1u);
}

// A push that the next touch comes after without a teaching was kept: that patch means its push,
// and a neighbour taught later does not take it over as near patches would take a patch nobody
// pressed.
TEST(Interpreter, AKeptPushIsNotReadAsATaughtNeighbour) {
  const int back = *robot().sensor_index("s61.lUpArmB");
  const int front = *robot().sensor_index("s60.lUpArmF");
  const int cheek = *robot().sensor_index("s85.rCheek");
  const auto near = robot::sensors_within(robot(), kNearReach)[static_cast<std::size_t>(back)];
  ASSERT_NE(std::ranges::find(near, front), near.end()) << "the front is beside the back";
  const std::size_t lsh = *robot().motor_index("m16.lShP");
  const auto x = context(0.0);
  Options o;
  o.clamp_limits = false;
  o.push_prior = true;
  Prediction p;
  // Never pressed: the back of the arm is read as the taught front beside it.
  Interpreter fresh(robot(), o);
  ASSERT_TRUE(fresh.teach(1, touch({{front, 0.5f}}), x, change({{"m16.lShP", 0.3}})));
  ASSERT_TRUE(fresh.interpret(touch({{back, 0.5f}}), x, p));
  EXPECT_NEAR(p.change[lsh], 0.3, 1e-9);
  // Pressed, its push kept (the cheek came next, untaught): it stays the push, at the examples'
  // size once the front is taught.
  Interpreter kept(robot(), o);
  ASSERT_TRUE(kept.interpret(touch({{back, 0.5f}}), x, p));
  EXPECT_NEAR(p.change[lsh], -kPushStep * 0.5, 1e-6);
  ASSERT_TRUE(kept.interpret(touch({{cheek, 0.5f}}), x, p));
  ASSERT_TRUE(kept.teach(1, touch({{front, 0.5f}}), x, change({{"m16.lShP", 0.3}})));
  ASSERT_TRUE(kept.interpret(touch({{back, 0.5f}}), x, p));
  EXPECT_NEAR(p.change[lsh], -0.3, 1e-6);
  // Pressed and taught at once (a push judged wrong): nothing is kept but what was taught.
  Interpreter taught(robot(), o);
  ASSERT_TRUE(taught.interpret(touch({{cheek, 0.5f}}), x, p));
  ASSERT_TRUE(taught.teach(1, touch({{cheek, 0.5f}}), x, change({{"m00.neckY", -0.2}})));
  ASSERT_TRUE(taught.interpret(touch({{cheek, 0.5f}}), x, p));
  EXPECT_NEAR(p.change[*robot().motor_index("m00.neckY")], -0.2, 1e-9);
}

TEST(Interpreter, APressBesideATaughtPatchIsReadAsThatPatch) {
  const int taught = *robot().sensor_index("s61.lUpArmB");
  const auto near = robot::sensors_within(robot(), kNearReach)[static_cast<std::size_t>(taught)];
  ASSERT_GE(near.size(), 2u) << "the upper arm's patches lie within reach of each other";
  const int miss = near[0];
  const int other = near[1];
  const int far = *robot().sensor_index("s16.lHeelIn");
  ASSERT_EQ(std::ranges::count(near, far), 0);
  const auto x = context(0.2);
  const std::size_t lsh = *robot().motor_index("m16.lShP");
  const auto forward = change({{"m16.lShP", -0.3}});
  Options o;
  o.clamp_limits = false;
  o.near_patches = false;
  Interpreter off(robot(), o);
  o.near_patches = true;
  Interpreter in(robot(), o);
  ASSERT_TRUE(off.teach(1, touch({{taught, 0.5f}}), x, forward));
  ASSERT_TRUE(in.teach(1, touch({{taught, 0.5f}}), x, forward));
  Prediction p, q;
  ASSERT_TRUE(off.interpret(touch({{miss, 0.5f}}), context(0.25), q));
  EXPECT_EQ(q.change[lsh], 0.0) << "off: the neighbour means nothing";
  ASSERT_TRUE(in.interpret(touch({{miss, 0.5f}}), context(0.25), p));
  EXPECT_NEAR(p.change[lsh], -0.3, 1e-9) << "read as the taught patch, at its pressure";
  ASSERT_TRUE(in.interpret(touch({{miss, 0.25f}}), x, p));
  EXPECT_NEAR(p.change[lsh], -0.15, 1e-9);
  std::vector<float> read_as;
  const auto read = in.read_near(touch({{miss, 0.5f}}), read_as);
  EXPECT_EQ(read[static_cast<std::size_t>(taught)], 0.5f);
  EXPECT_EQ(read[static_cast<std::size_t>(miss)], 0.0f);
  ASSERT_TRUE(in.interpret(touch({{far, 0.5f}}), x, p));
  EXPECT_TRUE(std::ranges::all_of(p.change, [](double v) { return v == 0.0; }))
      << "a heel is not beside the arm";
  // The taught patch and its neighbour together: the neighbour is not the patch a second time,
  // the touch reads as it does without the option.
  ASSERT_TRUE(in.interpret(touch({{taught, 0.5f}, {miss, 0.5f}}), x, p));
  ASSERT_TRUE(off.interpret(touch({{taught, 0.5f}, {miss, 0.5f}}), x, q));
  EXPECT_EQ(p.change, q.change);
  EXPECT_LT(p.change[lsh], -0.1);
  // The other neighbour taught a meaning of its own keeps it; the stored touch is as read.
  ASSERT_TRUE(in.teach(2, touch({{other, 0.5f}}), x, change({{"m16.lShP", 0.2}})));
  EXPECT_EQ(in.examples().get(2)->touch[static_cast<std::size_t>(other)], 0.5f);
  EXPECT_EQ(in.examples().get(2)->touch[static_cast<std::size_t>(taught)], 0.0f);
  ASSERT_TRUE(in.interpret(touch({{other, 0.5f}}), x, p));
  EXPECT_NEAR(p.change[lsh], 0.2, 1e-9);
  // A database loaded: the patches its examples press are known as the taught ones are.
  Interpreter loaded(robot(), o);
  ASSERT_TRUE(loaded.add(*in.examples().get(1)));
  ASSERT_TRUE(loaded.interpret(touch({{miss, 0.5f}}), x, p));
  EXPECT_NEAR(p.change[lsh], -0.3, 1e-9);
}

// A finger that misses one patch of a taught combination lands on a patch nothing was taught
// for; the patch nearest to it means something else alone, a farther one completes the
// combination with the rest of the touch: the touch is read as the combination. Pressed alone
// the same patch is still read as the nearest.
TEST(Interpreter, AMissedPatchOfATaughtCombinationIsReadAsTheCombination) {
  const int miss = *robot().sensor_index("s61.lUpArmB");
  const auto near = robot::sensors_within(robot(), kNearReach)[static_cast<std::size_t>(miss)];
  ASSERT_GE(near.size(), 2u) << "the upper arm's patches lie within reach of each other";
  const int nearest = near[0];
  const int farther = near[1];
  const int heel = *robot().sensor_index("s16.lHeelIn");
  ASSERT_EQ(std::ranges::count(near, heel), 0);
  const auto x = context(0.2);
  const std::size_t lsh = *robot().motor_index("m16.lShP");
  const std::size_t rsh = *robot().motor_index("m19.rShP");
  Options o;
  o.clamp_limits = false;
  o.complete_patterns = false;
  Interpreter off(robot(), o);
  o.complete_patterns = true;
  Interpreter in(robot(), o);
  for (Interpreter* i : {&off, &in}) {
    ASSERT_TRUE(i->teach(1, touch({{nearest, 0.5f}}), x, change({{"m16.lShP", 0.2}})));
    ASSERT_TRUE(
        i->teach(2, touch({{farther, 0.5f}, {heel, 0.5f}}), x, change({{"m19.rShP", -0.3}})));
  }
  Prediction p, q;
  const auto missed = touch({{miss, 0.5f}, {heel, 0.5f}});
  ASSERT_TRUE(in.interpret(missed, x, p));
  EXPECT_NEAR(p.change[rsh], -0.3, 1e-9) << "read as the combination taught";
  EXPECT_NEAR(p.change[lsh], 0.0, 1e-9);
  std::vector<float> read_as;
  const auto read = in.read_near(missed, read_as);
  EXPECT_EQ(read[static_cast<std::size_t>(farther)], 0.5f);
  EXPECT_EQ(read[static_cast<std::size_t>(miss)], 0.0f);
  EXPECT_EQ(read[static_cast<std::size_t>(nearest)], 0.0f);
  ASSERT_TRUE(off.interpret(missed, x, q));
  EXPECT_GT(q.change[lsh], 0.1) << "off: the miss is read as the nearest patch";
  // Alone, the miss is the nearest patch either way; a touch of known patches is not moved.
  for (Interpreter* i : {&off, &in}) {
    ASSERT_TRUE(i->interpret(touch({{miss, 0.5f}}), x, p));
    EXPECT_NEAR(p.change[lsh], 0.2, 1e-9);
  }
  const auto known = touch({{nearest, 0.5f}, {heel, 0.5f}});
  ASSERT_TRUE(in.interpret(known, x, p));
  ASSERT_TRUE(off.interpret(known, x, q));
  EXPECT_EQ(p.change, q.change);
  EXPECT_GT(p.change[lsh], 0.1);
}

// The left arm taught alone means less than it did inside a whole later taught with the right
// arm: without share_parts the right arm's derived part moves the left shoulder by the
// difference; with it the right arm keeps only its own sensor's share of each joint.
TEST(Interpreter, SharedPartsLeaveTheCoveredPartsErrorToItsOwnLimb) {
  const int left = *robot().sensor_index("s61.lUpArmB");
  const int right = *robot().sensor_index("s71.rUpArmB");
  const auto l = touch({{left, 0.5f}});
  const auto r = touch({{right, 0.5f}});
  const auto both = touch({{left, 0.5f}, {right, 0.5f}});
  const auto x = context(0.2);
  const std::size_t lsh = *robot().motor_index("m16.lShP");
  const std::size_t rsh = *robot().motor_index("m19.rShP");
  for (bool share : {false, true}) {
    Options o;
    o.split_parts = false;
    o.share_parts = share;
    o.clamp_limits = false;
    Interpreter in(robot(), o);
    ASSERT_TRUE(in.teach(1, l, x, change({{"m16.lShP", 0.2}})));
    ASSERT_TRUE(in.teach(2, both, x, change({{"m16.lShP", 0.3}, {"m19.rShP", -0.2}})));
    Prediction p;
    ASSERT_TRUE(in.interpret(r, x, p));
    if (share) {
      EXPECT_LT(std::abs(p.change[lsh]), 0.001) << "the left arm's error stays the left arm's";
      EXPECT_NEAR(p.change[rsh], -0.2, 0.001);
    } else {
      EXPECT_NEAR(p.change[lsh], 0.1, 1e-9);
      EXPECT_NEAR(p.change[rsh], -0.2, 1e-9);
    }
    // The whole and the part taught alone still mean what they were taught.
    ASSERT_TRUE(in.interpret(both, x, p));
    EXPECT_NEAR(p.change[lsh], 0.3, 1e-12);
    ASSERT_TRUE(in.interpret(l, x, p));
    EXPECT_NEAR(p.change[lsh], 0.2, 1e-12);
  }
}

// With the CoG velocity in the context, one touch taught going down (CoG at -0.012 m/s) and
// coming up (+0.012 m/s: a slow squat) at the same posture means each where it was taught: the
// velocity's own floor (m/s) lets a slow motion's direction count; under the joints' floor (0.1)
// the meanings blur toward their mean (0.40 apart against 0.28 here).
TEST(Interpreter, TheCogVelocityTellsATouchGoingDownFromTheSameTouchComingUp) {
  const auto head = touch({{80, 0.5f}});
  const std::size_t knee = *robot().motor_index("m07.lKnee");
  const auto at = [&](double vz) {
    std::vector<double> c = context(0.5);
    c.push_back(0.0);
    c.push_back(0.0);
    c.push_back(vz);
    return c;
  };
  const auto taught = [&](double cog_floor) {
    Options o;
    o.cog_velocity = true;
    o.cog_floor = cog_floor;
    o.clamp_limits = false;
    // The blur is the average's: the majority meaning takes the nearer of two lone examples that
    // disagree whole, however little nearer.
    o.majority_meaning = false;
    Interpreter in(robot(), o);
    EXPECT_EQ(in.context_size(), robot().motor_count() + 5);
    EXPECT_TRUE(in.teach(1, head, at(-0.012), change({{"m07.lKnee", 0.2}})));   // deeper
    EXPECT_TRUE(in.teach(2, head, at(+0.012), change({{"m07.lKnee", -0.2}})));  // higher
    Prediction down, up;
    EXPECT_TRUE(in.interpret(head, at(-0.012), down));
    EXPECT_TRUE(in.interpret(head, at(+0.012), up));
    return std::pair{down.change[knee], up.change[knee]};
  };
  const auto [down, up] = taught(kDefaultCogFloor);
  EXPECT_GT(down, 0.15);
  EXPECT_LT(up, -0.15);
  const auto [blur_down, blur_up] = taught(kDefaultContextFloor);
  EXPECT_GT(down - up, 0.38);  // each within 0.01 of what was taught
  EXPECT_LT(std::abs(blur_down - blur_up), 0.8 * (down - up)) << "the rad floor should blur them";
  Options o;
  o.cog_velocity = true;
  EXPECT_NE(o.describe().find("cog_floor=0.01"), std::string::npos) << o.describe();
}

TEST(Interpreter, ClampingNeverInventsAMoveFromANoisyPosture) {
  Interpreter in(robot(), Options{});
  auto c = context();
  // The knee a hair past its lower limit, as a servo reads it: nothing taught, nothing moves.
  c[*robot().motor_index("m07.lKnee")] =
      robot().motor_joint(*robot().motor_index("m07.lKnee")).lower - 1e-4;
  Prediction p;
  ASSERT_TRUE(in.interpret(touch({{3, 0.5f}}), c, p));
  for (double v : p.change) EXPECT_EQ(v, 0.0);
}

TEST(Interpreter, OrientationIsATiltVectorWithoutASpuriousAzimuth) {
  // Upright with a little noise either way: both near zero, whatever the noise's direction.
  const auto a = orientation_from_accelerometer({1e-3, 0.0, 9.81});
  const auto b = orientation_from_accelerometer({-1e-3, -1e-3, 9.81});
  EXPECT_LT((a - b).norm(), 1e-3);
  // Lying on its back (gravity along the trunk's x): inclination 90 degrees.
  EXPECT_NEAR(orientation_from_accelerometer({9.81, 0.0, 0.0}).norm(), M_PI / 2, 1e-9);
}

TEST(Interpreter, TeachRejectsABadShownChangeAndAddsNothing) {
  Interpreter in(robot(), Options{});
  std::vector<double> shown(robot().motor_count(), 0.0);
  shown[0] = std::nan("");
  EXPECT_FALSE(in.teach(1, touch({{0, 0.5f}}), context(), shown));
  EXPECT_FALSE(in.teach(1, touch({{0, 0.5f}}), context(), std::vector<double>(3, 0.0)));
  EXPECT_EQ(in.examples().size(), 0u);
}

}  // namespace
}  // namespace tbt::interp
