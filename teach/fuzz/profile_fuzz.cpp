// libFuzzer target: any byte string as a teacher profile (parse_profile), read against the
// shipped robot (its names and limits generated into profile_fuzz_robot.hpp by robot_header.cpp:
// the fuzzer cannot link urdfdom), with a motion file beside it that "target.motion" may name.
// Beyond "no crash, no sanitizer report" it checks, for every input:
//   - a refusal is a message that starts with the source, is valid UTF-8 and short;
//   - an accepted profile keeps every bound of teach/README.md: a name, the tolerance, a start and
//     every target posture inside the joint limits (mirrored values included), keyframe times in
//     [0, a day] that the editor's motion takes as distinct instants, rules with known sensors
//     (sorted, once each), unique names, non-zero changes in [-3, 3] rad, pressures
//     min <= nominal <= max in [0.01, 1], durations in [0.02, 10] s, conditions on known joints
//     (posture and velocity) and keyframes; noise, judge, limits, time model and playback within
//     their ranges;
//   - the target is a motion the editor accepts, keyframe by keyframe, and so is the start with
//     the draft after it;
//   - the same document laid out differently (nlohmann's pretty dump) reads as the same profile.
#include <unistd.h>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <string_view>

#include "profile_fuzz_robot.hpp"
#include "tbt/core/text.hpp"
#include "tbt/json/fields.hpp"
#include "tbt/motion/motion.hpp"
#include "tbt/teach/profile.hpp"

namespace {

using namespace tbt::teach;
namespace fs = std::filesystem;

constexpr std::string_view kSource = "fuzz.teacher.json";

void check(bool ok, const char* what, std::string_view detail = {}) {
  if (!ok) {
    std::fprintf(stderr, "profile_fuzz: check failed: %s [%.*s]\n", what,
                 static_cast<int>(std::min<std::size_t>(detail.size(), 2000)), detail.data());
    std::abort();
  }
}

bool within(double x, double lo, double hi) {
  return std::isfinite(x) && x >= lo && x <= hi;
}

// A directory with one motion file of the robot's joints (walk.motion.json), removed at exit.
const fs::path& base_dir(const ProfileRobot& robot) {
  static const fs::path dir = [&] {
    char name[] = "/tmp/tbt_profile_fuzz_XXXXXX";
    const char* made = ::mkdtemp(name);
    check(made != nullptr, "a temporary directory");
    const fs::path d(made);
    std::vector<std::string> joints;
    for (const auto& m : robot.motors) joints.push_back(m.name);
    tbt::motion::Motion walk("walk", joints);
    std::vector<double> q(joints.size(), 0.0);
    check(walk.insert_keyframe({0.5, q, {}}).has_value(), "a keyframe");
    q[16] = -0.5;
    std::vector<bool> mask(joints.size(), false);
    mask[16] = true;
    check(walk.insert_keyframe({1.5, q, mask}).has_value(), "a partial keyframe");
    std::ofstream(d / "walk.motion.json") << walk.to_json_text();
    std::atexit([] { fs::remove_all(dir); });
    return d;
  }();
  return dir;
}

void check_profile(const Profile& p, const ProfileRobot& robot) {
  const std::size_t n = robot.motors.size();
  check(!p.name.empty() && tbt::is_valid_utf8(p.name), "a name");
  check(within(p.tolerance, 1e-4, 1.0), "tolerance in [1e-4, 1]");
  const auto in_limits = [&](const std::vector<double>& q) {
    if (q.size() != n) return false;
    for (std::size_t m = 0; m < n; ++m) {
      if (!within(q[m], robot.motors[m].lower, robot.motors[m].upper)) return false;
    }
    return true;
  };
  check(in_limits(p.start), "the start is inside the joint limits");
  check(!p.keyframes.empty(), "a target has keyframes");
  std::vector<std::string> joints;
  for (const auto& m : robot.motors) joints.push_back(m.name);
  tbt::motion::Motion target("target", joints);
  for (std::size_t k = 0; k < p.keyframes.size(); ++k) {
    const TargetKeyframe& kf = p.keyframes[k];
    check(within(kf.time, 0.0, tbt::motion::kMaxKeyframeTime), "a keyframe time in [0, a day]");
    check(k == 0 || kf.time - p.keyframes[k - 1].time >= tbt::motion::kMinKeyframeSpacing,
          "keyframe times increase by at least 1 us");
    check(in_limits(kf.posture), "a target posture is inside the joint limits");
    auto inserted = target.insert_keyframe({kf.time, kf.posture, {}});
    check(inserted.has_value(), "the target is a motion the editor takes",
          inserted ? "" : inserted.error().message);
  }
  check(!p.rules.empty(), "a protocol has rules");
  std::set<std::string> names;
  for (const Rule& rule : p.rules) {
    check(names.insert(rule.name).second, "rule names are unique", rule.name);
    check(!rule.sensors.empty(), "a rule presses a sensor");
    for (std::size_t s = 0; s < rule.sensors.size(); ++s) {
      check(rule.sensors[s] >= 0 && rule.sensors[s] < static_cast<int>(robot.sensors.size()),
            "a known sensor");
      check(s == 0 || rule.sensors[s - 1] < rule.sensors[s], "sensors sorted, once each");
    }
    check(rule.change.size() == n, "a change per motor");
    bool moves = false;
    for (double c : rule.change) {
      check(within(c, -3.0, 3.0), "a change in [-3, 3] rad");
      moves = moves || c != 0.0;
    }
    check(moves, "a rule changes something");
    check(within(rule.min, 0.01, 1.0) && within(rule.nominal, 0.01, 1.0) &&
              within(rule.max, 0.01, 1.0),
          "pressures in [0.01, 1]");
    check(rule.min <= rule.nominal && rule.nominal <= rule.max, "min <= nominal <= max");
    check(within(rule.duration, 0.02, 10.0), "a duration in [0.02, 10] s");
    check(rule.magnitude == Magnitude::kProportional || rule.magnitude == Magnitude::kFixed ||
              rule.magnitude == Magnitude::kToTarget,
          "a known magnitude");
    for (const auto& jr : rule.when.joints) {
      check(jr.motor >= 0 && jr.motor < static_cast<int>(n), "a condition on a known joint");
      check(jr.min < jr.max && !std::isnan(jr.min) && !std::isnan(jr.max), "min < max");
    }
    for (const auto& jr : rule.when.velocity) {
      check(jr.motor >= 0 && jr.motor < static_cast<int>(n), "a velocity condition on a joint");
      check(jr.min < jr.max && !std::isnan(jr.min) && !std::isnan(jr.max), "min < max");
    }
    for (int k : rule.when.keyframes) {
      check(k >= 0 && k < static_cast<int>(p.keyframes.size()), "a condition on a keyframe");
    }
  }
  // The motion before teaching: the start at 0, then the draft.
  tbt::motion::Motion before("before", joints);
  check(before.insert_keyframe({0.0, p.start, {}}).has_value(), "the start is a keyframe");
  for (std::size_t k = 0; k < p.draft.size(); ++k) {
    const TargetKeyframe& kf = p.draft[k];
    check(within(kf.time, tbt::motion::kMinKeyframeSpacing, tbt::motion::kMaxKeyframeTime),
          "a draft keyframe after 0, within a day");
    check(in_limits(kf.posture), "a draft posture is inside the joint limits");
    auto inserted = before.insert_keyframe({kf.time, kf.posture, {}});
    check(inserted.has_value(), "the draft is a motion the editor takes",
          inserted ? "" : inserted.error().message);
  }
  check(within(p.playback.lead, 0.0, 10.0), "a playback lead in [0, 10] s");
  check(p.superpose >= 1 && p.superpose <= 4, "superpose in [1, 4]");
  check(within(p.noise.pressure, 0.0, 0.5) && within(p.noise.placement, 0.0, 1.0) &&
            within(p.noise.show, 0.0, 0.5),
        "noise in range");
  check(within(p.noise.show_min, 0.1, 2.0) && within(p.noise.show_max, 0.1, 2.0) &&
            p.noise.show_min <= p.noise.show_max,
        "show fraction in range");
  check(within(p.slack, 0.0, 1.0) && within(p.min_progress, 0.0, 1.0) &&
            within(p.notice_misplaced, 0.0, 1.0),
        "judge in range");
  check(p.touches_per_keyframe >= 1 && p.touches_per_keyframe <= 100000, "touch limit in range");
  for (double t : {p.time.touch, p.time.teach, p.time.teach_per_joint, p.time.slider_per_joint,
                   p.time.per_keyframe, p.time.undo}) {
    check(within(t, 0.0, 3600.0), "time model in [0, 3600] s");
  }
}

bool same(const Profile& a, const Profile& b) {
  if (a.name != b.name || a.description != b.description || a.seed != b.seed ||
      a.tolerance != b.tolerance || a.start != b.start ||
      a.keyframes.size() != b.keyframes.size() || a.rules.size() != b.rules.size() ||
      a.superpose != b.superpose || a.judge != b.judge || a.draft.size() != b.draft.size() ||
      a.playback.playing != b.playback.playing || a.playback.lead != b.playback.lead) {
    return false;
  }
  for (std::size_t k = 0; k < a.draft.size(); ++k) {
    if (a.draft[k].time != b.draft[k].time || a.draft[k].posture != b.draft[k].posture) {
      return false;
    }
  }
  for (std::size_t k = 0; k < a.keyframes.size(); ++k) {
    if (a.keyframes[k].time != b.keyframes[k].time ||
        a.keyframes[k].posture != b.keyframes[k].posture) {
      return false;
    }
  }
  for (std::size_t r = 0; r < a.rules.size(); ++r) {
    const Rule& x = a.rules[r];
    const Rule& y = b.rules[r];
    if (x.name != y.name || x.sensors != y.sensors || x.change != y.change ||
        x.nominal != y.nominal || x.min != y.min || x.max != y.max || x.duration != y.duration ||
        x.magnitude != y.magnitude || x.when.keyframes != y.when.keyframes ||
        x.when.joints.size() != y.when.joints.size() ||
        x.when.velocity.size() != y.when.velocity.size()) {
      return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const ProfileRobot robot = fuzz_robot();
  const fs::path& base = base_dir(robot);
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto p = parse_profile(text, kSource, robot, base);
  if (!p) {
    const std::string& why = p.error().message;
    check(why.starts_with(kSource) && why.size() > kSource.size() + 2, "a refusal says where", why);
    check(tbt::is_valid_utf8(why), "a refusal is valid UTF-8", why);
    // Quoted names are cut to 64 bytes and paths are at most kMaxDepth levels.
    check(why.size() <= 1500, "a refusal is short", why);
    return 0;
  }
  check_profile(*p, robot);

  // The same document laid out otherwise: the profile is the value's, not the text's.
  const tbt::json::Document doc{std::string(kSource)};
  auto value = doc.parse(text);
  check(value.has_value(), "an accepted profile is JSON");
  auto again = parse_profile(value->dump(1), "pretty", robot, base);
  check(again.has_value(), "the pretty dump reads too", again ? "" : again.error().message);
  check(same(*p, *again), "the pretty dump reads as the same profile");
  return 0;
}
