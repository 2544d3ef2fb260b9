#include "tbt/session/session.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace tbt::session {
namespace {

const robot::Description& robot() {
  return robot::Description::shipped();
}

std::size_t motor(const char* name) {
  return static_cast<std::size_t>(*robot().motor_index(name));
}

// A session whose motion has one keyframe at 0 (all zeros) and one at 2 s (left knee at 1 rad),
// paused at 0, with the robot measured at the zero posture.
struct Fixture {
  Session s{robot(), Options{}};
  Fixture() {
    EXPECT_TRUE(s.insert_keyframe(0.0, std::nullopt));
    std::vector<double> bent(robot().motor_count(), 0.0);
    bent[motor("m07.lKnee")] = 1.0;
    EXPECT_TRUE(s.insert_keyframe(2.0, bent));
    for (std::size_t k = 0; k < robot().motor_count(); ++k) s.measure(k, 0.0);
    (void)s.take_outbox();
  }
};

Interpretation final_touch(std::uint64_t episode, const char* joint, double change) {
  Interpretation i;
  i.episode = episode;
  i.final = true;
  i.change.assign(robot().motor_count(), 0.0);
  i.change[motor(joint)] = change;
  i.touch.assign(robot().sensor_count(), 0.0f);
  i.touch[3] = 0.4f;
  return i;
}

TEST(Session, StartsPausedWithEveryMotorAndRefusesToPlayNothing) {
  Session s(robot(), Options{});
  EXPECT_EQ(s.mode(), Mode::kPause);
  EXPECT_EQ(s.motion().joint_count(), robot().motor_count());
  auto r = s.play(0.0, std::nullopt, std::nullopt);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_FALSE(s.tick(0.02));  // nothing to send
}

TEST(Session, AFinalInterpretationWhilePausedSetsTheChangedJointsAtThePlayhead) {
  Fixture f;
  ASSERT_TRUE(f.s.seek(1.0));  // between the keyframes: the knee at 0.5
  (void)f.s.tick(0.0);
  const auto before = f.s.posture();
  f.s.on_interpretation(final_touch(7, "m16.lShP", 0.3), 1.0);
  EXPECT_EQ(f.s.counters().touches, 1u);
  ASSERT_EQ(f.s.motion().keyframes().size(), 3u);  // a keyframe made at the playhead
  const auto after = f.s.posture();
  for (std::size_t j = 0; j < after.size(); ++j) {
    const double expected = before[j] + (j == motor("m16.lShP") ? 0.3 : 0.0);
    EXPECT_NEAR(after[j], expected, 1e-12) << robot().motor_joint(j).name;
  }
  const auto out = f.s.take_outbox();
  EXPECT_TRUE(out.motion_changed);
  EXPECT_TRUE(out.counters_changed);
  // The robot goes there at the soft speed (never a jump), the farthest joint at full soft speed.
  auto c = f.s.tick(1.02);
  ASSERT_TRUE(c);
  ASSERT_EQ(c->max_velocity.size(), after.size());
  EXPECT_DOUBLE_EQ(c->max_velocity[motor("m07.lKnee")], 1.0);  // 0.5 rad away: the farthest
  EXPECT_DOUBLE_EQ(c->max_velocity[motor("m16.lShP")], 1.0 * 0.3 / 0.5);
  EXPECT_DOUBLE_EQ(c->max_velocity[motor("m00.neckY")], 0.05);  // at the floor, not 0
  EXPECT_FALSE(f.s.tick(1.04));                                 // once
}

Interpretation released_touch(std::uint64_t episode, const char* joint, double change) {
  Interpretation i = final_touch(episode, joint, change);
  i.final = false;
  i.released = true;
  return i;
}

// The robot answers when the finger lifts: a released touch is applied as a preview at once, and
// its final interpretation (a hold later) counts it without moving anything again. A touch that
// resumes within the hold takes the preview back (one touch, not two); a final that differs, or
// none, replaces it; each touch is one undo step.
TEST(Session, AReleasedTouchIsPreviewedAndTheFinalConfirmsOrReplacesIt) {
  Fixture f;
  const std::size_t sh = motor("m16.lShP");
  f.s.on_interpretation(released_touch(1, "m16.lShP", 0.3), 1.0);
  EXPECT_NEAR(f.s.posture()[sh], 0.3, 1e-12) << "applied when the finger lifts";
  EXPECT_EQ(f.s.counters().touches, 0u) << "counted only once final";
  ASSERT_TRUE(f.s.tick(1.0)) << "and sent at once";
  const auto revision = f.s.revision();
  f.s.on_interpretation(final_touch(1, "m16.lShP", 0.3), 1.25);
  EXPECT_EQ(f.s.counters().touches, 1u);
  EXPECT_EQ(f.s.revision(), revision) << "confirmed: nothing edited again";
  EXPECT_FALSE(f.s.tick(1.26)) << "nothing to send again";
  EXPECT_TRUE(f.s.pedal_refusal(1).empty()) << "the pedal teaches the confirmed touch";
  ASSERT_TRUE(f.s.undo(false));
  EXPECT_NEAR(f.s.posture()[sh], 0.0, 1e-12) << "one undo step for the touch";

  // Pressed again within the hold: the preview goes, the touch goes on.
  f.s.on_interpretation(released_touch(2, "m16.lShP", 0.2), 2.0);
  EXPECT_NEAR(f.s.posture()[sh], 0.2, 1e-12);
  Interpretation resumed = final_touch(2, "m16.lShP", 0.2);
  resumed.final = false;
  f.s.on_interpretation(resumed, 2.1);
  EXPECT_NEAR(f.s.posture()[sh], 0.0, 1e-12) << "taken back while the finger is on again";
  f.s.on_interpretation(released_touch(2, "m16.lShP", 0.4), 2.2);
  f.s.on_interpretation(final_touch(2, "m16.lShP", 0.5), 2.45);  // not as previewed
  EXPECT_NEAR(f.s.posture()[sh], 0.5, 1e-12) << "the final replaces the preview, from the base";
  EXPECT_EQ(f.s.counters().touches, 2u);
  ASSERT_TRUE(f.s.undo(false));
  EXPECT_NEAR(f.s.posture()[sh], 0.0, 1e-12) << "still one undo step";

  // Ended without a meaning (the robot moved): the preview is taken back, nothing counted.
  f.s.on_interpretation(released_touch(3, "m16.lShP", 0.3), 3.0);
  Interpretation aborted;
  aborted.episode = 3;
  aborted.final = true;
  aborted.aborted = true;
  f.s.on_interpretation(aborted, 3.25);
  EXPECT_NEAR(f.s.posture()[sh], 0.0, 1e-12);
  EXPECT_EQ(f.s.counters().touches, 2u);

  // Playing, nothing is previewed (nor applied).
  ASSERT_TRUE(f.s.play(4.0, std::nullopt, std::nullopt));
  const auto keyframes = f.s.motion().keyframes().size();
  f.s.on_interpretation(released_touch(4, "m16.lShP", 0.3), 4.1);
  EXPECT_EQ(f.s.motion().keyframes().size(), keyframes);
}

// An inferred response the teacher lets stand is reported as accepted once the teacher moves on
// (the next touch, a seek, play); one the pedal, an undo or a slider took back is not, nor is a
// response that was taught whole (not inferred).
TEST(Session, AnInferredResponseLeftStandingIsAcceptedWhenTheTeacherMovesOn) {
  Fixture f;
  const auto accepted = [&] {
    std::vector<std::uint64_t> ids;
    for (const Accepted& a : f.s.take_outbox().accepted) ids.push_back(a.episode);
    return ids;
  };
  using Ids = std::vector<std::uint64_t>;
  Interpretation one = final_touch(1, "m16.lShP", 0.3);
  one.inferred = true;
  f.s.on_interpretation(one, 1.0);
  EXPECT_EQ(accepted(), Ids{}) << "not yet: the teacher may still take it back";
  Interpretation next = final_touch(2, "m16.lShP", 0.1);
  next.final = false;  // the next touch's first live sample: the teacher moved on
  f.s.on_interpretation(next, 2.0);
  const Outbox told = f.s.take_outbox();
  ASSERT_EQ(told.accepted.size(), 1u);
  EXPECT_EQ(told.accepted[0].episode, 1u);
  EXPECT_EQ(told.accepted[0].keyframe, 0) << "the keyframe it went into";
  EXPECT_EQ(told.accepted[0].motion, f.s.motion().name());
  next.final = true;  // not inferred: nothing to tell
  f.s.on_interpretation(next, 2.3);
  ASSERT_TRUE(f.s.seek(0.5));
  EXPECT_EQ(accepted(), Ids{});

  // Taken back by the pedal, an undo or a slider: not accepted.
  Interpretation three = final_touch(3, "m16.lShP", 0.2);
  three.inferred = true;
  f.s.on_interpretation(three, 3.0);
  f.s.pedal(true, "test", 3.1);
  f.s.pedal(false, "test", 3.2);
  ASSERT_TRUE(f.s.seek(0.6));
  EXPECT_EQ(accepted(), Ids{});
  Interpretation four = three;
  four.episode = 4;
  f.s.on_interpretation(four, 4.0);
  ASSERT_TRUE(f.s.undo(false));
  ASSERT_TRUE(f.s.seek(0.7));
  EXPECT_EQ(accepted(), Ids{});
  Interpretation five = three;
  five.episode = 5;
  f.s.on_interpretation(five, 5.0);
  ASSERT_TRUE(f.s.set_joints({{"m00.neckY", 0.1}}));
  ASSERT_TRUE(f.s.play(5.5, std::nullopt, std::nullopt));
  EXPECT_EQ(accepted(), Ids{});
  f.s.pause();

  // Previewed when the finger lifted and confirmed by its final: accepted at the next play.
  Interpretation six = released_touch(6, "m16.lShP", 0.2);
  f.s.on_interpretation(six, 6.0);
  six.final = true;
  six.released = false;
  six.inferred = true;
  f.s.on_interpretation(six, 6.25);
  ASSERT_TRUE(f.s.play(6.5, std::nullopt, std::nullopt));
  EXPECT_EQ(accepted(), Ids{6});
}

TEST(Session, AnAppliedChangeStopsAtTheJointLimits) {
  Fixture f;
  f.s.on_interpretation(final_touch(1, "m07.lKnee", -0.01), 0.0);  // the knee stops at 0
  EXPECT_DOUBLE_EQ(f.s.posture()[motor("m07.lKnee")], 0.0);
  EXPECT_EQ(f.s.counters().touches, 1u);
}

// A forged or broken interpretation on the bus (a change of 1e30 or NaN, wrong sizes, a NaN
// touch) is refused whole: nothing moves, nothing is counted as a touch, and it says why.
TEST(Session, AnImplausibleInterpretationIsRefusedWhole) {
  Fixture f;
  const std::uint32_t revision = f.s.revision();
  Interpretation huge = final_touch(1, "m16.lShP", 1e30);
  huge.change[motor("m17.lShR")] = 0.1;
  Interpretation nan = final_touch(2, "m16.lShP", std::nan(""));
  Interpretation short_change = final_touch(3, "m16.lShP", 0.1);
  short_change.change.pop_back();
  Interpretation bad_touch = final_touch(4, "m16.lShP", 0.1);
  bad_touch.touch[0] = -1.0f;
  Interpretation huge_touch = final_touch(5, "m16.lShP", 0.1);
  huge_touch.touch[2] = 1e30f;
  Interpretation no_touch = final_touch(6, "m16.lShP", 0.1);
  no_touch.touch.clear();
  for (const Interpretation& i : {huge, nan, short_change, bad_touch, huge_touch, no_touch}) {
    EXPECT_NE(f.s.check_interpretation(i), "") << i.episode;
    f.s.on_interpretation(i, 0.0);
    EXPECT_NE(f.s.last_error().find("episode " + std::to_string(i.episode)), std::string::npos)
        << f.s.last_error();
  }
  EXPECT_NE(f.s.check_interpretation(huge).find("m16.lShP"), std::string::npos);
  EXPECT_EQ(f.s.refused_interpretations(), 6u);
  EXPECT_EQ(f.s.counters().touches, 0u);
  EXPECT_EQ(f.s.revision(), revision);
  EXPECT_DOUBLE_EQ(f.s.posture()[motor("m17.lShR")], 0.0);
  EXPECT_FALSE(f.s.latest_episode()) << "a refused interpretation is no episode for the pedal";
}

TEST(Session, NothingMovesForAZeroChangeAnAbortedEpisodeOrWhilePlaying) {
  Fixture f;
  Interpretation zero = final_touch(1, "m16.lShP", 0.0);
  f.s.on_interpretation(zero, 0.0);
  EXPECT_EQ(f.s.counters().touches, 1u);  // a touch, with nothing to apply
  Interpretation aborted = final_touch(2, "m16.lShP", 0.3);
  aborted.aborted = true;
  f.s.on_interpretation(aborted, 0.0);
  EXPECT_EQ(f.s.counters().touches, 1u);  // not a touch at all
  EXPECT_EQ(f.s.motion().keyframes().size(), 2u);
  EXPECT_FALSE(f.s.take_outbox().motion_changed);
  ASSERT_TRUE(f.s.play(0.0, std::nullopt, std::nullopt));
  f.s.on_interpretation(final_touch(3, "m16.lShP", 0.3), 0.0);
  EXPECT_EQ(f.s.counters().touches, 2u);
  EXPECT_EQ(f.s.motion().keyframes().size(), 2u);  // counted, not applied
}

// A touch that ended without a meaning (the robot fell, an aborted episode) cannot be taught: the
// pedal still teaches the touch before it, and what the page shows as taught is that one's touch.
TEST(Session, WhatThePedalTeachesIsTheLastMeaningfulTouchAndItsOwnPressedSensors) {
  Fixture f;
  f.s.on_interpretation(final_touch(5, "m16.lShP", 0.3), 1.0);
  Interpretation fell = final_touch(6, "m16.lShP", 0.0);
  fell.aborted = true;
  fell.touch.assign(robot().sensor_count(), 0.0f);
  fell.touch[7] = 0.9f;
  f.s.on_interpretation(fell, 2.0);
  for (bool teaching : {false, true}) {
    if (teaching) f.s.pedal(true, "test", 2.5);
    ASSERT_TRUE(f.s.teach_episode());
    EXPECT_EQ(f.s.teach_episode()->episode, 5u) << "teaching: " << teaching;
    EXPECT_FLOAT_EQ(f.s.teach_episode()->touch[3], 0.4f) << "episode 5's touch";
    EXPECT_FLOAT_EQ(f.s.teach_episode()->touch[7], 0.0f) << "not the aborted episode's";
  }
}

TEST(Session, ThePedalUndoesTheInterpretationAndTeachesWhatIsShown) {
  Fixture f;
  const std::uint32_t revision = f.s.revision();
  f.s.on_interpretation(final_touch(5, "m16.lShP", 0.3), 1.0);
  EXPECT_EQ(f.s.revision(), revision + 1);
  f.s.pedal(true, "test", 1.5);
  EXPECT_EQ(f.s.mode(), Mode::kTeach);
  EXPECT_NEAR(f.s.posture()[motor("m16.lShP")], 0.0, 1e-12);  // undone
  ASSERT_TRUE(f.s.teach_episode());
  EXPECT_EQ(f.s.teach_episode()->episode, 5u);
  EXPECT_FLOAT_EQ(f.s.teach_episode()->touch[3], 0.4f);
  // Editing the keyframes is refused while teaching; the sliders show the meaning.
  EXPECT_FALSE(f.s.delete_keyframe(0));
  EXPECT_FALSE(f.s.seek(1.0));
  ASSERT_TRUE(f.s.set_joints({{"m17.lShR", 0.2}}));
  auto out = f.s.take_outbox();
  EXPECT_TRUE(out.mode_changed);
  EXPECT_TRUE(out.teach.empty());
  f.s.pedal(true, "test", 1.6);  // a repeat: nothing
  f.s.pedal(false, "test", 2.0);
  EXPECT_EQ(f.s.mode(), Mode::kPause);
  out = f.s.take_outbox();
  ASSERT_EQ(out.teach.size(), 1u);
  const TeachRequest& r = out.teach[0];
  EXPECT_EQ(r.episode, 5u);
  EXPECT_EQ(r.keyframe, 0);
  EXPECT_EQ(r.motion, "untitled");
  for (std::size_t k = 0; k < r.shown_change.size(); ++k)
    EXPECT_NEAR(r.shown_change[k], k == motor("m17.lShR") ? 0.2 : 0.0, 1e-12);
  EXPECT_EQ(f.s.pending_teach(), 1u);
  EXPECT_FALSE(f.s.on_example(99, 1, 2.1));  // another episode's example
  EXPECT_TRUE(f.s.on_example(5, 42, 2.1));
  EXPECT_EQ(f.s.counters().taught, 1u);
  EXPECT_EQ(f.s.pending_teach(), 0u);
  out = f.s.take_outbox();
  ASSERT_EQ(out.taught.size(), 1u);
  EXPECT_EQ(out.taught[0].example, 42u);
  ASSERT_EQ(f.s.series().size(), 2u);  // the touch, then the teaching
  EXPECT_DOUBLE_EQ(f.s.series()[1].t, 2.1);
  EXPECT_DOUBLE_EQ(f.s.counters().ratio(), 1.0);
}

TEST(Session, ATeachRequestNeverAcknowledgedFailsAfterTheTimeout) {
  Fixture f;
  f.s.on_interpretation(final_touch(5, "m16.lShP", 0.3), 0.0);
  f.s.pedal(true, "test", 0.0);
  f.s.pedal(false, "test", 1.0);
  (void)f.s.tick(5.9);
  EXPECT_EQ(f.s.counters().failed, 0u);
  (void)f.s.take_outbox();
  (void)f.s.tick(6.1);
  EXPECT_EQ(f.s.counters().failed, 1u);
  const auto out = f.s.take_outbox();
  ASSERT_EQ(out.failed.size(), 1u);
  EXPECT_EQ(out.failed[0].episode, 5u);
  EXPECT_NE(f.s.last_error().find("not acknowledged"), std::string::npos);
  EXPECT_FALSE(f.s.on_example(5, 1, 7.0));  // too late to count
}

TEST(Session, ThePedalIgnoresPressesThatCannotTeach) {
  Fixture f;
  f.s.pedal(true, "foot", 0.0);
  EXPECT_EQ(f.s.mode(), Mode::kPause);
  EXPECT_NE(f.s.last_error().find("touch the robot first"), std::string::npos);
  f.s.on_interpretation(final_touch(5, "m16.lShP", 0.3), 0.0);
  ASSERT_TRUE(f.s.play(0.0, std::nullopt, std::nullopt));
  f.s.pedal(true, "foot", 0.0);
  EXPECT_NE(f.s.mode(), Mode::kTeach);
  EXPECT_NE(f.s.last_error().find("pause first"), std::string::npos);
  f.s.pedal(false, "foot", 0.0);  // a release without a press: nothing
  EXPECT_TRUE(f.s.take_outbox().teach.empty());
}

TEST(Session, ThePedalRefusesAnEpisodeOtherThanTheOneItWouldTeach) {
  Fixture f;
  EXPECT_NE(f.s.pedal_refusal(1).find("not a touch this editor has seen"), std::string::npos);
  f.s.on_interpretation(final_touch(1, "m16.lShP", 0.3), 0.0);
  EXPECT_EQ(f.s.pedal_refusal(1), "");
  Interpretation live = final_touch(2, "m16.lShP", 0.1);
  live.final = false;
  f.s.on_interpretation(live, 0.1);
  EXPECT_NE(f.s.pedal_refusal(1).find("a newer touch, episode 2, started"), std::string::npos);
  EXPECT_NE(f.s.pedal_refusal(2).find("still live"), std::string::npos);
  Interpretation aborted = live;
  aborted.final = true;
  aborted.aborted = true;
  f.s.on_interpretation(aborted, 0.2);
  EXPECT_NE(f.s.pedal_refusal(2).find("ended without a meaning"), std::string::npos);
  f.s.pedal(true, "page", 0.3);
  EXPECT_EQ(f.s.teach_episode()->episode, 1u);  // the last one with a meaning
  EXPECT_EQ(f.s.pedal_refusal(1), "");
  EXPECT_NE(f.s.pedal_refusal(2).find("already teaching episode 1"), std::string::npos);
  // Remembered ids are bounded: an old one is unknown again.
  for (std::uint64_t e = 10; e < 10 + 300; ++e) {
    live.episode = e;
    f.s.on_interpretation(live, 1.0);
  }
  f.s.pedal(false, "page", 1.0);
  EXPECT_NE(f.s.pedal_refusal(1).find("not a touch this editor has seen"), std::string::npos);
}

TEST(Session, SlidersAreWholeOrNothingAndStayWithinTheLimits) {
  Fixture f;
  const std::uint32_t revision = f.s.revision();
  const auto before = f.s.motion().keyframes();
  auto r = f.s.set_joints({{"m16.lShP", 0.1}, {"m07.lKnee", 2.5}});  // the knee stops at 2.4
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(r.error().message.find("m07.lKnee"), std::string::npos);
  r = f.s.set_joints({{"m16.lShP", std::nan("")}});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  r = f.s.set_joints({{"nope", 0.0}});
  ASSERT_FALSE(r);
  EXPECT_EQ(f.s.revision(), revision);
  EXPECT_EQ(f.s.motion().keyframes(), before);
  ASSERT_TRUE(f.s.set_joints({{"m16.lShP", 0.1}, {"m07.lKnee", 2.4}}));
  EXPECT_EQ(f.s.revision(), revision + 1);
  EXPECT_DOUBLE_EQ(f.s.posture()[motor("m07.lKnee")], 2.4);
  ASSERT_TRUE(f.s.undo(false));
  EXPECT_DOUBLE_EQ(f.s.posture()[motor("m07.lKnee")], 0.0);
  ASSERT_TRUE(f.s.undo(true));
  EXPECT_DOUBLE_EQ(f.s.posture()[motor("m07.lKnee")], 2.4);
}

// After a touch was applied, a manual edit of the motion (insert, move, mirror, the
// interpolation) is not the touch's: the pedal then takes nothing back (it used to undo the
// manual edit, the last on the undo stack, instead of the touch).
TEST(Session, ThePedalNeverUndoesAManualEditMadeAfterATouch) {
  for (int edit = 0; edit < 6; ++edit) {
    Fixture f;  // keyframes at 0 and 2 s, the playhead at 0
    f.s.on_interpretation(final_touch(3, "m01.neckP", 0.2), 0.0);
    ASSERT_DOUBLE_EQ(f.s.posture()[motor("m01.neckP")], 0.2) << "the touch applied";
    const std::size_t last = f.s.motion().keyframes().size() - 1;
    switch (edit) {
      case 0:
        ASSERT_TRUE(f.s.insert_keyframe(3.0, std::nullopt));
        break;
      case 1:
        ASSERT_TRUE(f.s.move_keyframe(last, 2.5));
        break;
      case 2:
        ASSERT_TRUE(f.s.mirror_keyframe(0));
        break;
      case 3:
        ASSERT_TRUE(f.s.move_keyframes({last}, 0.5));
        break;
      case 4:
        ASSERT_TRUE(f.s.delete_keyframes({last}));
        break;
      default:
        ASSERT_TRUE(
            f.s.set_interpolation(f.s.motion().interpolation() == motion::Interpolation::kLinear
                                      ? motion::Interpolation::kSmooth
                                      : motion::Interpolation::kLinear));
    }
    const auto after = f.s.motion().keyframes();
    const auto interpolation = f.s.motion().interpolation();
    f.s.pedal(true, "test", 1.0);
    EXPECT_EQ(f.s.motion().keyframes(), after) << "edit " << edit << " undone by the pedal";
    EXPECT_EQ(f.s.motion().interpolation(), interpolation) << "edit " << edit;
    f.s.pedal(false, "test", 1.1);
  }
}

// A paste is one edit: one revision, one undo step, whole or nothing, within the limits.
TEST(Session, APasteIsOneUndoStepWholeOrNothing) {
  Fixture f;
  const std::size_t n = robot().motor_count();
  const std::uint32_t revision = f.s.revision();
  std::vector<double> raised(n, 0.0);
  raised[motor("m16.lShP")] = -1.0;
  raised[motor("m07.lKnee")] = 10.0;  // past its limit, but not set by the partial keyframe
  std::vector<bool> arm(n, false);
  arm[motor("m16.lShP")] = true;
  std::vector<double> whole(n, 0.0);
  whole[motor("m07.lKnee")] = 0.5;
  // A stale preview of a touch must not make the pedal undo the paste: touch, then paste.
  f.s.on_interpretation(final_touch(3, "m01.neckP", 0.2), 0.0);
  const auto touched = f.s.motion().keyframes();
  auto r = f.s.write_keyframes({{1.0, raised, arm}, {2.0, whole, {}}, {3.0, whole, {}}});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(*r, (std::vector<std::size_t>{1, 2, 3}));
  EXPECT_EQ(f.s.revision(), revision + 2) << "the touch, then the paste: one revision each";
  const auto& k = f.s.motion().keyframes();
  ASSERT_EQ(k.size(), 4u);
  EXPECT_EQ(k[1].mask, arm) << "a partial keyframe made where none was";
  EXPECT_EQ(k[2].position, whole) << "the keyframe at 2 s replaced";
  EXPECT_TRUE(f.s.take_outbox().motion_changed);
  EXPECT_TRUE(f.s.tick(1.0)) << "the posture at the playhead is sent (at the soft speed)";
  f.s.pedal(true, "test", 1.0);
  EXPECT_EQ(f.s.motion().keyframes().size(), 4u) << "the pedal undid the paste";
  f.s.pedal(false, "test", 1.1);
  ASSERT_TRUE(f.s.undo(false));
  EXPECT_EQ(f.s.motion().keyframes(), touched) << "one undo takes the whole paste back";
  ASSERT_TRUE(f.s.undo(true));
  EXPECT_EQ(f.s.motion().keyframes().size(), 4u) << "one redo puts it back";
  ASSERT_TRUE(f.s.undo(false));

  // One value past its joint's limit refuses the batch, naming the keyframe and the joint.
  const std::uint32_t at = f.s.revision();
  std::vector<double> bent(n, 0.0);
  bent[motor("m07.lKnee")] = 2.5;  // the knee stops at 2.4
  auto bad = f.s.write_keyframes({{1.0, whole, {}}, {1.5, bent, {}}});
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(bad.error().message.find("keyframes[1] at 1.5 s: joint 'm07.lKnee'"), std::string::npos)
      << bad.error().message;
  auto short_one = f.s.write_keyframes({{1.0, whole, {}}, {1.5, {0.0}, {}}});
  ASSERT_FALSE(short_one);
  EXPECT_EQ(short_one.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(short_one.error().message.find("keyframes[1] at 1.5 s"), std::string::npos)
      << short_one.error().message;
  EXPECT_EQ(f.s.revision(), at);
  EXPECT_EQ(f.s.motion().keyframes(), touched) << "nothing of a refused batch applied";

  ASSERT_TRUE(f.s.play(2.0, std::nullopt, std::nullopt));
  auto playing = f.s.write_keyframes({{1.0, whole, {}}});
  ASSERT_FALSE(playing);
  EXPECT_EQ(playing.error().code, ErrorCode::kFailedPrecondition);
}

// A selection deleted or moved is one edit: one revision, one undo step, whole or nothing.
TEST(Session, ASelectionDeletedOrMovedIsOneUndoStep) {
  Fixture f;  // keyframes at 0 and 2 s
  ASSERT_TRUE(f.s.insert_keyframe(1.0, std::nullopt));
  ASSERT_TRUE(f.s.insert_keyframe(3.0, std::nullopt));
  const auto before = f.s.motion().keyframes();
  ASSERT_EQ(before.size(), 4u);
  (void)f.s.take_outbox();
  std::uint32_t revision = f.s.revision();
  auto moved = f.s.move_keyframes({1, 2}, 1.5);
  ASSERT_TRUE(moved) << moved.error().message;
  EXPECT_EQ(*moved, (std::vector<std::size_t>{1, 3}));  // 0, 2.5, 3, 3.5
  EXPECT_EQ(f.s.revision(), revision + 1);
  EXPECT_TRUE(f.s.take_outbox().motion_changed);
  EXPECT_DOUBLE_EQ(f.s.motion().keyframes()[3].time, 3.5);
  ASSERT_TRUE(f.s.undo(false));
  EXPECT_EQ(f.s.motion().keyframes(), before) << "one undo moves both back";
  revision = f.s.revision();
  ASSERT_TRUE(f.s.delete_keyframes({0, 3}));
  EXPECT_EQ(f.s.revision(), revision + 1);
  EXPECT_EQ(f.s.motion().keyframes().size(), 2u);
  ASSERT_TRUE(f.s.undo(false));
  EXPECT_EQ(f.s.motion().keyframes(), before) << "one undo brings both back";
  // Refused whole, with the motion's reason: onto a keyframe that stays.
  auto onto = f.s.move_keyframes({0}, 1.0);
  ASSERT_FALSE(onto);
  EXPECT_EQ(onto.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(onto.error().message.find("would land on the keyframe at 1 s"), std::string::npos)
      << onto.error().message;
  EXPECT_FALSE(f.s.delete_keyframes({1, 7}));
  EXPECT_EQ(f.s.motion().keyframes(), before);
  ASSERT_TRUE(f.s.play(2.0, std::nullopt, std::nullopt));
  auto playing = f.s.delete_keyframes({1});
  ASSERT_FALSE(playing);
  EXPECT_EQ(playing.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_EQ(f.s.move_keyframes({1}, 0.1).error().code, ErrorCode::kFailedPrecondition);
}

TEST(Session, PlaybackSoftStartsFarFromThePostureThenFollowsTheClock) {
  Fixture f;
  for (std::size_t k = 0; k < robot().motor_count(); ++k) f.s.measure(k, 0.0);
  f.s.measure(motor("m16.lShP"), 0.5);  // 0.5 rad from the posture at 0
  ASSERT_TRUE(f.s.play(10.0, 2.0, false));
  EXPECT_EQ(f.s.mode(), Mode::kSoftStart);
  auto c = f.s.tick(10.02);
  ASSERT_TRUE(c);  // going there at the soft speed
  EXPECT_DOUBLE_EQ(c->max_velocity[motor("m16.lShP")], 1.0);
  EXPECT_FALSE(f.s.tick(10.3));
  EXPECT_EQ(f.s.mode(), Mode::kSoftStart);
  EXPECT_DOUBLE_EQ(f.s.playhead(), 0.0);
  f.s.measure(motor("m16.lShP"), 0.005);  // arrived, within the tolerance
  c = f.s.tick(10.52);
  EXPECT_EQ(f.s.mode(), Mode::kPlay);
  ASSERT_TRUE(c);
  EXPECT_NEAR(f.s.playhead(), 2.0 / 50.0, 1e-12);
  // On the clock, each joint bounded by twice the motion's own speed, at least the soft speed:
  // the knee moves 1 rad in 2 s of motion, played at 2x: 1 rad/s.
  ASSERT_EQ(c->max_velocity.size(), robot().motor_count());
  EXPECT_NEAR(c->max_velocity[motor("m07.lKnee")], 2.0, 1e-9);
  EXPECT_DOUBLE_EQ(c->max_velocity[motor("m16.lShP")], 1.0);
  for (int i = 1; i <= 100; ++i) (void)f.s.tick(10.52 + i * 0.02);
  EXPECT_EQ(f.s.mode(), Mode::kPause);  // stopped at the end
  EXPECT_DOUBLE_EQ(f.s.playhead(), 2.0);
  // Looping wraps, and never stops by itself.
  ASSERT_TRUE(f.s.seek(1.9));
  f.s.measure(motor("m07.lKnee"), f.s.posture()[motor("m07.lKnee")]);
  f.s.measure(motor("m16.lShP"), 0.0);
  ASSERT_TRUE(f.s.play(20.0, 1.0, true));
  EXPECT_EQ(f.s.mode(), Mode::kPlay);  // already there: no soft start
  for (int i = 1; i <= 10; ++i) (void)f.s.tick(20.0 + i * 0.02);
  EXPECT_EQ(f.s.mode(), Mode::kPlay);
  EXPECT_NEAR(f.s.playhead(), 0.1, 1e-9);  // 1.9 + 0.2 s, wrapped at 2
}

// Playback follows the clock, not the ticks: a tick that comes late (a stalled editor, a busy
// machine) finds the playhead where the clock says, so the motion neither slows down nor makes
// up for it in a burst of commands; a seek while playing goes on from there.
TEST(Session, PlaybackIsOnTheClockWhateverTheTicks) {
  Fixture f;
  for (std::size_t k = 0; k < robot().motor_count(); ++k) f.s.measure(k, 0.0);
  ASSERT_TRUE(f.s.play(5.0, 0.5, false));
  ASSERT_EQ(f.s.mode(), Mode::kPlay);
  (void)f.s.tick(5.02);
  EXPECT_NEAR(f.s.playhead(), 0.01, 1e-12);
  auto c = f.s.tick(5.62);  // 600 ms late: 29 ticks missed
  ASSERT_TRUE(c);
  EXPECT_NEAR(f.s.playhead(), 0.31, 1e-12);
  // The command is the motion at that instant (the knee on its way to 1 rad at 2 s).
  EXPECT_DOUBLE_EQ(c->position[motor("m07.lKnee")], f.s.posture()[motor("m07.lKnee")]);
  EXPECT_GT(c->position[motor("m07.lKnee")], 0.0);
  // Stamped with the motion time it is and the speed, so the robot side can move between two.
  EXPECT_DOUBLE_EQ(c->motion_time, f.s.playhead());
  EXPECT_DOUBLE_EQ(c->playback_rate, 0.5);
  (void)f.s.tick(5.62);  // twice at one instant: no step
  EXPECT_NEAR(f.s.playhead(), 0.31, 1e-12);
  ASSERT_TRUE(f.s.seek(1.0));
  (void)f.s.tick(6.0);
  EXPECT_NEAR(f.s.playhead(), 1.0 + 0.02 * 0.5, 1e-12) << "on from the seek, one period";
  (void)f.s.tick(6.4);
  EXPECT_NEAR(f.s.playhead(), 1.01 + 0.4 * 0.5, 1e-12);
}

TEST(Session, WithoutMeasurementsTheSoftStartWaitsForItsDeadline) {
  Session s(robot(), Options{});
  ASSERT_TRUE(s.insert_keyframe(0.0, std::nullopt));
  ASSERT_TRUE(s.insert_keyframe(1.0, std::nullopt));
  ASSERT_TRUE(s.play(0.0, std::nullopt, std::nullopt));
  ASSERT_EQ(s.mode(), Mode::kSoftStart);  // the widest joint range assumed
  (void)s.tick(1.0);
  EXPECT_EQ(s.mode(), Mode::kSoftStart);
  (void)s.tick(30.0);  // far past any range / soft speed + 1 s
  EXPECT_EQ(s.mode(), Mode::kPlay);
}

TEST(Session, CompliantJointsAreShownByHand) {
  Fixture f;
  ASSERT_TRUE(f.s.set_compliant({"m16.lShP"}));
  EXPECT_FALSE(f.s.set_compliant({"nope"}));
  f.s.on_interpretation(final_touch(3, "m07.lKnee", 0.2), 0.0);
  (void)f.s.tick(0.0);
  f.s.pedal(true, "foot", 0.1);
  EXPECT_FALSE(f.s.set_compliant({}));  // not while held
  auto c = f.s.tick(0.12);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->playback_rate, 0.0);  // not playback: to apply at once
  ASSERT_EQ(c->compliant.size(), f.s.motion().joint_count());
  EXPECT_TRUE(c->compliant[motor("m16.lShP")]);
  EXPECT_FALSE(c->compliant[motor("m07.lKnee")]);
  f.s.measure(motor("m16.lShP"), -0.4);  // the teacher moved the arm
  f.s.pedal(false, "foot", 1.0);
  const auto out = f.s.take_outbox();
  ASSERT_EQ(out.teach.size(), 1u);
  EXPECT_NEAR(out.teach[0].shown_change[motor("m16.lShP")], -0.4, 1e-12);
  EXPECT_NEAR(out.teach[0].shown_change[motor("m07.lKnee")], 0.0, 1e-12);  // the change undone
  c = f.s.tick(1.02);
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->compliant.empty());  // stiff again
  EXPECT_NEAR(c->position[motor("m16.lShP")], -0.4, 1e-12);
}

TEST(Session, AMotionOfSomeJointsMapsChangesByName) {
  Session s(robot(), Options{});
  auto foreign = motion::Motion("m", {"m07.lKnee", "wing"});
  auto r = s.set_motion(foreign);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kOutOfRange);
  motion::Motion m("m", {"m16.lShP", "m07.lKnee"});  // not the robot's order
  ASSERT_TRUE(m.insert_keyframe({0.0, {0.0, 0.0}, {}}));
  ASSERT_TRUE(s.set_motion(m));
  s.on_interpretation(final_touch(1, "m07.lKnee", 0.25), 0.0);
  EXPECT_DOUBLE_EQ(s.posture()[1], 0.25);
  EXPECT_DOUBLE_EQ(s.posture()[0], 0.0);
  s.pedal(true, "foot", 0.0);
  ASSERT_TRUE(s.set_joints({{"m16.lShP", 0.1}}));
  s.pedal(false, "foot", 0.0);
  const auto out = s.take_outbox();
  ASSERT_EQ(out.teach.size(), 1u);
  ASSERT_EQ(out.teach[0].shown_change.size(), robot().motor_count());
  EXPECT_NEAR(out.teach[0].shown_change[motor("m16.lShP")], 0.1, 1e-12);
  EXPECT_NEAR(out.teach[0].shown_change[motor("m07.lKnee")], 0.0, 1e-12);
  EXPECT_FALSE(s.set_joints({{"m00.neckY", 0.0}}));  // not in this motion
}

// A motion loaded while paused (the editor's start with a recovered autosave, a file opened on
// the page) is sent to the robot at the soft speed, as a seek is: the robot stands in the posture
// the page shows, and a touch's context is that posture.
TEST(Session, AMotionLoadedIsSentToTheRobot) {
  Fixture f;
  (void)f.s.tick(0.0);
  EXPECT_FALSE(f.s.tick(0.02)) << "nothing due";
  motion::Motion m("bent", {"m07.lKnee", "m16.lShP"});
  ASSERT_TRUE(m.insert_keyframe({0.0, {0.6, -0.3}, {}}));
  ASSERT_TRUE(f.s.set_motion(m));
  auto c = f.s.tick(0.04);
  ASSERT_TRUE(c) << "the loaded posture is not sent";
  ASSERT_EQ(c->position.size(), 2u);
  EXPECT_DOUBLE_EQ(c->position[0], 0.6);
  EXPECT_DOUBLE_EQ(c->position[1], -0.3);
  ASSERT_EQ(c->max_velocity.size(), 2u);
  EXPECT_DOUBLE_EQ(c->max_velocity[0], Options{}.soft_speed) << "at the soft speed, not a jump";
  EXPECT_FALSE(f.s.tick(0.06)) << "once";
  ASSERT_TRUE(f.s.set_motion(motion::Motion("empty", {"m07.lKnee"})));
  EXPECT_FALSE(f.s.tick(0.08)) << "a motion without keyframes has no posture to send";
}

// "New" on the page: a motion the teacher starts from, standing straight, and the robot goes
// there; the edits of the motion it replaces are not its undo history.
TEST(Session, ANewMotionIsOneStandingKeyframeTheRobotGoesTo) {
  Fixture f;
  ASSERT_TRUE(f.s.seek(2.0));
  ASSERT_TRUE(f.s.set_joints({{"m16.lShP", -0.4}}));
  (void)f.s.tick(0.0);
  ASSERT_TRUE(f.s.motion().can_undo());
  const std::uint32_t revision = f.s.revision();
  ASSERT_TRUE(f.s.new_motion());
  EXPECT_GT(f.s.revision(), revision);
  EXPECT_EQ(f.s.motion().name(), "untitled");
  EXPECT_EQ(f.s.motion().joint_count(), robot().motor_count());
  ASSERT_EQ(f.s.motion().keyframes().size(), 1u);
  EXPECT_EQ(f.s.motion().keyframes()[0].time, 0.0);
  EXPECT_TRUE(f.s.motion().keyframes()[0].mask.empty()) << "a whole keyframe";
  for (double q : f.s.motion().keyframes()[0].position) EXPECT_EQ(q, 0.0);
  EXPECT_FALSE(f.s.motion().can_undo()) << "the old motion's edits, or the new keyframe, undoable";
  EXPECT_EQ(f.s.playhead(), 0.0);
  EXPECT_TRUE(f.s.take_outbox().motion_changed);
  auto c = f.s.tick(0.02);
  ASSERT_TRUE(c) << "the robot is not sent the new motion's posture";
  EXPECT_DOUBLE_EQ(c->position[motor("m07.lKnee")], 0.0);
  EXPECT_DOUBLE_EQ(c->max_velocity[motor("m07.lKnee")], Options{}.soft_speed);

  f.s.on_interpretation(final_touch(5, "m16.lShP", 0.3), 1.0);
  f.s.pedal(true, "test", 1.5);
  ASSERT_EQ(f.s.mode(), Mode::kTeach);
  EXPECT_FALSE(f.s.new_motion()) << "replaced while teaching";
  EXPECT_EQ(f.s.mode(), Mode::kTeach);
}

// The editor starts before the robot (or its first command went out before the robot listened):
// once the robot's whole posture is known, the posture at the playhead goes to it, once.
TEST(Session, ARobotFirstMeasuredIsSentThePostureAtThePlayhead) {
  Session s(robot(), Options{});
  std::vector<double> bent(robot().motor_count(), 0.0);
  bent[motor("m07.lKnee")] = 0.6;
  ASSERT_TRUE(s.insert_keyframe(0.0, bent));
  (void)s.tick(0.0);  // the edit's own command, sent before the robot listened
  for (std::size_t k = 0; k + 1 < robot().motor_count(); ++k) s.measure(k, 0.0);
  EXPECT_FALSE(s.tick(0.02)) << "not before the whole posture is known";
  s.measure(robot().motor_count() - 1, 0.0);
  auto c = s.tick(0.04);
  ASSERT_TRUE(c) << "the posture at the playhead is not sent to the robot first measured";
  EXPECT_DOUBLE_EQ(c->position[motor("m07.lKnee")], 0.6);
  EXPECT_DOUBLE_EQ(c->max_velocity[motor("m07.lKnee")], Options{}.soft_speed);
  for (std::size_t k = 0; k < robot().motor_count(); ++k) s.measure(k, 0.01);
  EXPECT_FALSE(s.tick(0.06)) << "once";
}

TEST(Session, MirroringSwapsTheRobotsLeftAndRight) {
  Fixture f;
  ASSERT_TRUE(f.s.seek(2.0));
  ASSERT_TRUE(f.s.mirror_keyframe(1));
  EXPECT_DOUBLE_EQ(f.s.posture()[motor("m07.lKnee")], 0.0);
  EXPECT_DOUBLE_EQ(f.s.posture()[motor("m13.rKnee")], 1.0);
}

TEST(Session, StandingUpPausesAndGoesBackToThePostureAtThePlayhead) {
  Fixture f;
  ASSERT_TRUE(f.s.play(0.0, std::nullopt, std::nullopt));
  ASSERT_TRUE(f.s.begin_stand_up());
  EXPECT_EQ(f.s.mode(), Mode::kPause);
  (void)f.s.tick(0.0);
  f.s.robot_was_reset();
  auto c = f.s.tick(0.02);
  ASSERT_TRUE(c);
  EXPECT_FALSE(c->max_velocity.empty());
  f.s.on_interpretation(final_touch(1, "m16.lShP", 0.1), 0.0);
  f.s.pedal(true, "foot", 0.0);
  EXPECT_FALSE(f.s.begin_stand_up());
}

TEST(Session, AKeyframeIsAPostureTheRobotCanTake) {
  Session s(robot(), Options{});
  std::vector<double> wild(robot().motor_count(), 0.0);
  wild[motor("m07.lKnee")] = 1e300;
  auto r = s.insert_keyframe(0.0, wild);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kOutOfRange);
  EXPECT_NE(r.error().message.find("m07.lKnee"), std::string::npos) << r.error().message;
  motion::Motion m("m", {"m07.lKnee"});
  ASSERT_TRUE(m.insert_keyframe({0.0, {-0.5}, {}}));  // the knee does not bend backwards
  auto replaced = s.set_motion(m);
  ASSERT_FALSE(replaced);
  EXPECT_EQ(replaced.error().code, ErrorCode::kOutOfRange);
  EXPECT_EQ(s.motion().keyframes().size(), 0u) << "nothing refused was applied";
}

}  // namespace
}  // namespace tbt::session
