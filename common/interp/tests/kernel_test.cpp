// The interpreter's kernel (common/interp/README.md, "Kernel"): the three properties the papers
// require, the superposition of taught instructions, context dependence, the baselines and the edge
// cases.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "tbt/interp/example_set.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::interp {
namespace {

// The shipped robot's sizes and names, so the scenarios read like the papers'.
class KernelTest : public ::testing::Test {
 protected:
  static const robot::Description& robot() { return robot::Description::shipped(); }
  static std::size_t n() { return robot().sensor_count(); }
  static std::size_t m() { return robot().motor_count(); }
  static std::size_t c() { return robot().motor_count() + 2; }  // joints + orientation
  static std::size_t sensor(const std::string& name) {
    auto s = robot().sensor_index(name);
    EXPECT_TRUE(s.has_value()) << name;
    return static_cast<std::size_t>(s.value_or(0));
  }
  static std::size_t motor(const std::string& name) {
    auto i = robot().motor_index(name);
    EXPECT_TRUE(i.has_value()) << name;
    return static_cast<std::size_t>(i.value_or(0));
  }

  ExampleSet make_set() const { return ExampleSet(n(), c(), m()); }

  static std::vector<float> touch(std::initializer_list<std::pair<std::string, float>> presses) {
    std::vector<float> t(n(), 0.0f);
    for (const auto& [name, value] : presses) t[sensor(name)] = value;
    return t;
  }
  static std::vector<double> context(
      std::initializer_list<std::pair<std::string, double>> joints = {}) {
    std::vector<double> ctx(c(), 0.0);
    for (const auto& [name, value] : joints) ctx[motor(name)] = value;
    return ctx;
  }
  static std::vector<double> change(std::initializer_list<std::pair<std::string, double>> joints) {
    std::vector<double> ch(m(), 0.0);
    for (const auto& [name, value] : joints) ch[motor(name)] = value;
    return ch;
  }

  // Random examples over `patterns` (example id i presses patterns[i % size]) added to `set` and
  // to `all`: intensities in [0.1, 0.9], the first four context values and every change in
  // [-0.5, 0.5], from a fixed generator for `seed`.
  static void add_random_examples(ExampleSet& set,
                                  const std::vector<std::vector<std::string>>& patterns,
                                  std::uint64_t count, std::uint64_t seed,
                                  std::vector<Example>& all) {
    std::uint64_t state = seed;
    const auto uniform = [&] {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      return static_cast<double>(state >> 11) / 9007199254740992.0;
    };
    for (std::uint64_t id = 1; id <= count; ++id) {
      Example e{id, std::vector<float>(n(), 0.0f), std::vector<double>(c(), 0.0),
                std::vector<double>(m(), 0.0)};
      for (const auto& name : patterns[id % patterns.size()]) {
        e.touch[sensor(name)] = static_cast<float>(0.1 + 0.8 * uniform());
      }
      for (std::size_t j = 0; j < 4; ++j) e.context[j] = uniform() - 0.5;
      for (std::size_t j = 0; j < m(); ++j) e.change[j] = uniform() - 0.5;
      ASSERT_TRUE(set.add(e));
      all.push_back(e);
    }
  }
};

Prediction predict(const ExampleSet& set, Kernel kernel, const std::vector<float>& t,
                   const std::vector<double>& ctx, int k = 3) {
  Prediction p;
  auto r = set.predict(kernel, t, ctx, p, k);
  EXPECT_TRUE(r.has_value()) << r.error().message;
  return p;
}

TEST_F(KernelTest, PressingTwiceAsHardMovesExactlyTwiceAsFar) {
  ExampleSet set = make_set();
  ASSERT_TRUE(set.add({1, touch({{"s83.chin", 0.4f}}), context(), change({{"m01.neckP", 0.2}})}));
  // Unrelated examples elsewhere, so the scales are not all trivial.
  ASSERT_TRUE(set.add({2, touch({{"s64.lForearmF", 0.7f}}), context({{"m18.lElbow", 1.0}}),
                       change({{"m18.lElbow", 0.3}})}));
  ASSERT_TRUE(set.add({3, touch({{"s06.lShinF", 0.2f}, {"s07.lCalf", 0.1f}}), context(),
                       change({{"m07.lKnee", 0.5}})}));
  const auto ctx = context({{"m18.lElbow", 0.3}});
  const Prediction once = predict(set, Kernel::kTbt, touch({{"s83.chin", 0.3f}}), ctx);
  const Prediction twice = predict(set, Kernel::kTbt, touch({{"s83.chin", 0.6f}}), ctx);
  ASSERT_GT(once.change[motor("m01.neckP")], 0.0);
  for (std::size_t j = 0; j < m(); ++j) {
    EXPECT_NEAR(twice.change[j], 2.0 * once.change[j], 1e-15) << "motor " << j;
  }
  // Same context as taught, same pressure: exactly the taught change.
  const Prediction same = predict(set, Kernel::kTbt, touch({{"s83.chin", 0.4f}}), context());
  EXPECT_DOUBLE_EQ(same.change[motor("m01.neckP")], 0.2);
}

TEST_F(KernelTest, ExamplesWhoseContextDiffersMoreCountLess) {
  ExampleSet set = make_set();
  const auto t = touch({{"s01.lHipF", 0.5f}});
  ASSERT_TRUE(set.add({1, t, context({{"m07.lKnee", 0.0}}), change({{"m06.lHipP", -0.1}})}));
  ASSERT_TRUE(set.add({2, t, context({{"m07.lKnee", 0.5}}), change({{"m06.lHipP", -0.1}})}));
  ASSERT_TRUE(set.add({3, t, context({{"m07.lKnee", 1.5}}), change({{"m06.lHipP", -0.1}})}));
  const Prediction p = predict(set, Kernel::kTbt, t, context({{"m07.lKnee", 0.1}}));
  ASSERT_EQ(p.contributions.size(), 3u);
  // Heaviest first, and the ordering is that of the context distance.
  EXPECT_EQ(p.contributions[0].id, 1u);
  EXPECT_EQ(p.contributions[1].id, 2u);
  EXPECT_EQ(p.contributions[2].id, 3u);
  EXPECT_GT(p.contributions[0].weight, p.contributions[1].weight);
  EXPECT_GT(p.contributions[1].weight, p.contributions[2].weight);
}

TEST_F(KernelTest, AnExampleUsingASensorNotPressedNowContributesNothing) {
  // Sitting, legs forward: toe and heel pressed together taught "bend the knee"; the toe alone
  // taught "point the foot". Pressing the toe alone must not move the knee.
  ExampleSet set = make_set();
  const auto sitting = context({{"m06.lHipP", -1.5}, {"m12.rHipP", -1.5}});
  ASSERT_TRUE(set.add({1, touch({{"s10.lToeIn", 0.5f}, {"s16.lHeelIn", 0.5f}}), sitting,
                       change({{"m07.lKnee", 0.6}, {"m06.lHipP", -0.3}})}));
  ASSERT_TRUE(set.add({2, touch({{"s10.lToeIn", 0.5f}}), sitting, change({{"m08.lAnkP", 0.3}})}));
  const Prediction toe = predict(set, Kernel::kTbt, touch({{"s10.lToeIn", 0.5f}}), sitting);
  EXPECT_EQ(toe.change[motor("m07.lKnee")], 0.0);
  EXPECT_EQ(toe.change[motor("m06.lHipP")], 0.0);
  EXPECT_GT(toe.change[motor("m08.lAnkP")], 0.0);
  ASSERT_EQ(toe.contributions.size(), 1u);
  EXPECT_EQ(toe.contributions[0].id, 2u);
  // Toe and heel together do use the first example.
  const Prediction both =
      predict(set, Kernel::kTbt, touch({{"s10.lToeIn", 0.5f}, {"s16.lHeelIn", 0.5f}}), sitting);
  EXPECT_GT(both.change[motor("m07.lKnee")], 0.0);
  // The naive kernel has no such rule: the knee moves on a toe-only press.
  const Prediction naive = predict(set, Kernel::kNaive, touch({{"s10.lToeIn", 0.5f}}), sitting);
  EXPECT_GT(naive.change[motor("m07.lKnee")], 0.0);
}

TEST_F(KernelTest, TaughtInstructionsSuperpose) {
  ExampleSet set = make_set();
  ASSERT_TRUE(set.add({1, touch({{"s83.chin", 0.5f}}), context(), change({{"m01.neckP", 0.3}})}));
  ASSERT_TRUE(set.add({2, touch({{"s85.rCheek", 0.5f}}), context(), change({{"m00.neckY", 0.4}})}));
  const Prediction chin = predict(set, Kernel::kTbt, touch({{"s83.chin", 0.5f}}), context());
  EXPECT_DOUBLE_EQ(chin.change[motor("m01.neckP")], 0.3);
  EXPECT_EQ(chin.change[motor("m00.neckY")], 0.0);
  const Prediction both =
      predict(set, Kernel::kTbt, touch({{"s83.chin", 0.5f}, {"s85.rCheek", 0.5f}}), context());
  const double pitch = both.change[motor("m01.neckP")];
  const double yaw = both.change[motor("m00.neckY")];
  EXPECT_GT(pitch, 0.0);  // looks down
  EXPECT_GT(yaw, 0.0);    // turns left
  // Each instruction keeps its proportion: the unmatched other press attenuates both alike.
  EXPECT_NEAR(pitch / 0.3, yaw / 0.4, 1e-12);
  for (std::size_t j = 0; j < m(); ++j) {
    if (j != motor("m01.neckP") && j != motor("m00.neckY")) {
      EXPECT_EQ(both.change[j], 0.0);
    }
  }
  // By the formula: sigma of each sensor over {0.5, 0} is 0.25, so the other press adds
  // (0.5 / 0.25)^2 = 4 to the squared distance and each weight is 1 / (1 + 2).
  EXPECT_NEAR(pitch, 0.3 / 3.0, 1e-12);
}

TEST_F(KernelTest, TheSamePressMeansWhatItWasTaughtInItsContext) {
  ExampleSet set = make_set();
  const auto standing = context();
  const auto squatting = context({{"m06.lHipP", -1.0},
                                  {"m07.lKnee", 2.0},
                                  {"m08.lAnkP", -1.0},
                                  {"m12.rHipP", -1.0},
                                  {"m13.rKnee", 2.0},
                                  {"m14.rAnkP", -1.0}});
  const auto thigh = touch({{"s02.lThighF", 0.5f}});
  ASSERT_TRUE(set.add({1, thigh, standing, change({{"m06.lHipP", 0.4}})}));  // leg back
  ASSERT_TRUE(set.add(
      {2, thigh, squatting, change({{"m07.lKnee", 0.5}, {"m13.rKnee", 0.5}})}));  // bend the knees
  const Prediction s = predict(set, Kernel::kTbt, thigh, standing);
  // "Mostly": the own meaning enters at least four times as strongly as the other.
  EXPECT_GT(s.change[motor("m06.lHipP")] / 0.4, 4.0 * s.change[motor("m07.lKnee")] / 0.5);
  EXPECT_DOUBLE_EQ(s.contributions[0].weight, 1.0);
  EXPECT_EQ(s.contributions[0].id, 1u);
  const Prediction q = predict(set, Kernel::kTbt, thigh, squatting);
  EXPECT_EQ(q.contributions[0].id, 2u);
  EXPECT_GT(q.change[motor("m07.lKnee")] / 0.5, 4.0 * q.change[motor("m06.lHipP")] / 0.4);
  // Six context components differ by two standard deviations each: the other meaning enters
  // with weight 1 / (1 + sqrt(6 * 4)).
  EXPECT_NEAR(q.contributions[1].weight, 1.0 / (1.0 + std::sqrt(24.0)), 1e-12);
}

TEST_F(KernelTest, AnEmptyDatabasePredictsNoChange) {
  const ExampleSet set = make_set();
  for (Kernel k : {Kernel::kTbt, Kernel::kNaive, Kernel::kKnn}) {
    const Prediction p = predict(set, k, touch({{"s83.chin", 0.5f}}), context());
    ASSERT_EQ(p.change.size(), m());
    for (double v : p.change) EXPECT_EQ(v, 0.0);
    EXPECT_TRUE(p.contributions.empty());
  }
  EXPECT_EQ(set.touch_scale(0), 1.0);
  EXPECT_EQ(set.context_scale(0), 1.0);
  EXPECT_EQ(set.size(), 0u);
}

TEST_F(KernelTest, OneExampleReproducesItself) {
  ExampleSet set = make_set();
  const auto t = touch({{"s60.lUpArmF", 0.3f}, {"s61.lUpArmB", 0.2f}});
  const auto ctx = context({{"m16.lShP", -0.5}});
  const auto ch = change({{"m16.lShP", -0.2}, {"m17.lShR", 0.1}});
  ASSERT_TRUE(set.add({7, t, ctx, ch}));
  for (Kernel k : {Kernel::kTbt, Kernel::kNaive, Kernel::kKnn}) {
    const Prediction p = predict(set, k, t, ctx);
    for (std::size_t j = 0; j < m(); ++j) EXPECT_DOUBLE_EQ(p.change[j], ch[j]);
    ASSERT_EQ(p.contributions.size(), 1u);
    EXPECT_EQ(p.contributions[0].id, 7u);
    EXPECT_DOUBLE_EQ(p.contributions[0].weight, 1.0);
  }
}

TEST_F(KernelTest, ZeroSpreadComponentsGiveFiniteResults) {
  ExampleSet set = make_set();
  // Same context everywhere, and the same pressure on a sensor pressed in every example.
  const auto ctx = context({{"m07.lKnee", 0.7}});
  ASSERT_TRUE(set.add({1, touch({{"s40.belly", 0.5f}}), ctx, change({{"m03.waistP", 0.2}})}));
  ASSERT_TRUE(set.add({2, touch({{"s40.belly", 0.5f}}), ctx, change({{"m03.waistP", 0.4}})}));
  EXPECT_EQ(set.context_scale(motor("m07.lKnee")), 1.0);
  EXPECT_EQ(set.context_scale(0), 1.0);
  EXPECT_EQ(set.touch_scale(sensor("s40.belly")), 1.0);
  for (Kernel k : {Kernel::kTbt, Kernel::kNaive, Kernel::kKnn}) {
    const Prediction p = predict(set, k, touch({{"s40.belly", 0.5f}}), context());
    for (double v : p.change) EXPECT_TRUE(std::isfinite(v));
    for (const Contribution& c : p.contributions) EXPECT_TRUE(std::isfinite(c.weight));
  }
  // Population standard deviation: values {0, 4} have sigma 2, {0, 4, 2} sqrt(8/3),
  // {0.25, 0.75, 0.5} sqrt(1/24).
  ExampleSet spread(2, 1, 1);
  ASSERT_TRUE(spread.add({1, {0.25f, 0.0f}, {0.0}, {0.0}}));
  ASSERT_TRUE(spread.add({2, {0.75f, 0.0f}, {4.0}, {0.0}}));
  EXPECT_DOUBLE_EQ(spread.context_scale(0), 2.0);
  ASSERT_TRUE(spread.add({3, {0.5f, 1.0f}, {2.0}, {0.0}}));
  EXPECT_NEAR(spread.touch_scale(0), std::sqrt(1.0 / 24.0), 1e-15);
  EXPECT_NEAR(spread.context_scale(0), std::sqrt(8.0 / 3.0), 1e-15);
  EXPECT_NEAR(spread.touch_scale(1), std::sqrt(2.0 / 9.0), 1e-15);
}

TEST_F(KernelTest, BadExamplesAreRejectedAndChangeNothing) {
  ExampleSet set = make_set();
  ASSERT_TRUE(set.add({1, touch({{"s83.chin", 0.5f}}), context(), change({{"m01.neckP", 0.3}})}));
  const double scale_before = set.touch_scale(sensor("s83.chin"));
  auto bad_touch_length = touch({{"s83.chin", 0.5f}});
  bad_touch_length.pop_back();
  auto bad_context_length = context();
  bad_context_length.push_back(0.0);
  auto nan_touch = touch({{"s83.chin", 0.5f}});
  nan_touch[3] = std::numeric_limits<float>::quiet_NaN();
  auto nan_context = context();
  nan_context[2] = std::numeric_limits<double>::infinity();
  auto nan_change = change({{"m01.neckP", 0.3}});
  nan_change[0] = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Example> rejected = {
      {2, bad_touch_length, context(), change({})},
      {3, touch({{"s83.chin", 0.5f}}), bad_context_length, change({})},
      {4, touch({{"s83.chin", 0.5f}}), context(), std::vector<double>(m() + 1, 0.0)},
      {5, nan_touch, context(), change({})},
      {6, touch({{"s83.chin", 0.5f}}), nan_context, change({})},
      {7, touch({{"s83.chin", 0.5f}}), context(), nan_change},
      {8, touch({{"s83.chin", 0.5f}, {"s84.lCheek", -0.1f}}), context(), change({})},
      {9, touch({}), context(), change({})},
      {1, touch({{"s85.rCheek", 0.5f}}), context(), change({{"m00.neckY", 0.3}})},
  };
  for (const Example& e : rejected) {
    auto r = set.add(e);
    EXPECT_FALSE(r.has_value()) << "example " << e.id;
    if (!r) {
      EXPECT_FALSE(r.error().message.empty());
    }
  }
  EXPECT_EQ(set.size(), 1u);
  EXPECT_EQ(set.touch_scale(sensor("s83.chin")), scale_before);
  const auto kept = set.get(1);
  ASSERT_TRUE(kept.has_value());
  EXPECT_EQ(kept->change[motor("m01.neckP")], 0.3);
  EXPECT_EQ(kept->touch[sensor("s85.rCheek")], 0.0f);
  EXPECT_FALSE(set.get(2).has_value());
  // The duplicate's sensor found nothing.
  const Prediction p = predict(set, Kernel::kTbt, touch({{"s85.rCheek", 0.5f}}), context());
  EXPECT_TRUE(p.contributions.empty());
}

TEST_F(KernelTest, BadQueriesAreRejected) {
  ExampleSet set = make_set();
  ASSERT_TRUE(set.add({1, touch({{"s83.chin", 0.5f}}), context(), change({{"m01.neckP", 0.3}})}));
  Prediction p;
  auto short_touch = touch({{"s83.chin", 0.5f}});
  short_touch.pop_back();
  EXPECT_FALSE(set.predict(Kernel::kTbt, short_touch, context(), p));
  EXPECT_FALSE(set.predict(Kernel::kTbt, touch({{"s83.chin", 0.5f}}), std::vector<double>(3), p));
  EXPECT_FALSE(set.predict(Kernel::kTbt, touch({{"s83.chin", -0.5f}}), context(), p));
  auto nan_touch = touch({{"s83.chin", 0.5f}});
  nan_touch[0] = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(set.predict(Kernel::kTbt, nan_touch, context(), p));
  auto nan_context = context();
  nan_context[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(set.predict(Kernel::kNaive, touch({{"s83.chin", 0.5f}}), nan_context, p));
  EXPECT_FALSE(set.predict(Kernel::kKnn, touch({{"s83.chin", 0.5f}}), context(), p, 0));
  // Nothing pressed is a valid query: the TbT kernel finds nothing.
  EXPECT_TRUE(set.predict(Kernel::kTbt, touch({}), context(), p));
  EXPECT_TRUE(p.contributions.empty());
}

// A hand-computed two-sensor, one-context, one-motor case for the baselines.
// Examples: A t=(1,0) c=0 M=1; B t=(0,1) c=2 M=10. Touch sigmas over {1,0}: 0.5; context: 1.
// Query t=(1,0) c=0 (normalised (2,0,0)): A at distance 0, B at sqrt(4 + 4 + 4) = sqrt(12).
TEST_F(KernelTest, NaiveKernelByHand) {
  ExampleSet set(2, 1, 1);
  ASSERT_TRUE(set.add({10, {1.0f, 0.0f}, {0.0}, {1.0}}));
  ASSERT_TRUE(set.add({20, {0.0f, 1.0f}, {2.0}, {10.0}}));
  EXPECT_DOUBLE_EQ(set.touch_scale(0), 0.5);
  EXPECT_DOUBLE_EQ(set.context_scale(0), 1.0);
  Prediction p;
  ASSERT_TRUE(set.predict(Kernel::kNaive, std::vector<float>{1.0f, 0.0f}, std::vector{0.0}, p));
  const double wb = 1.0 / (1.0 + std::sqrt(12.0));
  EXPECT_NEAR(p.change[0], 1.0 + 10.0 * wb, 1e-12);  // not normalised by the weights' sum
  ASSERT_EQ(p.contributions.size(), 2u);
  EXPECT_EQ(p.contributions[0].id, 10u);
  EXPECT_DOUBLE_EQ(p.contributions[0].weight, 1.0);
  EXPECT_EQ(p.contributions[1].id, 20u);
  EXPECT_NEAR(p.contributions[1].weight, wb, 1e-12);
  // The TbT kernel drops B (sensor 1 not pressed) and keeps A at weight 1.
  ASSERT_TRUE(set.predict(Kernel::kTbt, std::vector<float>{1.0f, 0.0f}, std::vector{0.0}, p));
  EXPECT_DOUBLE_EQ(p.change[0], 1.0);
  ASSERT_EQ(p.contributions.size(), 1u);
}

TEST_F(KernelTest, KnnAveragesTheNearestByHand) {
  ExampleSet set(1, 1, 1);
  // Touch all 1 (sigma 0 -> 1); contexts 0, 1, 2, 5 (mean 2, sigma sqrt(3.5)).
  ASSERT_TRUE(set.add({1, {1.0f}, {0.0}, {1.0}}));
  ASSERT_TRUE(set.add({2, {1.0f}, {1.0}, {2.0}}));
  ASSERT_TRUE(set.add({3, {1.0f}, {2.0}, {4.0}}));
  ASSERT_TRUE(set.add({4, {1.0f}, {5.0}, {8.0}}));
  EXPECT_NEAR(set.context_scale(0), std::sqrt(3.5), 1e-15);
  Prediction p;
  ASSERT_TRUE(set.predict(Kernel::kKnn, std::vector<float>{1.0f}, std::vector{1.9}, p, 2));
  EXPECT_NEAR(p.change[0], (4.0 + 2.0) / 2.0, 1e-15);
  ASSERT_EQ(p.contributions.size(), 2u);
  EXPECT_EQ(p.contributions[0].id, 3u);  // nearest first
  EXPECT_EQ(p.contributions[1].id, 2u);
  EXPECT_EQ(p.contributions[0].weight, 0.5);
  EXPECT_EQ(p.contributions[1].weight, 0.5);
  // k larger than the database: all of them.
  ASSERT_TRUE(set.predict(Kernel::kKnn, std::vector<float>{1.0f}, std::vector{1.9}, p, 10));
  EXPECT_NEAR(p.change[0], 15.0 / 4.0, 1e-15);
  EXPECT_EQ(p.contributions.size(), 4u);
  EXPECT_EQ(p.contributions[3].id, 4u);
  EXPECT_EQ(p.contributions[3].weight, 0.25);
}

TEST_F(KernelTest, ContributionsNameEachUsedExampleWithItsWeight) {
  ExampleSet set(3, 1, 2);
  // sigma of sensor 0 over {0.5, 0.5, 0}: sqrt(1/18); sensor 1 over {0, 0.5, 0}: sqrt(1/18).
  ASSERT_TRUE(set.add({100, {0.5f, 0.0f, 0.0f}, {0.0}, {1.0, 0.0}}));
  ASSERT_TRUE(set.add({200, {0.5f, 0.5f, 0.0f}, {0.0}, {0.0, 1.0}}));
  ASSERT_TRUE(set.add({300, {0.0f, 0.0f, 0.5f}, {0.0}, {5.0, 5.0}}));
  Prediction p;
  ASSERT_TRUE(set.predict(Kernel::kTbt, std::vector<float>{1.0f, 0.5f, 0.0f}, std::vector{0.0}, p));
  ASSERT_EQ(p.contributions.size(), 2u);
  // 200: ratios 2 * 1, nothing unmatched -> 2. 100: ratio 2, sensor 1 unmatched:
  // (0.5 / sqrt(1/18))^2 = 4.5 -> 2 / (1 + sqrt(4.5)).
  const double w100 = 2.0 / (1.0 + std::sqrt(4.5));
  EXPECT_EQ(p.contributions[0].id, 200u);
  EXPECT_NEAR(p.contributions[0].weight, 2.0, 1e-12);
  EXPECT_EQ(p.contributions[1].id, 100u);
  EXPECT_NEAR(p.contributions[1].weight, w100, 1e-12);
  EXPECT_NEAR(p.change[0], w100, 1e-12);
  EXPECT_NEAR(p.change[1], 2.0, 1e-12);
}

TEST_F(KernelTest, ExcludeLeavesOneExampleOut) {
  ExampleSet set(1, 1, 1);
  ASSERT_TRUE(set.add({1, {1.0f}, {0.0}, {1.0}}));
  ASSERT_TRUE(set.add({2, {1.0f}, {0.0}, {2.0}}));
  for (Kernel k : {Kernel::kTbt, Kernel::kNaive, Kernel::kKnn}) {
    Prediction p;
    ASSERT_TRUE(set.predict(k, std::vector<float>{1.0f}, std::vector{0.0}, p, 1, 2));
    ASSERT_EQ(p.contributions.size(), 1u);
    EXPECT_EQ(p.contributions[0].id, 1u);
    EXPECT_DOUBLE_EQ(p.change[0], 1.0);
    // An id that is not there excludes nothing.
    ASSERT_TRUE(set.predict(k, std::vector<float>{1.0f}, std::vector{0.0}, p, 2, 99));
    EXPECT_EQ(p.contributions.size(), 2u);
  }
}

TEST_F(KernelTest, SetChangeReplacesTheStoredChange) {
  ExampleSet set(1, 1, 2);
  ASSERT_TRUE(set.add({5, {1.0f}, {0.0}, {1.0, 2.0}}));
  ASSERT_TRUE(set.set_change(5, std::vector{3.0, 4.0}));
  EXPECT_FALSE(set.set_change(6, std::vector{3.0, 4.0}));
  EXPECT_FALSE(set.set_change(5, std::vector{3.0}));
  EXPECT_FALSE(set.set_change(5, std::vector{3.0, std::nan("")}));
  Prediction p;
  ASSERT_TRUE(set.predict(Kernel::kTbt, std::vector<float>{1.0f}, std::vector{0.0}, p));
  EXPECT_EQ(p.change, (std::vector{3.0, 4.0}));
  EXPECT_EQ(set.get(5)->change, (std::vector{3.0, 4.0}));
}

TEST_F(KernelTest, GetAndClearRoundTrip) {
  ExampleSet set = make_set();
  const Example e{42, touch({{"s00.lHipB", 0.25f}, {"s89.nape", 0.125f}}),
                  context({{"m21.rElbow", 1.25}}), change({{"m00.neckY", -0.5}})};
  ASSERT_TRUE(set.add(e));
  const auto back = set.get(42);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->touch, e.touch);
  EXPECT_EQ(back->context, e.context);
  EXPECT_EQ(back->change, e.change);
  EXPECT_GT(set.bytes_per_example(), 0.0);
  set.clear();
  EXPECT_EQ(set.size(), 0u);
  EXPECT_FALSE(set.get(42).has_value());
  EXPECT_EQ(set.touch_scale(0), 1.0);
  ASSERT_TRUE(set.add(e));  // the id is free again
  EXPECT_EQ(set.size(), 1u);
}

TEST_F(KernelTest, ManyExamplesMatchABruteForceEvaluation) {
  // Many examples (the id table grows, buckets fill) against the formula written out densely.
  constexpr std::size_t kSensors = 70;  // two mask words
  constexpr std::size_t kContext = 3;
  ExampleSet set(kSensors, kContext, 2);
  std::vector<Example> all;
  std::uint64_t state = 12345;
  const auto next = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  for (std::uint64_t id = 0; id < 500; ++id) {
    Example e{id * 7 + 3,
              std::vector<float>(kSensors, 0.0f),
              std::vector<double>(kContext),
              {next(), next()}};
    const auto first = static_cast<std::size_t>(next() * (kSensors - 3));
    for (std::size_t s = first; s < first + 3; ++s) {
      if (next() < 0.6 || s == first) e.touch[s] = static_cast<float>(0.1 + next());
    }
    for (double& v : e.context) v = next();
    ASSERT_TRUE(set.add(e));
    all.push_back(e);
  }
  std::vector<float> q(kSensors, 0.0f);
  for (std::size_t s = 60; s < 66; ++s) q[s] = static_cast<float>(0.2 + next());
  q[10] = 0.5f;
  const std::vector<double> qc = {0.3, 0.6, 0.1};
  Prediction p;
  ASSERT_TRUE(set.predict(Kernel::kTbt, q, qc, p));
  std::vector<double> expect(2, 0.0);
  std::size_t used = 0;
  for (const Example& e : all) {
    bool subset = true;
    double ratio = 1.0, d2 = 0.0;
    for (std::size_t s = 0; s < kSensors; ++s) {
      if (e.touch[s] > 0.0f && !(q[s] > 0.0f)) subset = false;
      if (e.touch[s] > 0.0f) {
        ratio *= static_cast<double>(q[s]) / e.touch[s];
      } else {
        const double v = q[s] / set.touch_scale(s);
        d2 += v * v;
      }
    }
    if (!subset) continue;
    for (std::size_t j = 0; j < kContext; ++j) {
      const double v = (qc[j] - e.context[j]) / set.context_scale(j);
      d2 += v * v;
    }
    const double w = ratio / (1.0 + std::sqrt(d2));
    expect[0] += w * e.change[0];
    expect[1] += w * e.change[1];
    ++used;
  }
  ASSERT_GT(used, 3u);
  EXPECT_EQ(p.contributions.size(), used);
  // And the naive kernel, over every example, against its formula.
  Prediction naive;
  ASSERT_TRUE(set.predict(Kernel::kNaive, q, qc, naive));
  ASSERT_EQ(naive.contributions.size(), all.size());
  double naive0 = 0.0;
  for (const Example& e : all) {
    double d2 = 0.0;
    for (std::size_t s = 0; s < kSensors; ++s) {
      const double v = (static_cast<double>(q[s]) - e.touch[s]) / set.touch_scale(s);
      d2 += v * v;
    }
    for (std::size_t j = 0; j < kContext; ++j) {
      const double v = (qc[j] - e.context[j]) / set.context_scale(j);
      d2 += v * v;
    }
    naive0 += e.change[0] / (1.0 + std::sqrt(d2));
  }
  EXPECT_NEAR(naive.change[0], naive0, 1e-9 * (1.0 + std::abs(naive0)));
  EXPECT_NEAR(p.change[0], expect[0], 1e-9 * (1.0 + std::abs(expect[0])));
  EXPECT_NEAR(p.change[1], expect[1], 1e-9 * (1.0 + std::abs(expect[1])));
  for (std::size_t i = 1; i < p.contributions.size(); ++i) {
    EXPECT_GE(p.contributions[i - 1].weight, p.contributions[i].weight);
  }
  for (const Example& e : all) ASSERT_TRUE(set.get(e.id).has_value());
}

TEST_F(KernelTest, ManyContributionsAreSortedHeaviestFirstWithTiesById) {
  // Enough contributions for the linear-time sort, with exact ties (identical examples).
  ExampleSet set(4, 2, 1);
  std::uint64_t state = 99;
  const auto next = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  for (std::uint64_t k = 0; k < 334; ++k) {
    const std::uint64_t id = 1000 - 3 * k;  // descending: insertion order is not id order
    const bool twin = id % 4 == 0;          // these share one input: equal weights
    const std::vector<float> t = {twin ? 0.5f : static_cast<float>(0.1 + next()), 0.0f,
                                  twin ? 0.0f : static_cast<float>(next()), 0.0f};
    const std::vector<double> ctx = {twin ? 0.25 : next(), twin ? 0.75 : next()};
    ASSERT_TRUE(set.add({id, t, ctx, {next()}}));
  }
  for (Kernel k : {Kernel::kNaive, Kernel::kTbt}) {
    Prediction p;
    ASSERT_TRUE(
        set.predict(k, std::vector<float>{0.6f, 0.0f, 0.4f, 0.0f}, std::vector{0.3, 0.6}, p));
    ASSERT_GT(p.contributions.size(), 200u);
    std::size_t ties = 0;
    for (std::size_t i = 1; i < p.contributions.size(); ++i) {
      const Contribution& a = p.contributions[i - 1];
      const Contribution& b = p.contributions[i];
      ASSERT_GE(a.weight, b.weight) << i;
      if (a.weight == b.weight) {
        ASSERT_LT(a.id, b.id) << i;
        ++ties;
      }
    }
    EXPECT_GT(ties, 50u);
  }
}

TEST_F(KernelTest, ExtremeIntensitiesKeepTheRatioExact) {
  // Twelve sensors pressed at 1e-30: the product of the intensities underflows a double, but
  // the ratio of the products is just 2^12.
  ExampleSet set(12, 1, 1);
  ASSERT_TRUE(set.add({1, std::vector<float>(12, 1e-30f), {0.0}, {0.001}}));
  Prediction p;
  ASSERT_TRUE(set.predict(Kernel::kTbt, std::vector<float>(12, 2e-30f), std::vector{0.0}, p));
  ASSERT_EQ(p.contributions.size(), 1u);
  EXPECT_NEAR(p.contributions[0].weight, 4096.0, 1e-9);
  EXPECT_NEAR(p.change[0], 4.096, 1e-12);
}

TEST_F(KernelTest, AQueryAllocatesNothingOnceGrown) {
  // The same Prediction reused: its buffers keep their addresses (no reallocation).
  ExampleSet set = make_set();
  ASSERT_TRUE(set.add({1, touch({{"s83.chin", 0.5f}}), context(), change({{"m01.neckP", 0.3}})}));
  ASSERT_TRUE(set.add({2, touch({{"s83.chin", 0.2f}}), context(), change({{"m01.neckP", 0.1}})}));
  Prediction p;
  ASSERT_TRUE(set.predict(Kernel::kNaive, touch({{"s83.chin", 0.5f}}), context(), p));
  const double* change = p.change.data();
  const Contribution* contributions = p.contributions.data();
  for (Kernel k :
       {Kernel::kTbt, Kernel::kTbtNormalised, Kernel::kTbtAverage, Kernel::kNaive, Kernel::kKnn}) {
    ASSERT_TRUE(set.predict(k, touch({{"s83.chin", 0.4f}}), context(), p, 2));
    EXPECT_EQ(p.change.data(), change);
    EXPECT_EQ(p.contributions.data(), contributions);
  }
}

// is_pattern: the pressed set exactly, whatever the intensities; a part or a superset of a taught
// pattern is not one, nor a touch of the wrong length.
TEST_F(KernelTest, IsPatternNamesExactlyTheTaughtPressedSets) {
  ExampleSet set = make_set();
  EXPECT_FALSE(set.is_pattern(touch({{"s83.chin", 0.5f}}))) << "nothing taught";
  ASSERT_TRUE(set.add({1, touch({{"s83.chin", 0.5f}, {"s61.lUpArmB", 0.3f}}), context(),
                       change({{"m01.neckP", 0.3}})}));
  ASSERT_TRUE(
      set.add({2, touch({{"s16.lHeelIn", 0.5f}}), context(), change({{"m08.lAnkP", 0.1}})}));
  EXPECT_TRUE(set.is_pattern(touch({{"s83.chin", 0.1f}, {"s61.lUpArmB", 0.9f}})));
  EXPECT_TRUE(set.is_pattern(touch({{"s16.lHeelIn", 0.2f}})));
  EXPECT_FALSE(set.is_pattern(touch({{"s83.chin", 0.5f}})));
  EXPECT_FALSE(set.is_pattern(touch({{"s61.lUpArmB", 0.5f}})));
  EXPECT_FALSE(
      set.is_pattern(touch({{"s83.chin", 0.5f}, {"s61.lUpArmB", 0.3f}, {"s16.lHeelIn", 0.5f}})));
  EXPECT_FALSE(set.is_pattern(touch({})));
  EXPECT_FALSE(set.is_pattern(std::vector<float>(n() + 1, 0.5f)));
}

// The normalised TbT kernel: a taught touch keeps (up to twice) more of its size in an unfamiliar
// posture, where the papers' kernel lets it fade by 1 / (1 + d); within one pattern nearer
// contexts still count more.
TEST_F(KernelTest, NormalisedKernelKeepsMoreOfATouchsSizeFarFromItsContext) {
  ExampleSet set = make_set();
  const auto t = touch({{"s83.chin", 0.5f}});
  ASSERT_TRUE(set.add({1, t, context(), change({{"m01.neckP", 0.3}})}));
  // A second, unrelated example so that the knee has a spread (0.5 rad).
  ASSERT_TRUE(set.add({2, touch({{"s06.lShinF", 0.3f}}), context({{"m07.lKnee", 1.0}}),
                       change({{"m07.lKnee", 0.2}})}));
  const auto squatting = context({{"m07.lKnee", 1.0}});  // 2 sigma from the chin's example
  const Prediction plain = predict(set, Kernel::kTbt, t, squatting);
  const Prediction norm = predict(set, Kernel::kTbtNormalised, t, squatting);
  EXPECT_NEAR(plain.change[motor("m01.neckP")], 0.3 / 3.0, 1e-12);
  EXPECT_NEAR(norm.change[motor("m01.neckP")], 2.0 * 0.3 / 3.0, 1e-12);  // scaled up, capped at 2
  // Nearer (1 sigma: weight 1/2), the scaling brings the full size back.
  const Prediction nearer = predict(set, Kernel::kTbtNormalised, t, context({{"m07.lKnee", 0.5}}));
  EXPECT_NEAR(nearer.change[motor("m01.neckP")], 0.3, 1e-12);
  // Pressing harder still moves further, linearly, and the subset rule still holds.
  const Prediction harder =
      predict(set, Kernel::kTbtNormalised, touch({{"s83.chin", 1.0f}}), squatting);
  EXPECT_NEAR(harder.change[motor("m01.neckP")], 2.0 * norm.change[motor("m01.neckP")], 1e-12);
  EXPECT_EQ(norm.change[motor("m07.lKnee")], 0.0);

  // Two examples of the chin at two postures: each dominates near its own, and far from both
  // their mixture keeps more of its size than the papers' faded sum.
  ASSERT_TRUE(set.add({3, t, context({{"m07.lKnee", 1.0}}), change({{"m01.neckP", 0.1}})}));
  const Prediction near1 = predict(set, Kernel::kTbtNormalised, t, context({{"m07.lKnee", 0.1}}));
  const Prediction near3 = predict(set, Kernel::kTbtNormalised, t, context({{"m07.lKnee", 0.9}}));
  EXPECT_GT(near1.change[motor("m01.neckP")], near3.change[motor("m01.neckP")]);
  ASSERT_EQ(near1.contributions.size(), 2u);
  EXPECT_EQ(near1.contributions[0].id, 1u);
  EXPECT_EQ(near3.contributions[0].id, 3u);
  const Prediction far =
      predict(set, Kernel::kTbtNormalised, t, context({{"m07.lKnee", 0.5}, {"m16.lShP", -2.0}}));
  const Prediction far_plain =
      predict(set, Kernel::kTbt, t, context({{"m07.lKnee", 0.5}, {"m16.lShP", -2.0}}));
  const double pitch = far.change[motor("m01.neckP")];
  EXPECT_GT(pitch, far_plain.change[motor("m01.neckP")] * 1.5);
  EXPECT_LT(pitch, 0.3 + 1e-12);
}

TEST_F(KernelTest, NormalisedKernelSuperposesInstructionsAtFullSize) {
  ExampleSet set = make_set();
  ASSERT_TRUE(set.add({1, touch({{"s83.chin", 0.5f}}), context(), change({{"m01.neckP", 0.3}})}));
  ASSERT_TRUE(set.add({2, touch({{"s85.rCheek", 0.5f}}), context(), change({{"m00.neckY", 0.4}})}));
  ASSERT_TRUE(set.add({3, touch({{"s06.lShinF", 0.5f}}), context(), change({{"m07.lKnee", 0.2}})}));
  // Pressed together, each explains the other's pressure: both whole (the papers' kernel gives a
  // third of each, see TaughtInstructionsSuperpose).
  const Prediction both = predict(set, Kernel::kTbtNormalised,
                                  touch({{"s83.chin", 0.5f}, {"s85.rCheek", 0.5f}}), context());
  EXPECT_NEAR(both.change[motor("m01.neckP")], 0.3, 1e-12);
  EXPECT_NEAR(both.change[motor("m00.neckY")], 0.4, 1e-12);
  EXPECT_EQ(both.change[motor("m07.lKnee")], 0.0);
  // Pressure no instruction explains (the forehead, never taught) still attenuates both alike:
  // sigma of the forehead is 1 (zero spread), so 0.5 adds 0.25 to the squared distance.
  const Prediction extra =
      predict(set, Kernel::kTbtNormalised,
              touch({{"s83.chin", 0.5f}, {"s85.rCheek", 0.5f}, {"s82.forehead", 0.5f}}), context());
  EXPECT_NEAR(extra.change[motor("m01.neckP")], 0.3 / 1.5, 1e-12);
  EXPECT_NEAR(extra.change[motor("m00.neckY")], 0.4 / 1.5, 1e-12);
  // A taught combination is an instruction of its own: pressed, it is whole, and its parts keep
  // the papers' attenuation (a third each), so the combination is not mistaken for its parts.
  ASSERT_TRUE(set.add({4, touch({{"s83.chin", 0.5f}, {"s85.rCheek", 0.5f}}), context(),
                       change({{"m02.waistY", 0.2}})}));
  const Prediction combo = predict(set, Kernel::kTbtNormalised,
                                   touch({{"s83.chin", 0.5f}, {"s85.rCheek", 0.5f}}), context());
  EXPECT_NEAR(combo.change[motor("m02.waistY")], 0.2, 1e-12);
  const double part = 1.0 / (1.0 + 0.5 / set.touch_scale(sensor("s85.rCheek")));  // cheek / sigma
  EXPECT_NEAR(combo.change[motor("m01.neckP")], 0.3 * part, 1e-12);
  EXPECT_LT(part, 0.5);
}

TEST_F(KernelTest, NormalisedKernelMatchesABruteForceEvaluation) {
  // Random examples over a few patterns; the kernel against the formula written out.
  ExampleSet set = make_set();
  std::vector<Example> all;
  const std::vector<std::vector<std::string>> patterns = {
      {"s83.chin"}, {"s83.chin", "s85.rCheek"}, {"s85.rCheek"}, {"s06.lShinF"}};
  ASSERT_NO_FATAL_FAILURE(add_random_examples(set, patterns, 12, 12345, all));
  const auto q = touch({{"s83.chin", 0.4f}, {"s85.rCheek", 0.3f}});
  auto ctx = context();
  ctx[0] = 0.7;
  ctx[2] = -0.4;
  std::vector<double> expected(m(), 0.0);
  std::vector<double> kappa_sum(patterns.size(), 0.0);
  std::vector<double> weight(all.size(), 0.0), kappa(all.size(), 0.0);
  for (std::size_t i = 0; i < all.size(); ++i) {
    const Example& e = all[i];
    double ratio = 1.0, unmatched = 0.0, d2 = 0.0;
    bool subset = true;
    for (std::size_t s = 0; s < n(); ++s) {
      const double qs = q[s] / set.touch_scale(s);
      if (e.touch[s] > 0.0f) {
        if (!(q[s] > 0.0f)) subset = false;
        ratio *= static_cast<double>(q[s]) / e.touch[s];
      } else if (q[s] > 0.0f) {
        unmatched += qs * qs;
      }
    }
    if (!subset) continue;
    for (std::size_t j = 0; j < c(); ++j) {
      const double d = (ctx[j] - e.context[j]) / set.context_scale(j);
      d2 += d * d;
    }
    weight[i] = ratio / (1.0 + std::sqrt(d2 + unmatched));
    kappa[i] = 1.0 / (1.0 + std::sqrt(d2));
    kappa_sum[e.id % patterns.size()] += kappa[i];
  }
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (weight[i] == 0.0) continue;  // failed the subset rule
    const double sum = kappa_sum[all[i].id % patterns.size()];
    const double w = sum < 1.0 ? weight[i] / std::max(sum, 0.5) : weight[i];
    for (std::size_t j = 0; j < m(); ++j) expected[j] += w * all[i].change[j];
  }
  const Prediction p = predict(set, Kernel::kTbtNormalised, q, ctx);
  for (std::size_t j = 0; j < m(); ++j) EXPECT_NEAR(p.change[j], expected[j], 1e-12) << j;
  // The shin examples do not pass the subset rule: 9 of the 12 do.
  EXPECT_EQ(p.contributions.size(), 9u);
  // The query is far enough for the scaling to act on every passing pattern.
  for (std::size_t k = 0; k < 3; ++k) EXPECT_LT(kappa_sum[k], 1.0) << k;
}

TEST_F(KernelTest, AContextFloorKeepsABarelyMovedJointFromDominatingTheDistance) {
  ExampleSet set = make_set();
  const auto t = touch({{"s83.chin", 0.5f}});
  ASSERT_TRUE(set.add({1, t, context({{"m01.neckP", 0.0}}), change({{"m01.neckP", 0.3}})}));
  ASSERT_TRUE(set.add({2, t, context({{"m01.neckP", 0.01}}), change({{"m01.neckP", 0.3}})}));
  EXPECT_NEAR(set.context_scale(motor("m01.neckP")), 0.005, 1e-12);
  EXPECT_EQ(set.context_scale(motor("m07.lKnee")), 1.0);  // zero spread counts as 1
  set.set_context_floor(0.1);
  EXPECT_NEAR(set.context_scale(motor("m01.neckP")), 0.1, 1e-12);
  EXPECT_NEAR(set.context_scale(motor("m07.lKnee")), 0.1, 1e-12);  // continuous from 0 on
  set.set_context_floor(0.0);
  EXPECT_NEAR(set.context_scale(motor("m01.neckP")), 0.005, 1e-12);
  EXPECT_THROW(set.set_context_floor(-1.0), std::invalid_argument);
}

// A touch made of more than 64 distinct taught patterns (a near-whole-body press) keeps the
// design's unmatched term: at the taught context the normalised kernel then equals kTbt.
TEST_F(KernelTest, NormalisedKernelKeepsTheDesignsTermForATouchOfVeryManyPatterns) {
  ExampleSet set = make_set();
  const std::vector<std::string> seven = {"s80.headTopF", "s81.headTopB", "s82.forehead",
                                          "s83.chin",     "s84.lCheek",   "s85.rCheek",
                                          "s88.backHead"};
  std::uint64_t id = 1;
  for (unsigned bits = 1; bits < 128 && id <= 70; ++bits) {
    std::vector<float> t(n(), 0.0f);
    for (std::size_t k = 0; k < seven.size(); ++k) {
      if (bits >> k & 1U) t[sensor(seven[k])] = 0.5f;
    }
    std::vector<double> ch(m(), 0.0);
    ch[id % m()] = 0.01 * static_cast<double>(id);
    ASSERT_TRUE(set.add({id++, t, context(), ch}));
  }
  std::vector<float> all(n(), 0.0f);
  for (const auto& name : seven) all[sensor(name)] = 0.5f;
  const Prediction plain = predict(set, Kernel::kTbt, all, context());
  const Prediction norm = predict(set, Kernel::kTbtNormalised, all, context());
  for (std::size_t j = 0; j < m(); ++j) EXPECT_NEAR(norm.change[j], plain.change[j], 1e-12) << j;
  // Two of those sensors whose pair was not taught (bits 5 and 6: pattern 96 > 70): few
  // patterns, each explains the other, and the result differs from the design's.
  const auto two = touch({{"s85.rCheek", 0.5f}, {"s88.backHead", 0.5f}});
  const Prediction plain2 = predict(set, Kernel::kTbt, two, context());
  const Prediction norm2 = predict(set, Kernel::kTbtNormalised, two, context());
  bool differs = false;
  for (std::size_t j = 0; j < m(); ++j)
    differs = differs || std::abs(norm2.change[j] - plain2.change[j]) > 1e-9;
  EXPECT_TRUE(differs);
}

// The averaging kernel (the default): a taught touch means the same in any posture — its
// examples are averaged, not faded — unless it was taught differently elsewhere, where the
// nearest taught posture wins.
TEST_F(KernelTest, AveragingKernelKeepsATouchWholeAnywhereAndTheNearestMeaningWins) {
  ExampleSet set = make_set();
  const auto t = touch({{"s83.chin", 0.5f}});
  ASSERT_TRUE(set.add({1, t, context(), change({{"m01.neckP", 0.3}})}));
  ASSERT_TRUE(set.add({2, touch({{"s06.lShinF", 0.3f}}), context({{"m07.lKnee", 1.0}}),
                       change({{"m07.lKnee", 0.2}})}));
  // Far from the chin's only example (2 sigma on the knee, 4 on the shoulder): whole.
  const auto far = context({{"m07.lKnee", 1.0}, {"m16.lShP", -2.0}});
  EXPECT_NEAR(predict(set, Kernel::kTbtAverage, t, far).change[motor("m01.neckP")], 0.3, 1e-12);
  EXPECT_LT(predict(set, Kernel::kTbt, t, far).change[motor("m01.neckP")], 0.3 / 2.0);
  // Pressure-proportional, and the subset rule holds.
  const Prediction harder = predict(set, Kernel::kTbtAverage, touch({{"s83.chin", 1.0f}}), far);
  EXPECT_NEAR(harder.change[motor("m01.neckP")], 0.6, 1e-12);
  EXPECT_EQ(harder.change[motor("m07.lKnee")], 0.0);

  // Taught again squatting with another meaning (a rise): near each posture its own meaning,
  // almost alone — weights (1 + d)^-8 relative to the nearest.
  ASSERT_TRUE(set.add({3, t, context({{"m07.lKnee", 1.0}}), change({{"m07.lKnee", -0.3}})}));
  const double sigma = set.context_scale(motor("m07.lKnee"));
  const Prediction standing = predict(set, Kernel::kTbtAverage, t, context({{"m07.lKnee", 0.1}}));
  const Prediction squatting = predict(set, Kernel::kTbtAverage, t, context({{"m07.lKnee", 0.9}}));
  const double d1 = 0.1 / sigma, d3 = 0.9 / sigma;  // standing: from example 1, and from 3
  const double w3 = std::pow((1.0 + d1) / (1.0 + d3), 8.0);
  EXPECT_NEAR(standing.change[motor("m01.neckP")], 0.3 / (1.0 + w3), 1e-12);
  EXPECT_NEAR(standing.change[motor("m07.lKnee")], -0.3 * w3 / (1.0 + w3), 1e-12);
  EXPECT_GT(standing.change[motor("m01.neckP")], 0.29);
  EXPECT_LT(squatting.change[motor("m07.lKnee")], -0.29);
  EXPECT_GT(squatting.change[motor("m01.neckP")], 0.0);
  EXPECT_LT(squatting.change[motor("m01.neckP")], 0.01);
  ASSERT_EQ(squatting.contributions.size(), 2u);
  EXPECT_EQ(squatting.contributions[0].id, 3u);
  // Half way: the two meanings at half size each (a blend, never their sum).
  const Prediction half = predict(set, Kernel::kTbtAverage, t, context({{"m07.lKnee", 0.5}}));
  EXPECT_NEAR(half.change[motor("m01.neckP")], 0.15, 1e-12);
  EXPECT_NEAR(half.change[motor("m07.lKnee")], -0.15, 1e-12);
}

// The top of the head squats standing and leans forward squatting (the postural teachers). Taught
// standing twice, once with the arms down and once forward, and squatting once, arms forward:
// squatting with the arms down, the global scales find the arms' difference as large as the
// knee's and answer mostly "squat"; the head's own scales, widened along the shoulder where its
// squat was taught far apart, tell the postures by the knee.
TEST_F(KernelTest, PatternScalesTellAPostureDependentMeaningByTheJointsItDependsOn) {
  ExampleSet set = make_set();
  const auto head = touch({{"s80.headTopF", 0.5f}});
  const auto squat = change({{"m07.lKnee", 0.3}});
  const auto lean = change({{"m03.waistP", 0.15}});
  ASSERT_TRUE(set.add({1, head, context(), squat}));
  ASSERT_TRUE(set.add({2, head, context({{"m07.lKnee", 0.05}, {"m16.lShP", -1.5}}), squat}));
  ASSERT_TRUE(set.add({3, head, context({{"m07.lKnee", 0.6}, {"m16.lShP", -1.5}}), lean}));
  const auto squatting_arms_down = context({{"m07.lKnee", 0.5}});
  const auto standing_arms_forward = context({{"m07.lKnee", 0.05}, {"m16.lShP", -1.4}});
  const std::size_t knee = motor("m07.lKnee");
  const std::size_t waist = motor("m03.waistP");

  const Prediction global = predict(set, Kernel::kTbtAverage, head, squatting_arms_down);
  EXPECT_GT(global.change[knee], 0.15) << "the global scales: mostly the standing meaning";
  EXPECT_LT(global.change[waist], 0.075);

  set.set_pattern_scales(true);
  EXPECT_GT(set.pattern_context_scale(head, motor("m16.lShP")).value(),
            2.0 * set.context_scale(motor("m16.lShP")))
      << "one meaning taught 1.5 rad apart along the shoulder: its scale widens";
  EXPECT_LT(set.pattern_context_scale(head, knee).value(), 1.5 * set.context_scale(knee));
  const Prediction own = predict(set, Kernel::kTbtAverage, head, squatting_arms_down);
  EXPECT_GT(own.change[waist], 0.12) << "squatting: the lean, nearly whole";
  EXPECT_LT(own.change[knee], 0.05);
  const Prediction standing = predict(set, Kernel::kTbtAverage, head, standing_arms_forward);
  EXPECT_GT(standing.change[knee], 0.27) << "standing: still the squat";
  EXPECT_LT(standing.change[waist], 0.02);
  // Only the averaging kernel reads them; off again, the global scales.
  EXPECT_EQ(predict(set, Kernel::kTbt, head, squatting_arms_down).change,
            (set.set_pattern_scales(false),
             predict(set, Kernel::kTbt, head, squatting_arms_down).change));
  EXPECT_EQ(predict(set, Kernel::kTbtAverage, head, squatting_arms_down).change, global.change);
}

// Two examples say nothing about which scale predicts better (one left out, one left): the fit
// keeps the global scales, and a pattern taught one meaning at one posture is unchanged.
TEST_F(KernelTest, PatternScalesNeedThreeExamplesToMoveAwayFromTheGlobalOnes) {
  ExampleSet set = make_set();
  set.set_pattern_scales(true);
  const auto chin = touch({{"s83.chin", 0.5f}});
  ASSERT_TRUE(set.add({1, chin, context(), change({{"m01.neckP", 0.3}})}));
  ASSERT_TRUE(set.add({2, chin, context({{"m16.lShP", -1.5}}), change({{"m01.neckP", 0.3}})}));
  ASSERT_TRUE(set.add({3, touch({{"s06.lShinF", 0.3f}}), context({{"m07.lKnee", 1.0}}),
                       change({{"m07.lKnee", 0.2}})}));
  for (const std::size_t j : {motor("m16.lShP"), motor("m07.lKnee")}) {
    EXPECT_DOUBLE_EQ(set.pattern_context_scale(chin, j).value(), set.context_scale(j));
  }
  EXPECT_FALSE(set.pattern_context_scale(touch({{"s89.nape", 0.5f}}), 0)) << "never taught";
}

TEST_F(KernelTest, AveragingKernelAveragesATouchTaughtTwiceInsteadOfAddingItUp) {
  ExampleSet set = make_set();
  const auto t = touch({{"s83.chin", 0.5f}});
  ASSERT_TRUE(set.add({1, t, context(), change({{"m01.neckP", 0.3}})}));
  ASSERT_TRUE(set.add({2, t, context(), change({{"m01.neckP", 0.2}})}));
  // Same touch, same posture: their mean (kTbt adds them up).
  EXPECT_NEAR(predict(set, Kernel::kTbtAverage, t, context()).change[motor("m01.neckP")], 0.25,
              1e-12);
  EXPECT_NEAR(predict(set, Kernel::kTbt, t, context()).change[motor("m01.neckP")], 0.5, 1e-12);
  // An example taught at a lighter press counts for its pressure: pressed at 0.25 it meant 0.1,
  // i.e. 0.2 at 0.5.
  ASSERT_TRUE(set.add({3, touch({{"s83.chin", 0.25f}}), context(), change({{"m01.neckP", 0.1}})}));
  EXPECT_NEAR(predict(set, Kernel::kTbtAverage, t, context()).change[motor("m01.neckP")],
              (0.3 + 0.2 + 0.2) / 3.0, 1e-12);
}

TEST_F(KernelTest, AveragingKernelReadsATaughtCombinationAsItselfAndScalesItLinearly) {
  ExampleSet set = make_set();
  ASSERT_TRUE(set.add({1, touch({{"s83.chin", 0.5f}}), context(), change({{"m01.neckP", 0.3}})}));
  ASSERT_TRUE(set.add({2, touch({{"s85.rCheek", 0.5f}}), context(), change({{"m00.neckY", 0.4}})}));
  const auto pair = touch({{"s83.chin", 0.5f}, {"s85.rCheek", 0.5f}});
  // Not taught as a pair: both instructions whole.
  const Prediction both = predict(set, Kernel::kTbtAverage, pair, context());
  EXPECT_NEAR(both.change[motor("m01.neckP")], 0.3, 1e-12);
  EXPECT_NEAR(both.change[motor("m00.neckY")], 0.4, 1e-12);
  // Taught as a pair with a meaning of its own: pressed, it means that alone — its parts do not
  // add theirs (kTbtNormalised keeps them at the design's attenuation).
  ASSERT_TRUE(set.add({3, pair, context(), change({{"m02.waistY", 0.2}})}));
  const Prediction combo = predict(set, Kernel::kTbtAverage, pair, context());
  EXPECT_NEAR(combo.change[motor("m02.waistY")], 0.2, 1e-12);
  EXPECT_EQ(combo.change[motor("m01.neckP")], 0.0);
  EXPECT_EQ(combo.change[motor("m00.neckY")], 0.0);
  ASSERT_EQ(combo.contributions.size(), 1u);
  EXPECT_EQ(combo.contributions[0].id, 3u);
  EXPECT_GT(predict(set, Kernel::kTbtNormalised, pair, context()).change[motor("m01.neckP")], 0.0);
  // Both pressed twice as hard: twice the meaning (the geometric mean of the pressure ratios;
  // their product would give four times).
  const auto harder = touch({{"s83.chin", 1.0f}, {"s85.rCheek", 1.0f}});
  EXPECT_NEAR(predict(set, Kernel::kTbtAverage, harder, context()).change[motor("m02.waistY")], 0.4,
              1e-12);
  EXPECT_NEAR(predict(set, Kernel::kTbt, harder, context()).change[motor("m02.waistY")], 0.8,
              1e-12);
  // Absurd intensities whose product overflows a double still average to the right size.
  ExampleSet wide = make_set();
  std::vector<float> tiny(n(), 0.0f), huge(n(), 0.0f);
  for (const char* name : {"s80.headTopF", "s81.headTopB", "s82.forehead", "s83.chin", "s84.lCheek",
                           "s85.rCheek", "s88.backHead"}) {
    tiny[sensor(name)] = 1e-30f;
    huge[sensor(name)] = 2e30f;
  }
  ASSERT_TRUE(wide.add({1, tiny, context(), change({{"m01.neckP", 1e-61}})}));
  const Prediction absurd = predict(wide, Kernel::kTbtAverage, huge, context());
  EXPECT_NEAR(absurd.change[motor("m01.neckP")] / 2e-1, 1.0, 1e-5);  // 2e60 x 1e-61
  // A part pressed alone is still itself.
  EXPECT_NEAR(predict(set, Kernel::kTbtAverage, touch({{"s83.chin", 0.5f}}), context())
                  .change[motor("m01.neckP")],
              0.3, 1e-12);
}

TEST_F(KernelTest, AveragingKernelMatchesABruteForceEvaluation) {
  ExampleSet set = make_set();
  std::vector<Example> all;
  const std::vector<std::vector<std::string>> patterns = {
      {"s83.chin"}, {"s83.chin", "s85.rCheek"}, {"s85.rCheek"}, {"s06.lShinF"}, {"s82.forehead"}};
  ASSERT_NO_FATAL_FAILURE(add_random_examples(set, patterns, 15, 777, all));
  // The chin and the cheek (a taught pair: its parts are left out) and the back of the head,
  // never taught (unmatched pressure for the pair, the only maximal pattern).
  const auto q = touch({{"s83.chin", 0.4f}, {"s85.rCheek", 0.3f}, {"s88.backHead", 0.2f}});
  auto ctx = context();
  ctx[0] = 0.7;
  ctx[2] = -0.4;
  double unexplained = q[sensor("s88.backHead")] / set.touch_scale(sensor("s88.backHead"));
  unexplained *= unexplained;
  std::vector<double> expected(m(), 0.0);
  double nearest = 1e300, sum = 0.0;
  std::vector<double> falloff(all.size(), 0.0);
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].id % patterns.size() != 1) continue;  // only the pair's examples count
    double d2 = 0.0;
    for (std::size_t j = 0; j < c(); ++j) {
      const double d = (ctx[j] - all[i].context[j]) / set.context_scale(j);
      d2 += d * d;
    }
    falloff[i] = 1.0 + std::sqrt(d2);
    nearest = std::min(nearest, falloff[i]);
  }
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (falloff[i] > 0.0) sum += std::pow(nearest / falloff[i], 8.0);
  }
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (!(falloff[i] > 0.0)) continue;
    const Example& e = all[i];
    const double ratio =
        std::sqrt(static_cast<double>(q[sensor("s83.chin")]) / e.touch[sensor("s83.chin")] *
                  static_cast<double>(q[sensor("s85.rCheek")]) / e.touch[sensor("s85.rCheek")]);
    const double w =
        ratio / (1.0 + std::sqrt(unexplained)) * std::pow(nearest / falloff[i], 8.0) / sum;
    for (std::size_t j = 0; j < m(); ++j) expected[j] += w * e.change[j];
  }
  const Prediction p = predict(set, Kernel::kTbtAverage, q, ctx);
  for (std::size_t j = 0; j < m(); ++j) EXPECT_NEAR(p.change[j], expected[j], 1e-12) << j;
  EXPECT_EQ(p.contributions.size(), 3u);  // ids 1, 6, 11
}

}  // namespace
}  // namespace tbt::interp
