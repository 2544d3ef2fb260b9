#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tbt/teach/profile.hpp"

namespace tbt::teach {
namespace {

const robot::Description& robot() {
  return robot::Description::shipped();
}

int motor(const char* name) {
  return *robot().motor_index(name);
}

// A small valid profile; each error test breaks one thing in it.
const char* const kGood = R"({
  "format": "tbt-teacher",
  "version": 1,
  "name": "small",
  "seed": 7,
  "tolerance": 0.04,
  "target": {
    "start": {"m07.lKnee": 0.1},
    "keyframes": [
      {"time": 0.5, "mirror": true, "posture": {"m16.lShP": -1.0}},
      {"time": 1.0, "posture": {"m16.lShP": 0.0}}
    ]
  },
  "protocol": {
    "superpose": 2,
    "defaults": {"pressure": {"nominal": 0.5, "min": 0.2, "max": 0.9}, "duration": 0.3},
    "rules": [
      {"name": "fwd", "sensors": ["s61.lUpArmB"], "change": {"m16.lShP": -0.3}},
      {"name": "back", "sensors": ["s60.lUpArmF"], "change": {"m16.lShP": 0.3},
       "pressure": 0.7, "magnitude": "fixed",
       "when": {"joints": {"m07.lKnee": {"min": 0.05}}, "keyframes": [1]}},
      {"name": "both", "sensors": ["s61.lUpArmB", "s71.rUpArmB"],
       "change": {"m16.lShP": -0.3, "m19.rShP": -0.3}, "magnitude": "to_target"}
    ]
  },
  "noise": {"pressure": 0.02, "placement": 0.1, "show": 0.01, "show_fraction": [0.9, 1.0]},
  "judge": {"kind": "intent", "slack": 0.2, "notice_misplaced": 0.7},
  "limits": {"touches_per_keyframe": 12},
  "time": {"touch": 3, "undo": 2}
})";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

std::string error_of(const std::string& text) {
  auto p = parse_profile(text, "t.json", robot());
  EXPECT_FALSE(p) << "expected an error";
  return p ? std::string() : p.error().message;
}

TEST(Profile, GoodProfileResolvesNamesDefaultsMirrorAndHolds) {
  auto p = parse_profile(kGood, "t.json", robot());
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_EQ(p->name, "small");
  EXPECT_EQ(p->seed, 7u);
  EXPECT_DOUBLE_EQ(p->tolerance, 0.04);
  ASSERT_EQ(p->keyframes.size(), 2u);
  // The start, the mirror onto the right arm, and a joint not given holding its previous value.
  EXPECT_DOUBLE_EQ(p->start[motor("m07.lKnee")], 0.1);
  EXPECT_DOUBLE_EQ(p->keyframes[0].posture[motor("m16.lShP")], -1.0);
  EXPECT_DOUBLE_EQ(p->keyframes[0].posture[motor("m19.rShP")], -1.0);
  EXPECT_DOUBLE_EQ(p->keyframes[0].posture[motor("m07.lKnee")], 0.1);
  EXPECT_DOUBLE_EQ(p->keyframes[1].posture[motor("m16.lShP")], 0.0);
  EXPECT_DOUBLE_EQ(p->keyframes[1].posture[motor("m19.rShP")], -1.0);
  ASSERT_EQ(p->rules.size(), 3u);
  const Rule& fwd = p->rules[0];
  EXPECT_EQ(fwd.sensors, std::vector<int>{*robot().sensor_index("s61.lUpArmB")});
  EXPECT_DOUBLE_EQ(fwd.change[motor("m16.lShP")], -0.3);
  EXPECT_DOUBLE_EQ(fwd.nominal, 0.5);
  EXPECT_DOUBLE_EQ(fwd.max, 0.9);
  EXPECT_DOUBLE_EQ(fwd.duration, 0.3);
  EXPECT_EQ(fwd.magnitude, Magnitude::kProportional);
  const Rule& back = p->rules[1];
  EXPECT_DOUBLE_EQ(back.nominal, 0.7);
  EXPECT_EQ(back.magnitude, Magnitude::kFixed);
  ASSERT_EQ(back.when.joints.size(), 1u);
  EXPECT_EQ(back.when.keyframes, std::vector<int>{1});
  std::vector<double> q(robot().motor_count(), 0.0);
  EXPECT_FALSE(back.when.holds(q, 1)) << "knee below the condition's minimum";
  q[motor("m07.lKnee")] = 0.1;
  EXPECT_TRUE(back.when.holds(q, 1));
  EXPECT_FALSE(back.when.holds(q, 0)) << "not among the rule's keyframes";
  EXPECT_EQ(p->rules[2].sensors.size(), 2u);
  EXPECT_EQ(p->rules[2].magnitude, Magnitude::kToTarget);
  EXPECT_EQ(p->superpose, 2);
  EXPECT_EQ(p->judge, Judge::kIntent);
  EXPECT_DOUBLE_EQ(p->slack, 0.2);
  EXPECT_DOUBLE_EQ(p->notice_misplaced, 0.7);
  EXPECT_DOUBLE_EQ(p->noise.placement, 0.1);
  EXPECT_DOUBLE_EQ(p->noise.show_min, 0.9);
  EXPECT_EQ(p->touches_per_keyframe, 12);
  EXPECT_DOUBLE_EQ(p->time.touch, 3.0);
  EXPECT_DOUBLE_EQ(p->time.undo, 2.0);
  EXPECT_DOUBLE_EQ(p->time.teach, 10.0) << "the time model's defaults for fields not given";
}

TEST(Profile, MalformedJsonSaysWhere) {
  const std::string e = error_of(replaced(kGood, "\"seed\": 7,", "\"seed\": 7"));
  EXPECT_NE(e.find("t.json: malformed JSON"), std::string::npos) << e;
  EXPECT_NE(e.find("line 6"), std::string::npos) << e;
}

TEST(Profile, FormatAndVersionAreChecked) {
  EXPECT_NE(error_of(replaced(kGood, "tbt-teacher", "tbt-motion")).find("t.json:2: format"),
            std::string::npos);
  const std::string e = error_of(replaced(kGood, "\"version\": 1", "\"version\": 3"));
  EXPECT_NE(e.find("t.json:3: version: file is version 3, this build reads up to version 2"),
            std::string::npos)
      << e;
}

// Version 1 still reads, as it did: touches on the paused motion, no draft, no velocity
// condition (the profile above is version 1; so are every population profile and the four
// shipped teachers of teachers/*.json).
TEST(Profile, AVersion1ProfileStillLoadsAsBefore) {
  auto p = parse_profile(kGood, "t.json", robot());
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_FALSE(p->playback.playing);
  EXPECT_TRUE(p->draft.empty());
  for (const Rule& r : p->rules) EXPECT_TRUE(r.when.velocity.empty());
  // A rule's joint condition holds as before, at rest whatever velocity is (not) given.
  std::vector<double> q(robot().motor_count(), 0.0);
  q[static_cast<std::size_t>(motor("m07.lKnee"))] = 0.1;
  EXPECT_TRUE(p->rules[1].when.holds(q, 1));
  EXPECT_TRUE(p->rules[1].when.holds(q, 1, std::vector<double>(q.size(), 5.0)));
}

// Version 2: touches while the motion plays, a draft motion, a rule that holds only while a
// joint moves one way. A version-1 file may not use them.
TEST(Profile, Version2PlaybackDraftAndVelocityConditions) {
  std::string v2 = replaced(kGood, "\"version\": 1", "\"version\": 2");
  v2 = replaced(v2, "\"keyframes\": [", R"("draft": [
      {"time": 0.25, "posture": {"m07.lKnee": 0.6}},
      {"time": 0.75, "mirror": true, "posture": {"m16.lShP": -0.5}}
    ],
    "keyframes": [)");
  v2 = replaced(v2, R"("when": {"joints": {"m07.lKnee": {"min": 0.05}}, "keyframes": [1]})",
                R"("when": {"velocity": {"m07.lKnee": {"min": 0.3}}})");
  v2 =
      replaced(v2, R"("time": {"touch": 3, "undo": 2})",
               R"("time": {"touch": 3, "undo": 2}, "playback": {"touch": "playing", "lead": 0.8})");
  auto p = parse_profile(v2, "t.json", robot());
  ASSERT_TRUE(p) << p.error().message;
  EXPECT_TRUE(p->playback.playing);
  EXPECT_DOUBLE_EQ(p->playback.lead, 0.8);
  ASSERT_EQ(p->draft.size(), 2u);
  EXPECT_DOUBLE_EQ(p->draft[0].time, 0.25);
  const auto knee = static_cast<std::size_t>(motor("m07.lKnee"));
  const auto shoulder = static_cast<std::size_t>(motor("m16.lShP"));
  const auto right_shoulder = static_cast<std::size_t>(motor("m19.rShP"));
  EXPECT_DOUBLE_EQ(p->draft[0].posture[knee], 0.6);
  EXPECT_DOUBLE_EQ(p->draft[1].posture[knee], 0.6) << "held from the draft's previous keyframe";
  EXPECT_DOUBLE_EQ(p->draft[1].posture[shoulder], -0.5);
  EXPECT_DOUBLE_EQ(p->draft[1].posture[right_shoulder], -0.5) << "mirrored";
  const Condition& when = p->rules[1].when;
  ASSERT_EQ(when.velocity.size(), 1u);
  std::vector<double> q(robot().motor_count(), 0.0), v(q.size(), 0.0);
  EXPECT_FALSE(when.holds(q, 0)) << "at rest (paused): no velocity";
  v[knee] = 0.5;
  EXPECT_TRUE(when.holds(q, 0, v)) << "the knee bending: going down";
  v[knee] = -0.5;
  EXPECT_FALSE(when.holds(q, 0, v)) << "coming up";
  // Defaults: paused, a half-second lead.
  auto paused =
      parse_profile(replaced(v2, R"("touch": "playing", "lead": 0.8)", ""), "t.json", robot());
  ASSERT_TRUE(paused) << paused.error().message;
  EXPECT_FALSE(paused->playback.playing);
  EXPECT_DOUBLE_EQ(paused->playback.lead, 0.5);

  // Each version-2 field in a version-1 file is refused, saying so (the draft is read first).
  const std::string v1 = error_of(replaced(v2, "\"version\": 2", "\"version\": 1"));
  EXPECT_NE(v1.find("target.draft: a version-2 field (the file says \"version\": 1)"),
            std::string::npos)
      << v1;
  const std::string v1_velocity =
      replaced(kGood, R"("when": {"joints": {"m07.lKnee": {"min": 0.05}}, "keyframes": [1]})",
               R"("when": {"velocity": {"m07.lKnee": {"min": 0.3}}})");
  EXPECT_NE(error_of(v1_velocity).find("protocol.rules[1].when.velocity: a version-2 field"),
            std::string::npos)
      << error_of(v1_velocity);
  const std::string v1_playback =
      replaced(kGood, R"("time": {"touch": 3, "undo": 2})",
               R"("time": {"touch": 3, "undo": 2}, "playback": {"touch": "playing"})");
  EXPECT_NE(error_of(v1_playback).find("playback: a version-2 field"), std::string::npos)
      << error_of(v1_playback);
  // Bounds.
  EXPECT_NE(error_of(replaced(v2, "\"playing\"", "\"live\"")).find("unknown touch 'live'"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(v2, "\"lead\": 0.8", "\"lead\": 11")).find("playback.lead"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(v2, "\"time\": 0.25", "\"time\": 0")).find("target.draft[0].time"),
            std::string::npos)
      << "the start holds time 0";
  EXPECT_NE(error_of(replaced(v2, "\"time\": 0.75", "\"time\": 0.25"))
                .find("not after the previous keyframe's time"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(v2, "{\"min\": 0.3}", "{\"min\": 0.3, \"max\": 0.2}"))
                .find("needs min < max"),
            std::string::npos);
}

TEST(Profile, UnknownSensorNamesItsLineAndField) {
  const std::string e = error_of(replaced(kGood, "[\"s61.lUpArmB\"]", "[\"s99.nowhere\"]"));
  EXPECT_EQ(e, "t.json:18: protocol.rules[0].sensors[0]: no sensor 's99.nowhere' on robot '" +
                   robot().name() + "'");
}

TEST(Profile, UnknownJointInAChange) {
  const std::string e = error_of(replaced(kGood, "{\"m16.lShP\": 0.3}", "{\"m99.tail\": 0.3}"));
  EXPECT_NE(e.find("t.json:19: protocol.rules[1].change[\"m99.tail\"]: no joint 'm99.tail'"),
            std::string::npos)
      << e;
}

TEST(Profile, TargetOutsideTheJointLimits) {
  const std::string e = error_of(replaced(kGood, "\"m16.lShP\": -1.0", "\"m16.lShP\": -4.0"));
  EXPECT_NE(e.find("t.json:10: target.keyframes[0].posture[\"m16.lShP\"]: must be a number in ["),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("], not -4"), std::string::npos) << e;
}

TEST(Profile, KeyframesMustBeInTimeOrder) {
  const std::string e = error_of(replaced(kGood, "\"time\": 1.0", "\"time\": 0.5"));
  EXPECT_NE(e.find("t.json:11: target.keyframes[1].time: not after the previous keyframe's time"),
            std::string::npos)
      << e;
}

TEST(Profile, MissingFieldsNameTheEnclosingLine) {
  std::string e = error_of(replaced(kGood, "\"tolerance\": 0.04,", ""));
  EXPECT_NE(e.find("t.json:1: tolerance: missing"), std::string::npos) << e;
  e = error_of(replaced(kGood, "\"sensors\": [\"s61.lUpArmB\"], ", ""));
  EXPECT_NE(e.find("t.json:18: protocol.rules[0].sensors: missing"), std::string::npos) << e;
}

TEST(Profile, MisspeltFieldIsRefused) {
  const std::string e = error_of(replaced(kGood, "\"superpose\": 2", "\"superimpose\": 2"));
  EXPECT_NE(e.find("t.json:15: protocol.superimpose: unknown field (expected one of: superpose, "
                   "defaults, rules)"),
            std::string::npos)
      << e;
}

TEST(Profile, RangesAndEnumsAreChecked) {
  EXPECT_NE(error_of(replaced(kGood, "\"pressure\": 0.7", "\"pressure\": 1.7"))
                .find("protocol.rules[1].pressure: must be a number in [0.01, 1], not 1.7"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(kGood, "\"min\": 0.2, \"max\": 0.9", "\"min\": 0.6, \"max\": 0.9"))
                .find("protocol.defaults.pressure: needs min <= nominal <= max"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(kGood, "\"fixed\"", "\"huge\""))
                .find("protocol.rules[1].magnitude: unknown magnitude 'huge'"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(kGood, "\"intent\"", "\"mood\"")).find("judge.kind: unknown judge"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(kGood, "\"notice_misplaced\": 0.7", "\"notice_misplaced\": 1.5"))
                .find("judge.notice_misplaced"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(kGood, "\"show\": 0.01,", "\"show\": 0.01, \"perception\": 1.5,"))
                .find("noise.perception"),
            std::string::npos);
  EXPECT_NE(
      error_of(replaced(kGood, "\"notice_misplaced\": 0.7", "\"adapt\": 1")).find("judge.adapt"),
      std::string::npos);
  {
    auto p = parse_profile(replaced(replaced(kGood, "\"notice_misplaced\": 0.7",
                                             "\"notice_misplaced\": 0.7, \"adapt\": true"),
                                    "\"show\": 0.01,", "\"show\": 0.01, \"perception\": 0.15,"),
                           "t.json", robot());
    ASSERT_TRUE(p) << p.error().message;
    EXPECT_TRUE(p->adapt);
    EXPECT_DOUBLE_EQ(p->noise.perception, 0.15);
    auto plain = parse_profile(kGood, "t.json", robot());
    ASSERT_TRUE(plain);
    EXPECT_FALSE(plain->adapt) << "a profile without them sees exactly and keeps its protocol";
    EXPECT_EQ(plain->noise.perception, 0.0);
  }
  EXPECT_NE(error_of(replaced(kGood, "\"keyframes\": [1]", "\"keyframes\": [5]"))
                .find("protocol.rules[1].when.keyframes[0]: keyframe 5 does not exist"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(kGood, "{\"min\": 0.05}", "{\"min\": 0.5, \"max\": 0.1}"))
                .find("when.joints[\"m07.lKnee\"]: needs min < max"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(kGood, "\"placement\": 0.1", "\"placement\": 1.5"))
                .find("noise.placement: must be a number in [0, 1], not 1.5"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(kGood, "{\"m16.lShP\": -0.3}", "{\"m16.lShP\": 0}"))
                .find("a zero change says nothing"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(kGood, "\"name\": \"back\"", "\"name\": \"fwd\""))
                .find("duplicate rule name 'fwd'"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(kGood, "[\"s61.lUpArmB\", \"s71.rUpArmB\"]",
                              "[\"s61.lUpArmB\", \"s61.lUpArmB\"]"))
                .find("protocol.rules[2].sensors[1]: sensor given twice"),
            std::string::npos);
}

TEST(Profile, TargetNeedsExactlyOneOfKeyframesAndMotion) {
  const std::string e =
      error_of(replaced(kGood, "\"keyframes\": [\n", "\"motion\": \"m.json\", \"keyframes\": [\n"));
  EXPECT_NE(e.find("target: give exactly one of \"keyframes\" and \"motion\""), std::string::npos)
      << e;
}

TEST(Profile, TargetFromAMotionFile) {
  const auto dir = std::filesystem::temp_directory_path() / "tbt_teach_profile_test";
  std::filesystem::create_directories(dir);
  {
    std::ofstream m(dir / "wave.motion.json");
    m << R"({"format": "tbt-motion", "version": 1, "name": "wave", "joints": ["m16.lShP", "m18.lElbow"],
            "keyframes": [{"time": 0.5, "position": [-1.2, 0.0]},
                          {"time": 1.0, "position": [0.0, 0.7], "mask": [false, true]}]})";
  }
  std::string text = replaced(kGood, R"("keyframes": [
      {"time": 0.5, "mirror": true, "posture": {"m16.lShP": -1.0}},
      {"time": 1.0, "posture": {"m16.lShP": 0.0}}
    ])",
                              R"("motion": "wave.motion.json")");
  auto p = parse_profile(text, "t.json", robot(), dir);
  ASSERT_TRUE(p) << p.error().message;
  ASSERT_EQ(p->keyframes.size(), 2u);
  EXPECT_DOUBLE_EQ(p->keyframes[0].posture[motor("m16.lShP")], -1.2);
  EXPECT_DOUBLE_EQ(p->keyframes[1].posture[motor("m16.lShP")], -1.2) << "unset: held";
  EXPECT_DOUBLE_EQ(p->keyframes[1].posture[motor("m18.lElbow")], 0.7);
  // A missing file is an error of the field that names it.
  auto missing =
      parse_profile(replaced(text, "wave.motion.json", "none.motion.json"), "t.json", robot(), dir);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("target.motion: "), std::string::npos)
      << missing.error().message;
  std::filesystem::remove_all(dir);
}

TEST(Profile, ShippedTeachersLoadAndAreExpressible) {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(TBT_TEACHERS_DIR)) {
    if (entry.path().extension() != ".json") continue;
    auto p = load_profile(entry.path(), robot());
    ASSERT_TRUE(p) << p.error().message;
    EXPECT_TRUE(coverage_gaps(*p, robot()).empty()) << entry.path();
    ++count;
  }
  EXPECT_GE(count, 4) << "at least four teachers ship (teach/README.md)";
  // The teachers who touch while the motion plays (teachers/playing/, version 2).
  int playing = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(TBT_TEACHERS_DIR) + "/playing")) {
    if (entry.path().extension() != ".json") continue;
    auto p = load_profile(entry.path(), robot());
    ASSERT_TRUE(p) << p.error().message;
    EXPECT_TRUE(p->playback.playing) << entry.path();
    EXPECT_FALSE(p->draft.empty()) << entry.path();
    EXPECT_TRUE(coverage_gaps(*p, robot()).empty()) << entry.path();
    ++playing;
  }
  EXPECT_GE(playing, 2) << "a direction-dependent teacher and its control";
}

}  // namespace
}  // namespace tbt::teach
