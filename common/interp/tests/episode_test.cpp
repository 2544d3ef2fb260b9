#include <gtest/gtest.h>

#include <vector>

#include "tbt/interp/episode.hpp"

namespace tbt::interp {
namespace {

// A skin of 4 sensors; sensor 3 is a sole, loaded all the time.
std::vector<float> frame(float a, float b = 0.0f, float sole = 0.4f) {
  return {a, b, 0.0f, sole};
}

// Most tests start touching at once; the settling period has a test of its own.
EpisodeOptions quick() {
  EpisodeOptions o;
  o.settle = 0.0;
  return o;
}

TEST(Episode, PressThenReleaseGivesOneEpisodeWithItsPeakOverTheBaseline) {
  EpisodeDetector d(4, quick());
  double t = 0.0;
  for (int i = 0; i < 10; ++i, t += 0.01) ASSERT_EQ(*d.update(t, frame(0.0f)), EpisodeEvent::kNone);
  EXPECT_EQ(*d.update(t, frame(0.2f)), EpisodeEvent::kStarted);
  t += 0.01;
  EXPECT_EQ(*d.update(t, frame(0.6f)), EpisodeEvent::kUpdated);
  t += 0.01;
  EXPECT_EQ(*d.update(t, frame(0.3f)), EpisodeEvent::kUpdated);
  EXPECT_TRUE(d.active());
  EXPECT_EQ(d.id(), 1u);
  // Released: the episode ends only after the hold time.
  EpisodeEvent last = EpisodeEvent::kNone;
  int frames = 0;
  for (t += 0.01; frames < 100; t += 0.01, ++frames) {
    last = *d.update(t, frame(0.0f));
    if (last == EpisodeEvent::kEnded) break;
  }
  ASSERT_EQ(last, EpisodeEvent::kEnded);
  EXPECT_NEAR(frames * 0.01, EpisodeOptions{}.hold, 0.015);
  EXPECT_FLOAT_EQ(d.intensity()[0], 0.6f);
  // The always-loaded sole is tared away; untouched sensors stay exactly 0 (the subset rule needs
  // it).
  EXPECT_EQ(d.intensity()[3], 0.0f);
  EXPECT_EQ(d.intensity()[1], 0.0f);
}

TEST(Episode, ARestartedSourceWhoseClockGoesBackStartsAfreshInsteadOfStayingStuck) {
  // A press is open when the simulator (or board) dies; the new one's clock starts again at 0.
  EpisodeDetector d(4, quick());
  double t = 20.0;
  for (int i = 0; i < 5; ++i, t += 0.01) ASSERT_EQ(*d.update(t, frame(0.0f)), EpisodeEvent::kNone);
  ASSERT_EQ(*d.update(t, frame(0.5f)), EpisodeEvent::kStarted);
  const auto id = d.id();
  t = 0.0;
  EXPECT_EQ(*d.update(t, frame(0.0f, 0.0f, 0.7f)), EpisodeEvent::kNone)
      << "re-primed on the new clock";
  EXPECT_FALSE(d.active());
  for (int i = 0; i < 5; ++i)
    ASSERT_EQ(*d.update(t += 0.01, frame(0.0f, 0.0f, 0.7f)), EpisodeEvent::kNone);
  // The next press on the new clock is a new episode, and it ends.
  ASSERT_EQ(*d.update(t += 0.01, frame(0.5f, 0.0f, 0.7f)), EpisodeEvent::kStarted);
  EXPECT_GT(d.id(), id);
  EpisodeEvent last = EpisodeEvent::kNone;
  for (int i = 0; i < 200 && last != EpisodeEvent::kEnded; ++i)
    last = *d.update(t += 0.01, frame(0.0f, 0.0f, 0.7f));
  EXPECT_EQ(last, EpisodeEvent::kEnded);
}

TEST(Episode, AnEpisodeThatNeverEndsIsAbortedWithAReasonAndTheNextTouchWorks) {
  EpisodeOptions o = quick();
  o.max_duration = 2.0;
  EpisodeDetector d(4, o);
  double t = 0.0;
  for (int i = 0; i < 10; ++i, t += 0.01) (void)*d.update(t, frame(0.0f));
  ASSERT_EQ(*d.update(t, frame(0.3f)), EpisodeEvent::kStarted);
  EpisodeEvent last = EpisodeEvent::kUpdated;
  int frames = 0;
  for (t += 0.01; last == EpisodeEvent::kUpdated && frames < 1000; t += 0.01, ++frames) {
    last = *d.update(t, frame(0.3f));  // pressed for good (a limb resting on the skin)
  }
  ASSERT_EQ(last, EpisodeEvent::kAborted);
  EXPECT_NEAR(frames * 0.01, 2.0, 0.03);
  EXPECT_NE(d.end_reason().find("still on after 2 s"), std::string::npos) << d.end_reason();
  EXPECT_FALSE(d.active());
  // Still pressed: that is the baseline now, not a new episode.
  for (int i = 0; i < 100; ++i, t += 0.01) EXPECT_EQ(*d.update(t, frame(0.3f)), EpisodeEvent::kNone);
  // Released, then a new touch starts a new episode, with no reason attached.
  for (int i = 0; i < 200; ++i, t += 0.01) (void)*d.update(t, frame(0.0f));
  EXPECT_EQ(*d.update(t, frame(0.0f, 0.3f)), EpisodeEvent::kStarted);
  EXPECT_EQ(d.id(), 2u);
  EXPECT_TRUE(d.end_reason().empty());
  EXPECT_TRUE(d.abort("the robot fell"));
  EXPECT_EQ(d.end_reason(), "the robot fell");
  EXPECT_FALSE(d.abort("twice"));
}

TEST(Episode, ABriefLiftWithinTheHoldTimeDoesNotSplitTheEpisode) {
  EpisodeDetector d(4, quick());
  ASSERT_TRUE(d.update(0.0, frame(0.0f)));
  EXPECT_EQ(*d.update(0.01, frame(0.3f)), EpisodeEvent::kStarted);
  EXPECT_EQ(*d.update(0.02, frame(0.0f)), EpisodeEvent::kUpdated);
  EXPECT_EQ(*d.update(0.10, frame(0.0f, 0.5f)), EpisodeEvent::kUpdated);
  EXPECT_EQ(d.id(), 1u);
  EXPECT_FLOAT_EQ(d.intensity()[1], 0.5f);
  EXPECT_FLOAT_EQ(d.intensity()[0], 0.3f);
}

TEST(Episode, HysteresisKeepsAPressAliveBetweenTheThresholds) {
  EpisodeDetector d(4, quick());
  ASSERT_TRUE(d.update(0.0, frame(0.0f)));
  EXPECT_EQ(*d.update(0.01, frame(0.2f)), EpisodeEvent::kStarted);
  // 0.04 is below the on-threshold but above the off-threshold: still pressed, for a long time.
  for (double t = 0.02; t < 2.0; t += 0.01)
    ASSERT_EQ(*d.update(t, frame(0.04f)), EpisodeEvent::kUpdated);
  EXPECT_TRUE(d.active());
}

TEST(Episode, IntegralIntensityGrowsWithDuration) {
  EpisodeOptions o = quick();
  o.integral = true;
  auto press = [&](double seconds) {
    EpisodeDetector d(4, o);
    double t = 0.0;
    EXPECT_TRUE(d.update(t, frame(0.0f)));
    for (t = 0.01; t <= seconds + 1e-9; t += 0.01) EXPECT_TRUE(d.update(t, frame(0.5f)));
    for (int i = 0; i < 100 && d.active(); ++i, t += 0.01) EXPECT_TRUE(d.update(t, frame(0.0f)));
    return d.intensity()[0];
  };
  const float short_press = press(0.2);
  const float long_press = press(0.6);
  EXPECT_NEAR(long_press / short_press, 3.0, 0.3);
}

TEST(Episode, BaselineFollowsASlowChangeWithoutStartingAnEpisode) {
  EpisodeDetector d(4, quick());
  // The sole load drifts from 0.4 to 0.6 over 10 s (a posture change): no episode.
  for (int i = 0; i <= 1000; ++i) {
    auto e = d.update(i * 0.01, frame(0.0f, 0.0f, 0.4f + 0.2f * i / 1000.0f));
    ASSERT_TRUE(e);
    ASSERT_EQ(*e, EpisodeEvent::kNone) << "at " << i * 0.01 << " s";
  }
  EXPECT_NEAR(d.baseline()[3], 0.6f, 0.02f);
}

TEST(Episode, MalformedFramesAreRejectedAndChangeNothing) {
  EpisodeDetector d(4, quick());
  ASSERT_TRUE(d.update(0.0, frame(0.0f)));
  EXPECT_FALSE(d.update(0.01, std::vector<float>{0.5f, 0.0f, 0.0f}));
  EXPECT_FALSE(d.update(0.01, frame(-0.5f)));
  EXPECT_FALSE(d.update(0.01, frame(std::numeric_limits<float>::quiet_NaN())));
  EXPECT_FALSE(d.active());
  EXPECT_EQ(d.id(), 0u);
}

}  // namespace
}  // namespace tbt::interp

namespace tbt::interp {
namespace {

// Two "links": sensors 0-1 on an arm, 2-3 on a foot whose sensor 3 carries weight. A press on the
// arm shifts the weight between the foot's sensors: that neither joins the touch pattern nor keeps
// the episode from ending. A deliberate, strong press on the foot still counts.
TEST(Episode, WeightShiftsOnSupportSensorsAreNotTouches) {
  EpisodeOptions o;
  o.settle = 0.0;
  EpisodeDetector d(4, o, {0, 0, 1, 1});
  ASSERT_TRUE(d.update(0.0, std::vector<float>{0, 0, 0.0f, 0.3f}));
  EXPECT_EQ(*d.update(0.01, std::vector<float>{0.4f, 0, 0.12f, 0.2f}), EpisodeEvent::kStarted);
  double t = 0.02;
  EpisodeEvent e = EpisodeEvent::kUpdated;
  // Released on the arm; the weight stays shifted on the foot.
  for (int i = 0; i < 100 && e != EpisodeEvent::kEnded; ++i, t += 0.01) {
    e = *d.update(t, std::vector<float>{0, 0, 0.12f, 0.2f});
  }
  EXPECT_EQ(e, EpisodeEvent::kEnded);
  EXPECT_GT(d.intensity()[0], 0.3f);
  EXPECT_EQ(d.intensity()[2], 0.0f);
  EXPECT_EQ(d.intensity()[3], 0.0f);
  // A strong press on the foot is a touch.
  for (int i = 0; i < 300; ++i, t += 0.01)
    ASSERT_TRUE(d.update(t, std::vector<float>{0, 0, 0.12f, 0.2f}));
  EXPECT_EQ(*d.update(t, std::vector<float>{0, 0, 0.5f, 0.2f}), EpisodeEvent::kStarted);
  EXPECT_EQ(d.id(), 2u);
}

}  // namespace
}  // namespace tbt::interp

namespace tbt::interp {
namespace {

TEST(Episode, NothingStartsWhileTheRobotSettlesOntoItsFeet) {
  EpisodeDetector d(2, EpisodeOptions{}, {0, 1});
  // The soles load up over the first 0.3 s (the robot drops onto them), then stay loaded.
  for (int i = 0; i <= 100; ++i) {
    const float sole = std::min(0.3f, 0.3f * i / 30.0f);
    auto e = d.update(i * 0.01, std::vector<float>{0.0f, sole});
    ASSERT_TRUE(e);
    ASSERT_EQ(*e, EpisodeEvent::kNone) << "at " << i * 0.01 << " s";
  }
  // Afterwards a touch is seen, and the loaded sole is support, not touch.
  EXPECT_EQ(*d.update(1.01, std::vector<float>{0.3f, 0.42f}), EpisodeEvent::kStarted);
  EXPECT_EQ(d.intensity()[1], 0.0f);
}

}  // namespace
}  // namespace tbt::interp

namespace tbt::interp {
namespace {

TEST(Episode, RetareWhileTheRobotMovesStartsNothingAndTakesTheNewLoad) {
  EpisodeDetector d(2, quick(), {0, 1});
  ASSERT_TRUE(d.update(0.0, std::vector<float>{0.0f, 0.3f}));
  // The robot leans: its sole reads 0.6 now; fed through retare(), that is no touch.
  for (int i = 1; i <= 20; ++i) {
    ASSERT_EQ(*d.retare(i * 0.01, std::vector<float>{0.0f, 0.3f + 0.015f * i}),
              EpisodeEvent::kNone);
  }
  EXPECT_FLOAT_EQ(d.baseline()[1], 0.6f);
  // Standing still again: the new load is the baseline, and a real touch is still seen.
  EXPECT_EQ(*d.update(0.3, std::vector<float>{0.0f, 0.6f}), EpisodeEvent::kNone);
  EXPECT_EQ(*d.update(0.31, std::vector<float>{0.4f, 0.6f}), EpisodeEvent::kStarted);
  EXPECT_EQ(d.intensity()[1], 0.0f);
}

// A press that begins while the robot still moves (the editor's soft move after a seek) is a
// touch: only support links re-tare, so it starts an episode, and it ends on release.
TEST(Episode, APressThatStartsWhileTheRobotMovesIsStillATouch) {
  EpisodeDetector d(2, quick(), {0, 1});
  ASSERT_TRUE(d.update(0.0, std::vector<float>{0.0f, 0.3f}));
  ASSERT_EQ(*d.retare(0.01, std::vector<float>{0.0f, 0.35f}), EpisodeEvent::kNone);
  EXPECT_EQ(*d.retare(0.02, std::vector<float>{0.4f, 0.4f}), EpisodeEvent::kStarted);
  for (int i = 3; i <= 10; ++i) ASSERT_TRUE(d.retare(i * 0.01, std::vector<float>{0.4f, 0.4f}));
  bool ended = false;
  for (int i = 11; i <= 60 && !ended; ++i) {
    auto e = d.update(i * 0.01, std::vector<float>{0.0f, 0.4f});
    ASSERT_TRUE(e);
    ended = *e == EpisodeEvent::kEnded;
  }
  EXPECT_TRUE(ended) << "the press's episode never ended";
  EXPECT_NEAR(d.intensity()[0], 0.4f, 1e-6);
  EXPECT_EQ(d.intensity()[1], 0.0f);  // the sole's new load is not part of the touch
}

}  // namespace
}  // namespace tbt::interp
