#pragma once
// A simulated teacher is data: a profile file (JSON, "format": "tbt-teacher", "version": 2 (1 still
// reads: version 2 added touches while the motion plays, a draft motion and velocity conditions);
// the fields are documented in teach/README.md) giving the target motion, the touch protocol (which
// sensors, pressed how hard and how long, mean which joint changes, possibly only in some
// postures or keyframes, alone or in combination), the tolerance, the noise and a seed.
//
// Parsing resolves every sensor and joint name against a robot description, so a profile that
// loads is one the teacher can play; each error names the file, the line and the field, e.g.
//   "limb.json:41: protocol.rules[3].sensors[0]: no sensor 's99.x' on robot 'm3neony'".
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/interp/refine.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::teach {

inline constexpr std::string_view kProfileFormat = "tbt-teacher";
// 2: "playback" (touches while the motion plays), "target.draft" (the motion before teaching) and
// "when.velocity" (a rule that holds only while the robot moves a joint one way). A version-1
// file reads as before and may not use them.
inline constexpr int kProfileVersion = 2;

// How the size of a rule's change is chosen for one touch.
enum class Magnitude {
  // The teacher presses harder for a bigger change: the meaning is `change` x pressure / nominal
  // (the papers' first criterion), the pressure chosen for the change wanted now.
  kProportional,
  // Always the nominal pressure, always meaning one `change` step (less on the last step: the
  // teacher then wants only what is left, but presses just the same).
  kFixed,
  // Nominal pressure, meaning "move these joints to where they should be": the change wanted is
  // the remaining error on the rule's joints (capped at the rule's change x max / nominal), so
  // the same touch means different amounts at different times.
  kToTarget,
};

// When a rule applies: every listed joint within its range, every listed joint's velocity within
// its range and, if keyframes are listed, the keyframe being developed among them. Empty: always.
struct Condition {
  struct JointRange {
    int motor = -1;
    double min = -1e300;
    double max = 1e300;
  };
  std::vector<JointRange> joints;
  // rad/s: the joint's velocity at the touch instant in the motion as it plays (the robot going
  // down or coming up); every velocity is 0 at a touch on the paused motion. Version 2.
  std::vector<JointRange> velocity;
  std::vector<int> keyframes;  // indices into Profile::keyframes
  // `velocity`: per motor, rad/s; empty: at rest (every joint 0).
  bool holds(const std::vector<double>& posture, int keyframe,
             std::span<const double> velocity = {}) const;
};

struct Rule {
  std::string name;
  std::vector<int> sensors;    // pressed together (two or more: a combination), sensor indices
  std::vector<double> change;  // per motor, rad, meant at the nominal pressure
  double nominal = 0.6;        // pressure, fraction of the sensor's full scale
  double min = 0.2;
  double max = 1.0;
  double duration = 0.4;  // s the press is held
  Magnitude magnitude = Magnitude::kProportional;
  Condition when;
};

enum class Judge {
  // Wrong when the response differs from the intended change by more than the tolerance (plus
  // `slack` x the intended change's largest component) on any joint, goes against it, or brings
  // the posture no nearer the target (a step the size of the tolerance that did nothing is still
  // wrong).
  kIntent,
  // Right when the posture came at least `min_progress` of the way towards the target that the
  // intended change would have brought it (in the length of the error vector) and no joint is
  // spoilt (out of tolerance and farther from its target than before by more than half the
  // tolerance): the teacher looks at the robot, not at the change vector.
  kOutcome,
};

struct Noise {
  double pressure = 0.0;   // standard deviation of the pressure actually applied, fraction of FS
  double placement = 0.0;  // probability that a pressed sensor is a neighbour of the intended one
  double show = 0.0;       // standard deviation per joint of the shown change, rad
  double show_min = 1.0;   // the shown change is the intended one scaled uniformly in [min, max]
  double show_max = 1.0;
  // Relative spread of each joint's error as the teacher sees it (a Weber fraction: a person
  // judges a difference by eye in proportion to its size): seen = true x exp(N(0, perception)),
  // so 0.2 sees an error of 0.1 rad as about 0.1 +- 0.02, never the wrong way, and an exact joint
  // as exact. Drawn anew at every look; 0: the simulator's truth.
  double perception = 0.0;
};

// A crude model of the teacher's time, for comparing with setting every joint by sliders (the
// papers: a jump motion in 17 minutes by touch against 40 with a keyframe editor).
struct TimeModel {
  double touch = 4.0;             // s per touch (find the place, press, look)
  double teach = 10.0;            // s per teaching (pedal, settle on what to show)
  double teach_per_joint = 3.0;   // s per joint moved while showing
  double slider_per_joint = 6.0;  // s per joint set by a slider in a keyframe editor
  double per_keyframe = 5.0;      // s to go to a keyframe instant (both ways of working)
  double undo = 3.0;              // s to undo a response seen to come from a misplaced finger
                                  // (the press again is one more touch)
};

struct TargetKeyframe {
  double time = 0.0;
  std::vector<double> posture;  // per motor, rad (joints not given hold the start posture)
};

// Where the teacher's touches happen (version 2; teach/README.md, "Touching while the motion
// plays").
struct Playback {
  // false: at the paused keyframe instant (version 1's only way). true: the teacher plays the
  // motion and touches the robot as it passes each target keyframe's instant; the playback stops
  // at the touch, the response is applied there, the pedal teaches there, and every further
  // press at that instant is made during a replay.
  bool playing = false;
  double lead = 0.5;  // s of playback before the touch instant (from 0 at the earliest)
};

struct Profile {
  std::string name;
  std::string description;
  std::filesystem::path source;  // the file it came from (empty for text)
  std::uint64_t seed = 1;
  double tolerance = 0.05;    // rad, per joint
  std::vector<double> start;  // per motor: the posture of the motion before teaching
  // More keyframes of the motion before teaching, after the start's at 0 (version 2): a rough
  // version the teacher refines, so that the motion already moves where it is touched.
  std::vector<TargetKeyframe> draft;
  std::vector<TargetKeyframe> keyframes;
  Playback playback;
  std::vector<Rule> rules;
  int superpose = 1;  // at most this many rules pressed together in one touch (disjoint sensors)
  Noise noise;
  Judge judge = Judge::kOutcome;
  double slack = 0.0;         // kIntent
  double min_progress = 0.5;  // kOutcome
  // Probability that the teacher sees, on the editor's page (the touch as read), that a wrong
  // response came from a finger on a neighbouring patch, and undoes it and presses again
  // instead of teaching the neighbour (0: never looks).
  double notice_misplaced = 0.0;
  // Changes the protocol when a superposition fails: once a touch of several instructions had to
  // be taught while one of them had never worked alone, the teacher presses an instruction the
  // robot has not yet shown it knows on its own, and superposes only known ones (a person seeing
  // that the robot did not get three new things at once).
  bool adapt = false;
  int touches_per_keyframe = 40;  // the teacher moves on after this many touches at one instant
  TimeModel time;
};

// What a profile is read against: the robot's names and limits. From a description
// (profile_robot), or built by hand: the profile fuzzer (fuzz/profile_fuzz.cpp) has no urdfdom.
struct ProfileRobot {
  struct Motor {
    std::string name;
    double lower = 0.0;  // rad
    double upper = 0.0;
  };
  std::string name;
  std::vector<Motor> motors;         // in motor order
  std::vector<std::string> sensors;  // in id order
  std::vector<interp::MirrorPair> mirror_pairs;
};

// Inline, like the overloads below that take a description: profile.cpp itself needs nothing of
// the robot library, so the fuzzer compiles it alone.
inline ProfileRobot profile_robot(const robot::Description& robot) {
  ProfileRobot r{robot.name(), {}, {}, interp::mirror_pairs(robot)};
  for (std::size_t m = 0; m < robot.motor_count(); ++m) {
    const robot::Joint& j = robot.motor_joint(m);
    r.motors.push_back({j.name, j.lower, j.upper});
  }
  for (const robot::Sensor& s : robot.sensors()) r.sensors.push_back(s.name);
  return r;
}

// `source` names the text in errors; `base` resolves a relative motion file reference.
Result<Profile> parse_profile(std::string_view text, std::string_view source,
                              const ProfileRobot& robot, const std::filesystem::path& base = {});
Result<Profile> load_profile(const std::filesystem::path& path, const ProfileRobot& robot);

inline Result<Profile> parse_profile(std::string_view text, std::string_view source,
                                     const robot::Description& robot,
                                     const std::filesystem::path& base = {}) {
  return parse_profile(text, source, profile_robot(robot), base);
}
inline Result<Profile> load_profile(const std::filesystem::path& path,
                                    const robot::Description& robot) {
  return load_profile(path, profile_robot(robot));
}

std::string_view to_string(Magnitude magnitude);
std::string_view to_string(Judge judge);

// What the protocol cannot express: for each keyframe, the joints whose target differs from the
// previous keyframe's (or the start; with a draft, from the draft's posture at its instant) by
// more than the tolerance in a direction no rule moves them ("kf 3: m16.lShP -"); conditions are
// not looked at. A teacher with gaps falls back on the sliders there.
std::vector<std::string> coverage_gaps(const Profile& profile, const robot::Description& robot);

}  // namespace tbt::teach
