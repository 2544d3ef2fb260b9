// Unit tests of the teacher profile's bounds that profile_fuzz checks: the target is a motion the
// editor takes (times within a day, distinct instants as the edits measure them), a profile file
// is a regular file, a refusal quotes names cut, and the rules' pressures and durations read
// right under every standard library (a Result<RuleDefaults> lost its flag under libc++ 16).
#include <gtest/gtest.h>

#include <string>

#include "tbt/core/text.hpp"
#include "tbt/teach/profile.hpp"

namespace tbt::teach {
namespace {

const robot::Description& robot() { return robot::Description::shipped(); }

std::string profile(const std::string& times = "0.5, 1.0", const std::string& joint = "m16.lShP") {
  const auto comma = times.find(',');
  return R"({"format": "tbt-teacher", "version": 1, "name": "b", "tolerance": 0.05,
    "target": {"keyframes": [{"time": )" + times.substr(0, comma) + R"(, "posture": {")" + joint +
         R"(": -0.5}}, {"time": )" + times.substr(comma + 1) + R"(, "posture": {"m16.lShP": 0}}]},
    "protocol": {"defaults": {"pressure": 0.5, "duration": 0.3},
                 "rules": [{"sensors": ["s61.lUpArmB"], "change": {"m16.lShP": -0.3},
                            "pressure": {"nominal": 0.7, "max": 0.9}, "duration": 0.5}]}})";
}

std::string error_of(const std::string& text) {
  auto p = parse_profile(text, "t.json", robot());
  return p ? std::string() : p.error().message;
}

TEST(ProfileBounds, TheRulesPressureAndDurationAreRead) {
  auto p = parse_profile(profile(), "t.json", robot());
  ASSERT_TRUE(p) << p.error().message;
  ASSERT_EQ(p->rules.size(), 1u);
  EXPECT_EQ(p->rules[0].nominal, 0.7);
  EXPECT_EQ(p->rules[0].max, 0.9);
  EXPECT_EQ(p->rules[0].min, 0.2);
  EXPECT_EQ(p->rules[0].duration, 0.5);
}

// The target becomes a motion, which refuses a keyframe past a day (the profile took 1e6 s).
TEST(ProfileBounds, ATargetKeyframePastADayIsRefused) {
  EXPECT_NE(error_of(profile("0.5, 90000")).find("target.keyframes[1].time: must be a number in"),
            std::string::npos)
      << error_of(profile("0.5, 90000"));
  EXPECT_EQ(error_of(profile("0.5, 86400")), "");
}

// 1.000001 >= 1 + 1e-6 in doubles, but the editor takes the two for one instant.
TEST(ProfileBounds, TargetKeyframesTheEditorTakesForOneInstantAreRefused) {
  EXPECT_NE(error_of(profile("1, 1.000001")).find("target.keyframes[1].time: not after"),
            std::string::npos)
      << error_of(profile("1, 1.000001"));
  EXPECT_EQ(error_of(profile("1, 1.000002")), "");
}

TEST(ProfileBounds, AProfileIsReadOnlyFromARegularFile) {
  auto p = load_profile("/dev/zero", robot());
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().message, "/dev/zero: not a regular file");
}

TEST(ProfileBounds, ARefusalQuotesAJointNameEscapedAndCut) {
  const std::string m = error_of(profile("0.5, 1.0", std::string(100000, 'j') + "\\u001b[2J"));
  EXPECT_NE(m.find("no joint 'jjjj"), std::string::npos) << m;
  EXPECT_LT(m.size(), 400u) << m;
  EXPECT_TRUE(is_valid_utf8(m));
  EXPECT_EQ(m.find('\x1b'), std::string::npos);
}

}  // namespace
}  // namespace tbt::teach
