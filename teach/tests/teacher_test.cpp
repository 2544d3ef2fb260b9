#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "tbt/teach/fast.hpp"
#include "tbt/teach/profile.hpp"
#include "tbt/teach/rng.hpp"
#include "tbt/teach/sweep.hpp"
#include "tbt/teach/teacher.hpp"

namespace tbt::teach {
namespace {

const robot::Description& robot() {
  return robot::Description::shipped();
}

int motor(const char* name) {
  return *robot().motor_index(name);
}
int sensor(const char* name) {
  return *robot().sensor_index(name);
}

// A short arm exercise with a limb-local protocol: runs in milliseconds.
const char* const kArms = R"({
  "format": "tbt-teacher", "version": 1, "name": "arms", "seed": 11, "tolerance": 0.05,
  "target": {"keyframes": [
    {"time": 0.5, "mirror": true, "posture": {"m16.lShP": -1.2}},
    {"time": 1.0, "mirror": true, "posture": {"m16.lShP": -2.0, "m18.lElbow": 0.8}},
    {"time": 1.5, "mirror": true, "posture": {"m16.lShP": -0.6, "m18.lElbow": 0.0}},
    {"time": 2.0, "mirror": true, "posture": {"m16.lShP": -1.8}},
    {"time": 2.5, "mirror": true, "posture": {"m16.lShP": 0.0}}
  ]},
  "protocol": {"rules": [
    {"name": "l-fwd", "sensors": ["s61.lUpArmB"], "change": {"m16.lShP": -0.3}},
    {"name": "l-back", "sensors": ["s60.lUpArmF"], "change": {"m16.lShP": 0.3}},
    {"name": "r-fwd", "sensors": ["s71.rUpArmB"], "change": {"m19.rShP": -0.3}},
    {"name": "r-back", "sensors": ["s70.rUpArmF"], "change": {"m19.rShP": 0.3}},
    {"name": "l-bend", "sensors": ["s65.lForearmB"], "change": {"m18.lElbow": 0.3}},
    {"name": "l-open", "sensors": ["s64.lForearmF"], "change": {"m18.lElbow": -0.3}},
    {"name": "r-bend", "sensors": ["s75.rForearmB"], "change": {"m21.rElbow": 0.3}},
    {"name": "r-open", "sensors": ["s74.rForearmF"], "change": {"m21.rElbow": -0.3}}
  ]},
  "noise": {"pressure": 0.03, "placement": 0.05, "show": 0.01, "show_fraction": [0.95, 1.0]}
})";

Profile parse(const std::string& text) {
  auto p = parse_profile(text, "test.json", robot());
  EXPECT_TRUE(p) << p.error().message;
  return p ? *p : Profile{};
}

Profile shipped(const char* file) {
  auto p = load_profile(std::string(TBT_TEACHERS_DIR) + "/" + file, robot());
  EXPECT_TRUE(p) << p.error().message;
  return p ? *p : Profile{};
}

TEST(Rng, SameSeedSameNumbersAndStreamsDiffer) {
  Rng a(5, 1), b(5, 1), c(5, 2);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const double x = a.uniform();
    EXPECT_EQ(x, b.uniform());
    EXPECT_GE(x, 0.0);
    EXPECT_LT(x, 1.0);
    differs = differs || x != c.uniform();
  }
  EXPECT_TRUE(differs);
  // Normals: mean near 0 and sd near 1 over many draws.
  double sum = 0.0, sum2 = 0.0;
  Rng n(9);
  for (int i = 0; i < 20000; ++i) {
    const double x = n.normal();
    sum += x;
    sum2 += x * x;
  }
  EXPECT_NEAR(sum / 20000, 0.0, 0.03);
  EXPECT_NEAR(std::sqrt(sum2 / 20000), 1.0, 0.03);
}

TEST(Teacher, DeterministicForASeed) {
  const Profile p = parse(kArms);
  const Config c = recommended_config();
  auto a = run_fast(p, robot(), c.options, 3);
  auto b = run_fast(p, robot(), c.options, 3);
  auto other = run_fast(p, robot(), c.options, 4);
  ASSERT_TRUE(a && b && other);
  EXPECT_EQ(a->touches, b->touches);
  EXPECT_EQ(a->taught, b->taught);
  EXPECT_EQ(a->final_error, b->final_error);
  ASSERT_EQ(a->log.size(), b->log.size());
  for (std::size_t i = 0; i < a->log.size(); ++i) {
    EXPECT_EQ(a->log[i].sensors, b->log[i].sensors);
    EXPECT_EQ(a->log[i].taught, b->log[i].taught);
    EXPECT_EQ(a->log[i].error_after, b->log[i].error_after);
  }
  // Another seed is another session (noise on the skin, the hands and the showing).
  bool same = a->log.size() == other->log.size();
  for (std::size_t i = 0; same && i < a->log.size(); ++i) {
    same = a->log[i].error_after == other->log[i].error_after;
  }
  EXPECT_FALSE(same);
}

// A keyframe whose posture is already right when the teacher reaches it (a hold: equal to the
// interpolation there) is still made, as a user clicks "add keyframe". In a motion that already
// reaches past it (a motion being revised), a keyframe put between its neighbours later would
// otherwise move it: the instant stayed interpolated and the final check found it off.
TEST(Teacher, AHoldKeyframeIsKeptWhenItsNeighboursChangeLater) {
  const char* const kHold = R"({
    "format": "tbt-teacher", "version": 1, "name": "hold", "seed": 5, "tolerance": 0.05,
    "target": {"keyframes": [
      {"time": 1.0, "posture": {"m16.lShP": -1.2}},
      {"time": 1.5, "posture": {"m16.lShP": -1.2}},
      {"time": 2.0, "posture": {"m16.lShP": -2.1}}
    ]},
    "protocol": {"rules": [
      {"name": "l-fwd", "sensors": ["s61.lUpArmB"], "change": {"m16.lShP": -0.3}},
      {"name": "l-back", "sensors": ["s60.lUpArmF"], "change": {"m16.lShP": 0.3}}
    ]},
    "noise": {"pressure": 0.0, "placement": 0.0, "show": 0.0, "show_fraction": [1.0, 1.0]}
  })";
  const Profile p = parse(kHold);
  ASSERT_EQ(p.keyframes.size(), 3u);
  FastStudio studio(robot(), recommended_config().options, p.start, p.seed);
  // The motion being revised ends at 10 s with the arm where the hold has it.
  ASSERT_TRUE(studio.seek(10.0));
  std::vector<double> end = p.start;
  end[static_cast<std::size_t>(motor("m16.lShP"))] = -1.2;
  ASSERT_TRUE(studio.set_posture(end));
  auto m = run_teacher(p, robot(), studio, p.seed);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->keyframes_within, 3u) << "final error " << m->final_error;
  EXPECT_LE(m->final_error, p.tolerance);
}

TEST(Teacher, ConvergesWithinToleranceInFastMode) {
  const Profile p = parse(kArms);
  auto m = run_fast(p, robot(), recommended_config().options, p.seed);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_LE(m->final_error, p.tolerance);
  EXPECT_EQ(m->keyframes_within, p.keyframes.size());
  EXPECT_GT(m->touches, 10u);
  EXPECT_GT(m->taught, 0u);
  EXPECT_LT(m->taught, m->touches);
  EXPECT_EQ(m->taught, m->taught_new + m->taught_misplaced + m->taught_wrong + m->taught_small +
                           m->taught_large);
  EXPECT_EQ(m->accepted + m->taught, m->touches);
  EXPECT_EQ(m->slider_joints, 0u) << "every needed change is in the protocol";
  // The shipped shoulder rules are first taught when first used: at least one "new" each.
  EXPECT_GE(m->taught_new, 4u);
}

// A studio whose robot never learns anything: every touch's response is nothing, so every touch
// is taught, and the showing alone still brings each keyframe to its target.
class DeafStudio : public Studio {
 public:
  explicit DeafStudio(std::vector<double> start) : posture_(std::move(start)) {}
  Result<std::vector<double>> seek(double) override { return posture_; }
  Result<Response> touch(std::span<const Press> presses) override {
    pressed_.emplace_back();
    for (const Press& p : presses) pressed_.back().insert(p.sensor);
    return Response{true, std::vector<double>(posture_.size(), 0.0), posture_};
  }
  Result<std::vector<double>> teach(std::span<const double> shown) override {
    for (std::size_t j = 0; j < shown.size(); ++j) posture_[j] += shown[j];
    return posture_;
  }
  Result<void> set_posture(std::span<const double> posture) override {
    posture_.assign(posture.begin(), posture.end());
    return {};
  }
  Result<void> keep_keyframe() override { return {}; }
  std::vector<std::set<int>> pressed_;

 private:
  std::vector<double> posture_;  // one instant is enough: seek keeps the last posture
};

TEST(Teacher, AStudioThatNeverLearnsGetsEveryTouchTaught) {
  Profile p = parse(kArms);
  DeafStudio studio(p.start);
  auto m = run_teacher(p, robot(), studio, 1);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->taught, m->touches);
  EXPECT_DOUBLE_EQ(m->ratio, 1.0);
  EXPECT_EQ(m->accepted, 0u);
}

// The teacher notices from the page's read-out, not from knowing its hand slipped: a studio whose
// skin reads another patch than the one pressed (and whose robot does nothing) gets every wrong
// response undone and pressed again by a teacher who always looks, and none taught; read as
// pressed, the same responses are taught.
class MisreadingStudio : public DeafStudio {
 public:
  MisreadingStudio(std::vector<double> start, bool misread)
      : DeafStudio(std::move(start)), misread_(misread) {}
  Result<Response> touch(std::span<const Press> presses) override {
    auto r = DeafStudio::touch(presses);
    for (const Press& p : presses) r->read.push_back(misread_ ? p.sensor + 1 : p.sensor);
    std::ranges::sort(r->read);
    return r;
  }

 private:
  bool misread_;
};

TEST(Teacher, NoticingIsFromTheTouchAsRead) {
  Profile p = parse(kArms);
  p.noise.placement = 0.0;  // the hand never slips: only the read-out can differ
  p.notice_misplaced = 1.0;
  p.touches_per_keyframe = 5;
  MisreadingStudio misread(p.start, true);
  auto m = run_teacher(p, robot(), misread, 1);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->misplaced, 0u);
  EXPECT_GT(m->noticed, 0u);
  EXPECT_EQ(m->taught, 0u) << "a response to a touch read elsewhere is the hand's fault";
  MisreadingStudio exact(p.start, false);
  auto n = run_teacher(p, robot(), exact, 1);
  ASSERT_TRUE(n);
  EXPECT_EQ(n->noticed, 0u);
  EXPECT_EQ(n->taught, n->touches);
}

TEST(Teacher, UsesTheSlidersWhereTheProtocolCannotExpressAChange) {
  // No rule moves the elbows: the teacher sets them by slider, one worst joint at a time.
  const Profile p = parse(R"({
    "format": "tbt-teacher", "version": 1, "name": "no-elbows", "tolerance": 0.05,
    "target": {"keyframes": [{"time": 0.5, "mirror": true,
                              "posture": {"m16.lShP": -0.9, "m18.lElbow": 0.9}}]},
    "protocol": {"rules": [
      {"name": "l-fwd", "sensors": ["s61.lUpArmB"], "change": {"m16.lShP": -0.3}},
      {"name": "r-fwd", "sensors": ["s71.rUpArmB"], "change": {"m19.rShP": -0.3}}
    ]}
  })");
  EXPECT_EQ(coverage_gaps(p, robot()),
            (std::vector<std::string>{"kf 0: m18.lElbow +", "kf 0: m21.rElbow +"}));
  DeafStudio studio(p.start);
  auto m = run_teacher(p, robot(), studio, 1);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->slider_joints, 2u);
  EXPECT_LE(m->final_error, p.tolerance);
}

TEST(Teacher, SuperposesInstructionsButNeverPressesACombinationByAccident) {
  // Both arms forward by one touch on both upper arms would be superposition — but pressing both
  // means something else in this protocol, so the teacher presses them one at a time; both
  // elbows have no combination and are bent by one touch on both forearms.
  const Profile p = parse(R"({
    "format": "tbt-teacher", "version": 1, "name": "pairs", "tolerance": 0.05,
    "target": {"keyframes": [
      {"time": 0.5, "mirror": true, "posture": {"m16.lShP": -0.9}},
      {"time": 1.0, "mirror": true, "posture": {"m18.lElbow": 0.9}}]},
    "protocol": {"superpose": 2, "rules": [
      {"name": "l-fwd", "sensors": ["s61.lUpArmB"], "change": {"m16.lShP": -0.3}},
      {"name": "r-fwd", "sensors": ["s71.rUpArmB"], "change": {"m19.rShP": -0.3}},
      {"name": "both", "sensors": ["s61.lUpArmB", "s71.rUpArmB"], "change": {"m03.waistP": 0.2}},
      {"name": "l-bend", "sensors": ["s65.lForearmB"], "change": {"m18.lElbow": 0.3}},
      {"name": "r-bend", "sensors": ["s75.rForearmB"], "change": {"m21.rElbow": 0.3}}
    ]}
  })");
  DeafStudio studio(p.start);
  ASSERT_TRUE(run_teacher(p, robot(), studio, 1));
  bool forearms_together = false;
  for (const std::set<int>& s : studio.pressed_) {
    EXPECT_FALSE(s.contains(sensor("s61.lUpArmB")) && s.contains(sensor("s71.rUpArmB")));
    forearms_together = forearms_together || (s.contains(sensor("s65.lForearmB")) &&
                                              s.contains(sensor("s75.rForearmB")));
  }
  EXPECT_TRUE(forearms_together);
}

TEST(FastStudio, APressBecomesTheEpisodeTheInterpreterWouldSee) {
  FastStudio studio(robot(), recommended_config().options,
                    std::vector<double>(robot().motor_count(), 0.0), 1);
  ASSERT_TRUE(studio.seek(0.5));
  const int arm = sensor("s61.lUpArmB");
  // Too light to start an episode (under the 0.05 on-threshold).
  const Press light[] = {{arm, 0.03, 0.3}};
  auto r = studio.touch(light);
  ASSERT_TRUE(r);
  EXPECT_FALSE(r->seen);
  // A real press: seen; the robot knows nothing yet, so nothing moves.
  const Press press[] = {{arm, 0.5, 0.3}};
  r = studio.touch(press);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->seen);
  EXPECT_TRUE(std::ranges::all_of(r->change, [](double c) { return c == 0.0; }));
  std::vector<double> shown(robot().motor_count(), 0.0);
  shown[motor("m16.lShP")] = -0.3;
  auto after = studio.teach(shown);
  ASSERT_TRUE(after);
  EXPECT_DOUBLE_EQ((*after)[motor("m16.lShP")], -0.3);
  // The example holds the peak over the baseline: the pressure, give or take the skin's noise.
  auto e = studio.interpreter().examples().get(1);
  ASSERT_TRUE(e);
  EXPECT_NEAR(e->touch[arm], 0.5, 0.03);
  EXPECT_EQ(std::ranges::count_if(e->touch, [](float t) { return t > 0.0f; }), 1)
      << "noise on untouched sensors never enters the pattern";
  EXPECT_DOUBLE_EQ(e->change[motor("m16.lShP")], -0.3);
  // The same press again: the taught change, at the posture that has moved since (the context).
  r = studio.touch(press);
  ASSERT_TRUE(r && r->seen);
  EXPECT_LT(r->change[motor("m16.lShP")], -0.1);
  // The keyframe at the playhead holds the result, as in the editor.
  ASSERT_EQ(studio.motion().keyframes().size(), 2u);
  EXPECT_DOUBLE_EQ(studio.motion().keyframes()[1].time, 0.5);
}

TEST(FastStudio, SaysWhatAnsweredEachTouch) {
  // The per-touch log's "answered": a taught pattern, a part derived from one, a split guess.
  FastStudio studio(robot(), recommended_config().options,
                    std::vector<double>(robot().motor_count(), 0.0), 1);
  ASSERT_TRUE(studio.seek(0.5));
  const int left = sensor("s61.lUpArmB"), right = sensor("s71.rUpArmB");
  const Press both[] = {{left, 0.5, 0.3}, {right, 0.5, 0.3}};
  const Press left_alone[] = {{left, 0.5, 0.3}};
  const Press right_alone[] = {{right, 0.5, 0.3}};
  auto r = studio.touch(both);
  ASSERT_TRUE(r && r->seen);
  EXPECT_EQ(r->answered, "nothing");
  std::vector<double> shown(robot().motor_count(), 0.0);
  shown[motor("m16.lShP")] = -0.2;
  shown[motor("m19.rShP")] = -0.2;
  ASSERT_TRUE(studio.teach(shown));
  r = studio.touch(both);
  ASSERT_TRUE(r && r->seen);
  EXPECT_EQ(r->answered, "taught");
  r = studio.touch(left_alone);  // known only inside the pair: its share of it
  ASSERT_TRUE(r && r->seen);
  EXPECT_EQ(r->answered, "split");
  std::ranges::fill(shown, 0.0);
  shown[motor("m16.lShP")] = -0.2;
  ASSERT_TRUE(studio.teach(shown));
  r = studio.touch(right_alone);  // the pair less the left, taught alone
  ASSERT_TRUE(r && r->seen);
  EXPECT_EQ(r->answered, "part");
  EXPECT_LT(r->change[motor("m19.rShP")], -0.1);
}

// accept_inferred: a split guess the teacher let stand (it touched again without the pedal or a
// slider) is taught as an example of its own; one taken back by a slider is not.
TEST(FastStudio, AnInferredResponseLeftStandingIsTaught) {
  interp::Options options = recommended_config().options;
  options.accept_inferred = true;
  FastStudio studio(robot(), options, std::vector<double>(robot().motor_count(), 0.0), 1);
  ASSERT_TRUE(studio.seek(0.5));
  const int left = sensor("s61.lUpArmB"), right = sensor("s71.rUpArmB");
  const Press both[] = {{left, 0.5, 0.3}, {right, 0.5, 0.3}};
  const Press left_alone[] = {{left, 0.5, 0.3}};
  const Press right_alone[] = {{right, 0.5, 0.3}};
  ASSERT_TRUE(studio.touch(both));
  std::vector<double> shown(robot().motor_count(), 0.0);
  shown[motor("m16.lShP")] = -0.2;
  shown[motor("m19.rShP")] = -0.2;
  ASSERT_TRUE(studio.teach(shown));
  EXPECT_EQ(studio.interpreter().examples().size(), 1u);
  auto r = studio.touch(left_alone);
  ASSERT_TRUE(r && r->seen);
  EXPECT_EQ(r->answered, "split");
  ASSERT_TRUE(studio.set_posture(r->posture));  // a slider moved: not left as it answered
  r = studio.touch(right_alone);
  ASSERT_TRUE(r && r->seen);
  EXPECT_EQ(r->answered, "split");
  EXPECT_EQ(studio.interpreter().examples().size(), 1u) << "the left guess was edited after";
  const std::vector<double> guessed = r->change;
  ASSERT_TRUE(studio.seek(1.0));  // moved on: the right guess stood
  ASSERT_EQ(studio.interpreter().examples().size(), 2u);
  r = studio.touch(right_alone);
  ASSERT_TRUE(r && r->seen);
  EXPECT_EQ(r->answered, "taught") << "the accepted guess now answers as taught";
  EXPECT_NEAR(r->change[motor("m19.rShP")], guessed[motor("m19.rShP")], 0.02);
}

TEST(FastStudio, SolesCarryTheWeightAndNeedTheSupportMargin) {
  FastStudio studio(robot(), recommended_config().options,
                    std::vector<double>(robot().motor_count(), 0.0), 2);
  ASSERT_TRUE(studio.seek(0.5));
  const int heel = sensor("s16.lHeelIn");
  const Press weak[] = {{heel, 0.15, 0.3}};  // over the threshold, under threshold + margin
  auto r = studio.touch(weak);
  ASSERT_TRUE(r);
  EXPECT_FALSE(r->seen);
  const Press firm[] = {{heel, 0.5, 0.3}};
  r = studio.touch(firm);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->seen);
}

// The evaluation's claims, on the shipped limb-local teacher with the recommended default.
TEST(Evaluation, TaughtPerTouchFallsOverTheSessionForTheDefault) {
  const Profile p = shipped("limb_local.json");
  auto m = run_fast(p, robot(), recommended_config().options, p.seed);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_LE(m->final_error, p.tolerance);
  EXPECT_GT(m->ratio_first_quarter, 0.0);
  EXPECT_LT(m->ratio_last_quarter, 0.5 * m->ratio_first_quarter)
      << "Q1 " << m->ratio_first_quarter << " Q4 " << m->ratio_last_quarter;
}

// A teacher who looks at the page's touch read-out undoes a wrong response to a misplaced press
// and presses again: no teaching for the neighbour, and (on this session) fewer teachings in all.
TEST(Teacher, NoticingAMisplacedPressUndoesItInsteadOfTeachingIt) {
  Profile p = shipped("limb_local.json");
  p.notice_misplaced = 0.0;
  auto blind = run_fast(p, robot(), recommended_config().options, p.seed);
  p.notice_misplaced = 1.0;
  auto looking = run_fast(p, robot(), recommended_config().options, p.seed);
  ASSERT_TRUE(blind && looking);
  EXPECT_EQ(blind->noticed, 0u);
  EXPECT_GT(blind->taught_misplaced, 0u);
  EXPECT_GT(looking->noticed, 0u);
  EXPECT_EQ(looking->taught_misplaced, 0u);
  std::size_t misplaced_taught = 0;
  for (const TouchRecord& r : looking->log) {
    if (r.misplaced && r.taught) ++misplaced_taught;
    if (r.why == "noticed") {
      EXPECT_TRUE(r.misplaced);
      EXPECT_FALSE(r.taught);
    }
  }
  EXPECT_EQ(misplaced_taught, 0u);
  EXPECT_LE(looking->final_error, p.tolerance);
  EXPECT_LT(looking->taught, blind->taught);
}

// The adapting teacher changes its protocol once a superposition with an instruction the robot
// did not know had to be taught: from then on it presses an unknown instruction alone and
// superposes only instructions the robot has shown it knows (kept, or taught alone).
TEST(Teacher, AnAdaptingTeacherPressesNewInstructionsAlone) {
  Profile p = shipped("combo.json");
  ASSERT_GE(p.superpose, 2);
  p.adapt = true;
  auto m = run_fast(p, robot(), recommended_config().options, p.seed);
  ASSERT_TRUE(m) << m.error().message;
  std::set<std::string> known;
  bool cautious = false;
  std::size_t superposed_after = 0;
  for (const TouchRecord& r : m->log) {
    std::vector<std::string> rules;
    std::stringstream list(r.rules);
    for (std::string name; std::getline(list, name, '+');) rules.push_back(name);
    const bool all_known =
        std::ranges::all_of(rules, [&](const std::string& n) { return known.contains(n); });
    if (cautious && rules.size() > 1) {
      EXPECT_TRUE(all_known) << "touch " << r.index << " superposes an unknown one: " << r.rules;
      ++superposed_after;
    }
    if (r.misplaced) continue;
    const bool kept = !r.taught && r.why.empty();
    if (kept || (r.taught && rules.size() == 1)) known.insert(rules.begin(), rules.end());
    if (r.taught && rules.size() > 1 && !all_known) cautious = true;
  }
  EXPECT_TRUE(cautious) << "this session never superposed an unknown instruction";
  EXPECT_GT(superposed_after, 0u) << "it should still superpose the known ones";
  EXPECT_LE(m->final_error, p.tolerance);
}

// A teacher who judges by eye (perception: a Weber fraction of each joint's error) decides on
// what it sees; the same seed sees the same, and an exact eye is the simulator's truth.
TEST(Teacher, PerceptionNoiseChangesWhatTheTeacherDecides) {
  Profile p = shipped("limb_local.json");
  auto exact = run_fast(p, robot(), recommended_config().options, p.seed);
  p.noise.perception = 0.2;
  auto eye = run_fast(p, robot(), recommended_config().options, p.seed);
  auto again = run_fast(p, robot(), recommended_config().options, p.seed);
  ASSERT_TRUE(exact && eye && again);
  EXPECT_EQ(eye->touches, again->touches);
  EXPECT_EQ(eye->taught, again->taught);
  EXPECT_EQ(eye->final_error, again->final_error);
  EXPECT_NE(eye->touches, exact->touches);
  EXPECT_LE(exact->final_error, p.tolerance);
  // It stops where the error looks within tolerance: a joint may truly be a little out, never
  // by more than the eye's error allows at five standard deviations.
  EXPECT_GT(eye->final_error, 0.0);
  EXPECT_LE(eye->final_error, p.tolerance * std::exp(5.0 * 0.2));
}

TEST(Evaluation, DefaultNeedsMarkedlyFewerTeachingsThanTheNaiveKernel) {
  const Profile p = shipped("limb_local.json");
  auto tbt = run_fast(p, robot(), recommended_config().options, p.seed);
  auto naive = run_fast(p, robot(), make_config("naive")->options, p.seed);
  ASSERT_TRUE(tbt && naive);
  EXPECT_LT(static_cast<double>(tbt->taught), 0.6 * static_cast<double>(naive->taught))
      << "default " << tbt->taught << " naive " << naive->taught;
}

// The protocol read exactly: the rules the pressed sensors make, a combination before its parts,
// conditions on the posture, proportional to the mean pressure, within the joint limits.
TEST(Protocol, ReadsTheRulesThePressedSensorsMake) {
  const Profile p = parse(R"({
    "format": "tbt-teacher", "version": 1, "name": "read", "tolerance": 0.05,
    "target": {"keyframes": [{"time": 0.5, "posture": {"m16.lShP": -1.0}}]},
    "protocol": {"defaults": {"pressure": 0.5}, "rules": [
      {"name": "l-fwd", "sensors": ["s61.lUpArmB"], "change": {"m16.lShP": -0.3}},
      {"name": "r-fwd", "sensors": ["s71.rUpArmB"], "change": {"m19.rShP": -0.3}},
      {"name": "both", "sensors": ["s61.lUpArmB", "s71.rUpArmB"], "change": {"m03.waistP": 0.2}},
      {"name": "nod", "sensors": ["s80.headTopF"], "change": {"m01.neckP": 0.1},
       "magnitude": "fixed", "when": {"joints": {"m07.lKnee": {"max": 0.35}}}},
      {"name": "squat", "sensors": ["s80.headTopF"], "change": {"m07.lKnee": 0.3},
       "magnitude": "fixed", "when": {"joints": {"m07.lKnee": {"min": 0.35}}}}
    ]}
  })");
  const std::vector<double> standing(robot().motor_count(), 0.0);
  const auto read = [&](std::vector<Press> presses, const std::vector<double>& at) {
    return read_protocol(p, robot(), presses, at);
  };
  const int l = sensor("s61.lUpArmB"), r = sensor("s71.rUpArmB"), head = sensor("s80.headTopF");
  // One rule, proportional: 0.25 of a 0.5 nominal is half the change.
  std::vector<double> got = read({{l, 0.25, 0.3}}, standing);
  EXPECT_NEAR(got[motor("m16.lShP")], -0.15, 1e-12);
  // Both arms: the combination alone, at the mean pressure (0.75 / 0.5 = 1.5 x).
  got = read({{l, 0.5, 0.3}, {r, 1.0, 0.3}}, standing);
  EXPECT_NEAR(got[motor("m03.waistP")], 0.3, 1e-12);
  EXPECT_EQ(got[motor("m16.lShP")], 0.0);
  EXPECT_EQ(got[motor("m19.rShP")], 0.0);
  // The same touch means one thing standing and another squatting; fixed: whatever the pressure.
  got = read({{head, 0.9, 0.3}}, standing);
  EXPECT_NEAR(got[motor("m01.neckP")], 0.1, 1e-12);
  std::vector<double> squatting = standing;
  squatting[motor("m07.lKnee")] = 0.5;
  got = read({{head, 0.2, 0.3}}, squatting);
  EXPECT_NEAR(got[motor("m07.lKnee")], 0.3, 1e-12);
  EXPECT_EQ(got[motor("m01.neckP")], 0.0);
  // A sensor no rule names means nothing; the joint limits hold.
  got = read({{sensor("s83.chin"), 0.5, 0.3}}, standing);
  EXPECT_TRUE(std::ranges::all_of(got, [](double v) { return v == 0.0; }));
  std::vector<double> at_limit = standing;
  at_limit[motor("m16.lShP")] =
      robot().motor_joint(static_cast<std::size_t>(motor("m16.lShP"))).lower + 0.1;
  got = read({{l, 0.5, 0.3}}, at_limit);
  EXPECT_NEAR(got[motor("m16.lShP")], -0.1, 1e-12);
}

// Against the protocol read exactly the teacher teaches mostly what no reader of its protocol
// could know (a neighbouring patch): the floor under every interpreter configuration. (The hand
// may press a little harder than meant, so now and then a response is too large or spoils a joint.)
TEST(Protocol, IsTheFloorUnderTheDefault) {
  const Profile p = shipped("limb_local.json");
  auto floor = run_fast(p, robot(), {}, p.seed, {}, {}, /*protocol=*/true);
  auto m = run_fast(p, robot(), recommended_config().options, p.seed);
  ASSERT_TRUE(floor && m);
  EXPECT_EQ(floor->keyframes_within, p.keyframes.size());
  EXPECT_EQ(floor->taught_small, 0u) << "the protocol's meaning is never too small for it";
  EXPECT_LE(floor->taught_wrong + floor->taught_large, 3u);
  EXPECT_GT(floor->taught_new + floor->taught_misplaced, 0u)
      << "presses on neighbouring patches mean nothing to it";
  EXPECT_LT(floor->taught, m->taught / 3);
}

TEST(Sweep, MatrixOutputsAndBest) {
  const Profile p = parse(kArms);
  const std::vector<Config> configs = {recommended_config(), *make_config("naive")};
  auto rows = run_sweep({p}, robot(), configs, 2, 2);
  ASSERT_TRUE(rows) << rows.error().message;
  ASSERT_EQ(rows->size(), 4u);
  EXPECT_EQ((*rows)[0].config, "tbt-avg+derive+split+share+near+undamped+majority+complete+accept");
  EXPECT_EQ((*rows)[0].seed, p.seed);
  EXPECT_EQ((*rows)[1].seed, p.seed + 1);
  EXPECT_EQ((*rows)[2].config, "naive");
  // Threads or not, a row is the same run as alone.
  auto alone = run_fast(p, robot(), configs[0].options, p.seed + 1);
  EXPECT_EQ((*rows)[1].metrics.taught, alone->taught);
  const std::string csv = runs_csv(*rows);
  EXPECT_EQ(std::ranges::count(csv, '\n'), 5);
  // Read back (to summarise again without running): the counts exactly, the rest as printed.
  auto back = parse_runs_csv(csv, {p});
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_EQ(back->size(), rows->size());
  for (std::size_t i = 0; i < rows->size(); ++i) {
    EXPECT_EQ((*back)[i].config, (*rows)[i].config);
    EXPECT_EQ((*back)[i].seed, (*rows)[i].seed);
    EXPECT_EQ((*back)[i].metrics.taught, (*rows)[i].metrics.taught);
    EXPECT_EQ((*back)[i].metrics.taught_small, (*rows)[i].metrics.taught_small);
    EXPECT_NEAR((*back)[i].metrics.final_error, (*rows)[i].metrics.final_error, 1e-4);
    EXPECT_EQ((*back)[i].metrics.noticed, (*rows)[i].metrics.noticed);
    EXPECT_NEAR((*back)[i].metrics.corrections_per_touch, (*rows)[i].metrics.corrections_per_touch,
                1e-4);
    EXPECT_GE((*rows)[i].metrics.corrections_per_touch, (*rows)[i].metrics.ratio);
    EXPECT_EQ((*back)[i].metrics.first_uses, (*rows)[i].metrics.first_uses);
    // The first touch presses a rule for the first time; no touch can press more new rules than
    // the protocol has.
    EXPECT_GE((*rows)[i].metrics.first_uses, 1u);
    EXPECT_LE((*rows)[i].metrics.first_uses, p.rules.size());
    EXPECT_DOUBLE_EQ((*back)[i].tolerance, p.tolerance);
  }
  EXPECT_FALSE(parse_runs_csv("header\ntbt,arms,1,2\n", {p})) << "too few fields";
  std::string stranger = "header\ntbt,nobody,1";
  for (int i = 0; i < 22; ++i) stranger += ",0";
  EXPECT_FALSE(parse_runs_csv(stranger, {p})) << "a teacher not among the profiles";
  // (On a session this short the kernels hardly differ: no claim about which is best here.)
  const BestConfig best_of = best_config(*rows, configs);
  const std::string& best = best_of.name;
  EXPECT_TRUE(best == "tbt-avg+derive+split+share+near+undamped+majority+complete+accept" ||
              best == "naive")
      << best;
  const std::string md = summary_markdown(*rows, configs, {p}, best);
  EXPECT_NE(md.find("### Teacher `arms`"), std::string::npos);
  EXPECT_NE(md.find("| **" + best + "** |"), std::string::npos);
  const auto curves = learning_curves(*rows, 5);
  EXPECT_EQ(curves.size(), 2u * 5u);
  EXPECT_DOUBLE_EQ(curves.back().percent, 100.0);
  auto svg = curves_svg(curves, "arms", {"tbt+residual", "naive"});
  ASSERT_TRUE(svg) << svg.error().message;
  EXPECT_NE(svg->find("<svg"), std::string::npos);
  EXPECT_EQ(
      make_config("tbt", {.residual = true, .gamma = 0.001, .symmetry = true, .balance = true})
          ->name,
      "tbt+residual+gamma+symmetry+balance");
  EXPECT_FALSE(make_config("fancy"));
  const std::vector<Config> all = standard_configs(0.001);
  EXPECT_EQ(all.size(), 5u * 9u + 3u + 2u + 2u + 2u + 1u + 4u + 6u + 1u + 1u);
  EXPECT_EQ(all[all.size() - 13].name, "tbt-avg+derive+cog");
  EXPECT_TRUE(all[all.size() - 13].options.cog_velocity);
  EXPECT_EQ(all[all.size() - 12].name, "tbt-avg+derive+refresh");
  EXPECT_EQ(all[all.size() - 11].name, "tbt-avg+derive+split");
  EXPECT_EQ(all[all.size() - 10].name, "tbt-avg+derive+share");
  EXPECT_EQ(all[all.size() - 9].name, "tbt-avg+derive+split+share");
  EXPECT_TRUE(all[all.size() - 9].options.split_parts && all[all.size() - 9].options.share_parts);
  EXPECT_FALSE(all[all.size() - 9].options.near_patches);
  EXPECT_EQ(all[all.size() - 8].name, "tbt-avg+near");
  EXPECT_TRUE(all[all.size() - 8].options.near_patches &&
              !all[all.size() - 8].options.derive_parts);
  // Every name without "+undamped" damps as the design does, every one without "+majority" lets
  // every example answer: it means what it meant before.
  EXPECT_EQ(all[all.size() - 7].name, "tbt-avg+derive+split+share+near");
  EXPECT_TRUE(all[all.size() - 7].options.damp_unexplained);
  EXPECT_FALSE(all[all.size() - 7].options.majority_meaning);
  EXPECT_EQ(all[all.size() - 6].name, "tbt-avg+derive+split+share+near+undamped");
  EXPECT_FALSE(all[all.size() - 6].options.damp_unexplained);
  EXPECT_FALSE(all[all.size() - 6].options.majority_meaning);
  EXPECT_EQ(all[all.size() - 5].name, "tbt-avg+derive+split+share+near+undamped+majority");
  EXPECT_TRUE(all[all.size() - 5].options.majority_meaning);
  EXPECT_FALSE(all[all.size() - 5].options.complete_patterns);
  EXPECT_EQ(all[all.size() - 4].name, "tbt-avg+derive+split+share+near+undamped+majority+complete");
  EXPECT_TRUE(all[all.size() - 4].options.complete_patterns);
  EXPECT_FALSE(all[all.size() - 4].options.accept_inferred);
  EXPECT_EQ(all[all.size() - 3].name,
            "tbt-avg+derive+split+share+near+undamped+majority+complete+accept");
  EXPECT_TRUE(all[all.size() - 3].options.accept_inferred);
  EXPECT_EQ(all[all.size() - 3].options.describe(), recommended_config().options.describe());
  // The push prior on top of the default it was measured against, last before the floor; not a
  // default.
  EXPECT_EQ(all[all.size() - 2].name,
            "tbt-avg+derive+split+share+near+undamped+majority+complete+push");
  EXPECT_TRUE(all[all.size() - 2].options.push_prior);
  EXPECT_FALSE(recommended_config().options.push_prior);
  EXPECT_FALSE(make_config("naive", {.majority = true}))
      << "only the averaging kernel takes the majority meaning";
  EXPECT_FALSE(make_config("tbt-norm", {.derive_parts = true, .undamped = true}))
      << "only the averaging kernel answers undamped";
  EXPECT_FALSE(all[all.size() - 12].options.split_parts || all[all.size() - 12].options.share_parts)
      << "+derive alone is derived parts without the split";
  EXPECT_FALSE(make_config("tbt-avg", {.split_parts = true})) << "a split needs derived parts";
  EXPECT_FALSE(make_config("tbt-avg", {.complete = true})) << "completing needs near patches";
  EXPECT_EQ(make_config("tbt-avg", {.near_patches = true, .complete = true})->name,
            "tbt-avg+near+complete");
  EXPECT_FALSE(make_config("protocol", {.cog_velocity = true}))
      << "the protocol reader has no context";
  EXPECT_EQ(make_config("tbt-avg", {.decompose = true, .derive_parts = true})->name,
            "tbt-avg+decompose+derive");
  EXPECT_EQ(make_config("tbt-avg", {.decompose = true, .pattern_scales = true})->name,
            "tbt-avg+decompose+pscale");
  EXPECT_FALSE(make_config("tbt-norm", {.pattern_scales = true}))
      << "pattern scales are the averaging kernel's";
  EXPECT_EQ(make_config("tbt-avg", {.decompose = true})->name, "tbt-avg+decompose");
  EXPECT_FALSE(make_config("tbt", {.decompose = true}))
      << "decompose needs a kernel that superposes whole";
  EXPECT_EQ(all.back().name, "protocol");
  EXPECT_TRUE(all.back().protocol);
  EXPECT_FALSE(make_config("protocol", {.residual = true})) << "no refinements";
}

}  // namespace
// The summary says plainly when no configuration qualifies (it once called the fewest teachings
// "best among those with >= 90 % of runs within 1.5 x tolerance" at 80 %).
TEST(Sweep, BestConfigSaysWhenNoneQualifies) {
  auto rows_of = [](const std::string& config, int runs, int within, std::size_t taught) {
    std::vector<RunRow> rows;
    for (int i = 0; i < runs; ++i) {
      RunRow r;
      r.config = config;
      r.teacher = "t";
      r.tolerance = 0.01;
      r.seed = static_cast<std::uint64_t>(i);
      r.metrics.taught = taught;
      r.metrics.final_error = i < within ? 0.01 : 0.1;
      rows.push_back(r);
    }
    return rows;
  };
  const std::vector<Config> configs = {{"a", {}, false}, {"b", {}, false}, {"floor", {}, true}};
  std::vector<RunRow> rows = rows_of("a", 10, 8, 5);
  for (auto& r : rows_of("b", 10, 6, 1)) rows.push_back(r);
  for (auto& r : rows_of("floor", 10, 10, 0)) rows.push_back(r);
  BestConfig none = best_config(rows, configs);
  EXPECT_FALSE(none.qualified);
  EXPECT_EQ(none.name, "a") << "the most runs within, not the fewest teachings";
  EXPECT_EQ(none.within, 8);
  EXPECT_NE(best_config_sentence(none).find("No configuration had"), std::string::npos);
  EXPECT_NE(best_config_sentence(none).find("8 of 10"), std::string::npos);
  for (auto& r : rows_of("c", 10, 9, 9)) rows.push_back(r);
  std::vector<Config> more = configs;
  more.push_back({"c", {}, false});
  BestConfig c = best_config(rows, more);
  EXPECT_TRUE(c.qualified);
  EXPECT_EQ(c.name, "c") << "qualified beats fewer teachings";
  EXPECT_EQ(best_config_sentence(c).find("No configuration"), std::string::npos);
}

// Generated teachers (teach/population) are named <kind>-<seed> and summed by kind.
TEST(Sweep, AGeneratedTeachersKindIsItsNameWithoutTheSeed) {
  EXPECT_EQ(teacher_kind("crossed-2001"), "crossed");
  EXPECT_EQ(teacher_kind("limb-local-1000"), "limb-local");
  EXPECT_EQ(teacher_kind("limb-local"), "") << "a shipped teacher has no kind";
  EXPECT_EQ(teacher_kind("head-squat"), "");
  EXPECT_EQ(teacher_kind("-12"), "");
  EXPECT_EQ(teacher_kind("x-"), "");
}

}  // namespace tbt::teach
