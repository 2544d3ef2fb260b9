// The teacher profile file (teach/README.md): parse, validate against the robot, resolve names.
#include "tbt/teach/profile.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "tbt/interp/refine.hpp"
#include "tbt/json/fields.hpp"
#include "tbt/motion/motion.hpp"

namespace tbt::teach {

bool Condition::holds(const std::vector<double>& posture, int keyframe,
                      std::span<const double> velocity) const {
  for (const JointRange& r : joints) {
    const double v = posture[static_cast<std::size_t>(r.motor)];
    if (v < r.min || v > r.max) return false;
  }
  for (const JointRange& r : this->velocity) {
    const auto m = static_cast<std::size_t>(r.motor);
    const double v = m < velocity.size() ? velocity[m] : 0.0;  // none given: at rest
    if (v < r.min || v > r.max) return false;
  }
  return keyframes.empty() || std::ranges::find(keyframes, keyframe) != keyframes.end();
}

std::string_view to_string(Magnitude magnitude) {
  switch (magnitude) {
    case Magnitude::kProportional:
      return "proportional";
    case Magnitude::kFixed:
      return "fixed";
    case Magnitude::kToTarget:
      return "to_target";
  }
  return "?";
}

std::string_view to_string(Judge judge) {
  return judge == Judge::kIntent ? "intent" : "outcome";
}

namespace {

using json::Bounds;
using json::Node;

// A name from the document as a message quotes it: escaped and cut (json::quoted), in the
// profile's single quotes.
std::string named(std::string_view name) {
  // json::quoted gives at least the two double quotes; replaced in place (GCC 12 warns of an
  // impossible overlap in the concatenation "'" + substr).
  std::string q = json::quoted(name);
  if (q.size() >= 2) {
    q.front() = '\'';
    q.back() = '\'';
  }
  return q;
}

// A field of version 2 in a file that says version 1: refused, so that a version-1 file means
// exactly what version 1 meant.
Result<void> needs_version_2(const Node& at, std::int64_t version) {
  if (version >= 2) return {};
  return at.fail("a version-2 field (the file says \"version\": " + std::to_string(version) + ")");
}

// The robot's names and limits, on top of the document's fields (tbt::json: every error carries
// "source:line: path: ", the line of the value at fault).
class Reader {
 public:
  explicit Reader(const ProfileRobot& robot) : robot_(robot) {
    for (std::size_t m = 0; m < robot.motors.size(); ++m) motors_.emplace(robot.motors[m].name, m);
    for (std::size_t s = 0; s < robot.sensors.size(); ++s) sensors_.emplace(robot.sensors[s], s);
  }

  Result<int> motor(const Node& name_value) const {
    TBT_TRY(name, name_value.string());
    return motor(name, name_value);
  }
  // `name` (a member's name) names a joint; the error is at `at`.
  Result<int> motor(const std::string& name, const Node& at) const {
    if (auto it = motors_.find(name); it != motors_.end()) return static_cast<int>(it->second);
    return at.fail("no joint " + named(name) + " among the motors of robot " + named(robot_.name));
  }

  Result<int> sensor(const Node& name_value) const {
    TBT_TRY(name, name_value.string());
    if (auto it = sensors_.find(name); it != sensors_.end()) return static_cast<int>(it->second);
    return name_value.fail("no sensor " + named(name) + " on robot " + named(robot_.name));
  }

  // A joint value inside the joint's limits.
  Result<double> angle(const Node& v, int motor) const {
    const ProfileRobot::Motor& j = joint(motor);
    return v.number(Bounds::within(j.lower, j.upper));
  }

  const ProfileRobot::Motor& joint(int motor) const {
    return robot_.motors[static_cast<std::size_t>(motor)];
  }
  std::size_t motor_count() const { return robot_.motors.size(); }
  const std::vector<interp::MirrorPair>& mirror_pairs() const { return robot_.mirror_pairs; }

 private:
  const ProfileRobot& robot_;
  std::map<std::string, std::size_t, std::less<>> motors_;
  std::map<std::string, std::size_t, std::less<>> sensors_;
};

// A posture map {"joint": rad, ...} applied over `posture`; with `mirror`, each given joint's
// mirror partner takes the mirrored value unless the map gives the partner too.
Result<void> read_posture_map(const Reader& r, const Node& value, bool mirror,
                              const std::vector<interp::MirrorPair>& pairs,
                              std::vector<double>& posture) {
  TBT_TRY(map, value.object());
  std::set<int> given;
  std::vector<std::pair<int, double>> values;
  for (const auto& [name, v] : map.members()) {
    TBT_TRY(m, r.motor(name, v));
    TBT_TRY(a, r.angle(v, m));
    given.insert(m);
    values.emplace_back(m, a);
  }
  for (auto [m, a] : values) posture[static_cast<std::size_t>(m)] = a;
  if (!mirror) return {};
  for (auto [m, a] : values) {
    for (const interp::MirrorPair& p : pairs) {
      const int other = p.a == m ? p.b : (p.b == m ? p.a : -1);
      if (other < 0 || other == m || given.contains(other)) continue;
      const double v = p.sign * a;
      const ProfileRobot::Motor& j = r.joint(other);
      if (v < j.lower || v > j.upper) {
        std::ostringstream s;
        s << "mirrored onto " << j.name << " gives " << v << ", outside [" << j.lower << ", "
          << j.upper << "]";
        return map.fail_at(r.joint(m).name, s.str());
      }
      posture[static_cast<std::size_t>(other)] = v;
    }
  }
  return {};
}

// A list of keyframes {time, posture, mirror} into `out`: times from `earliest`, each at least
// a motion's one instant after the one before; joints not given hold the previous keyframe's
// value (`start`'s for the first).
Result<void> read_keyframe_list(const Reader& r, const Node& value, double earliest,
                                const std::vector<double>& start,
                                std::vector<TargetKeyframe>& out) {
  TBT_TRY(list, value.array());
  if (list.empty()) return list.fail("must be a non-empty array");
  std::vector<double> previous = start;
  for (std::size_t i = 0; i < list.size(); ++i) {
    TBT_TRY(k, list.element(i).object());
    if (auto ok = k.only({"time", "posture", "mirror"}); !ok) return ok;
    // The target becomes a motion: a motion's bounds, and its test of one instant.
    TBT_TRY(t, k.number("time", Bounds::within(earliest, motion::kMaxKeyframeTime)));
    if (!out.empty() && t - out.back().time < motion::kMinKeyframeSpacing) {
      return k.fail_at("time", "not after the previous keyframe's time");
    }
    TBT_TRY(mirror, k.boolean_or("mirror", false));
    TBT_TRY(posture, k.required("posture"));
    std::vector<double> q = previous;
    if (auto ok = read_posture_map(r, posture, mirror, r.mirror_pairs(), q); !ok) return ok;
    out.push_back({t, q});
    previous = q;
  }
  return {};
}

Result<void> read_target(const Reader& r, const Node& value, const std::filesystem::path& base,
                         std::int64_t version, Profile& p) {
  TBT_TRY(target, value.object());
  if (auto ok = target.only({"start", "keyframes", "motion", "draft"}); !ok) return ok;
  const auto& pairs = r.mirror_pairs();
  p.start.assign(r.motor_count(), 0.0);
  if (auto start = target.optional("start")) {
    if (auto ok = read_posture_map(r, *start, false, pairs, p.start); !ok) return ok;
  }
  const auto keyframes = target.optional("keyframes");
  const auto motion_file = target.optional("motion");
  if (keyframes.has_value() == motion_file.has_value()) {
    return target.fail("give exactly one of \"keyframes\" and \"motion\"");
  }
  if (auto draft = target.optional("draft")) {
    if (auto ok = needs_version_2(*draft, version); !ok) return ok;
    // After the start's keyframe at 0: the draft's first instant is later.
    if (auto ok = read_keyframe_list(r, *draft, motion::kMinKeyframeSpacing, p.start, p.draft);
        !ok) {
      return ok;
    }
  }
  if (keyframes) return read_keyframe_list(r, *keyframes, 0.0, p.start, p.keyframes);
  std::vector<double> previous = p.start;
  TBT_TRY(name, motion_file->string());
  const std::filesystem::path file = base.empty() ? std::filesystem::path(name) : base / name;
  auto m = motion::Motion::load(file);
  if (!m) return motion_file->fail(m.error().message);
  if (m->keyframes().empty()) return motion_file->fail(file.string() + ": no keyframes");
  std::vector<int> column;
  for (const std::string& joint : m->joint_names()) {
    TBT_TRY(index, r.motor(joint, *motion_file));
    column.push_back(index);
  }
  for (std::size_t i = 0; i < m->keyframes().size(); ++i) {
    const motion::Keyframe& k = m->keyframes()[i];
    std::vector<double> q = previous;
    for (std::size_t c = 0; c < column.size(); ++c) {
      if (!k.sets(c)) continue;
      const ProfileRobot::Motor& j = r.joint(column[c]);
      if (k.position[c] < j.lower || k.position[c] > j.upper) {
        std::ostringstream s;
        s << file.string() << ": keyframe " << i << ": " << j.name << " = " << k.position[c]
          << " is outside [" << j.lower << ", " << j.upper << "]";
        return motion_file->fail(s.str());
      }
      q[static_cast<std::size_t>(column[c])] = k.position[c];
    }
    p.keyframes.push_back({k.time, q});
    previous = q;
  }
  return {};
}

struct RuleDefaults {
  double nominal = 0.6;
  double min = 0.2;
  double max = 1.0;
  double duration = 0.4;
  Magnitude magnitude = Magnitude::kProportional;
};

Result<Magnitude> read_magnitude(const Node& v) {
  TBT_TRY(s, v.string());
  if (s == "proportional") return Magnitude::kProportional;
  if (s == "fixed") return Magnitude::kFixed;
  if (s == "to_target") return Magnitude::kToTarget;
  return v.fail("unknown magnitude " + named(s) + " (proportional, fixed, to_target)");
}

// "pressure": a number (the nominal) or {"nominal", "min", "max"}, fractions of full scale.
Result<void> read_pressure(const Node& v, RuleDefaults& d) {
  const Bounds fraction = Bounds::within(0.01, 1.0);
  if (v.value().is_number()) {
    TBT_TRY(x, v.number(fraction));
    d.nominal = x;
    d.min = std::min(d.min, d.nominal);
    d.max = std::max(d.max, d.nominal);
    return {};
  }
  if (!v.value().is_object()) {
    return v.fail("must be a number or {\"nominal\", \"min\", \"max\"}, not " +
                  json::describe_value(v.value()));
  }
  if (auto ok = v.only({"nominal", "min", "max"}); !ok) return ok;
  for (auto [key, field] :
       {std::pair{"nominal", &d.nominal}, std::pair{"min", &d.min}, std::pair{"max", &d.max}}) {
    TBT_TRY(x, v.number_or(key, *field, fraction));
    *field = x;
  }
  if (!(d.min <= d.nominal && d.nominal <= d.max)) return v.fail("needs min <= nominal <= max");
  return {};
}

// Into `d` (given the defaults), not as a Result<RuleDefaults>: libc++ 16's std::expected keeps
// its flag in the tail padding of a trivially copyable value and loses it when the value is
// copied in (the fuzzer's build saw every rule refused with garbage); libstdc++ is not affected.
Result<void> read_defaults(const Node& v, RuleDefaults& d) {
  if (auto x = v.optional("pressure")) {
    if (auto ok = read_pressure(*x, d); !ok) return ok;
  }
  TBT_TRY(duration, v.number_or("duration", d.duration, Bounds::within(0.02, 10.0)));
  d.duration = duration;
  if (auto x = v.optional("magnitude")) {
    TBT_TRY(m, read_magnitude(*x));
    d.magnitude = m;
  }
  return {};
}

// {"joint": {"min", "max"}, ...}: each or both, within [-1000, 1000] (rad, or rad/s).
Result<void> read_ranges(const Reader& r, const Node& value,
                         std::vector<Condition::JointRange>& out) {
  TBT_TRY(ranges, value.object());
  for (const auto& [name, range_value] : ranges.members()) {
    TBT_TRY(m, r.motor(name, range_value));
    TBT_TRY(range, range_value.object());
    if (auto ok = range.only({"min", "max"}); !ok) return ok;
    Condition::JointRange jr;
    jr.motor = m;
    TBT_TRY(lo, range.number_or("min", jr.min, Bounds::within(-1e3, 1e3)));
    TBT_TRY(hi, range.number_or("max", jr.max, Bounds::within(-1e3, 1e3)));
    jr.min = lo;
    jr.max = hi;
    if (!range.has("min") && !range.has("max")) {
      return range.fail("give \"min\", \"max\" or both");
    }
    if (!(jr.min < jr.max)) return range.fail("needs min < max");
    out.push_back(jr);
  }
  return {};
}

Result<Condition> read_condition(const Reader& r, const Node& value, std::size_t keyframe_count,
                                 std::int64_t version) {
  Condition c;
  TBT_TRY(v, value.object());
  if (auto ok = v.only({"joints", "velocity", "keyframes"}); !ok) {
    return std::unexpected(ok.error());
  }
  if (auto joints = v.optional("joints")) {
    if (auto ok = read_ranges(r, *joints, c.joints); !ok) return std::unexpected(ok.error());
  }
  if (auto velocity = v.optional("velocity")) {
    if (auto ok = needs_version_2(*velocity, version); !ok) {
      return std::unexpected(ok.error());
    }
    if (auto ok = read_ranges(r, *velocity, c.velocity); !ok) return std::unexpected(ok.error());
  }
  if (auto keyframes = v.optional("keyframes")) {
    TBT_TRY(list, keyframes->array());
    if (list.empty()) return list.fail("must be a non-empty array of keyframe indices");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const Node k = list.element(i);
      TBT_TRY(index, k.integer<long long>());
      if (index < 0 || index >= static_cast<long long>(keyframe_count)) {
        return k.fail("keyframe " + std::to_string(index) + " does not exist (the target has " +
                      std::to_string(keyframe_count) + ")");
      }
      c.keyframes.push_back(static_cast<int>(index));
    }
  }
  return c;
}

Result<void> read_protocol(const Reader& r, const Node& value, std::int64_t version, Profile& p) {
  TBT_TRY(protocol, value.object());
  if (auto ok = protocol.only({"superpose", "defaults", "rules"}); !ok) return ok;
  TBT_TRY(superpose, protocol.integer_or<int>("superpose", p.superpose, 1, 4));
  p.superpose = superpose;
  RuleDefaults defaults;
  if (auto d = protocol.optional("defaults")) {
    TBT_TRY(given, d->object());
    if (auto ok = given.only({"pressure", "duration", "magnitude"}); !ok) return ok;
    if (auto ok = read_defaults(given, defaults); !ok) return ok;
  }
  TBT_TRY(rules, protocol.array("rules"));
  if (rules.empty()) return rules.fail("must be a non-empty array");
  std::set<std::string> names;
  for (std::size_t i = 0; i < rules.size(); ++i) {
    TBT_TRY(v, rules.element(i).object());
    if (auto ok =
            v.only({"name", "sensors", "change", "pressure", "duration", "magnitude", "when"});
        !ok) {
      return ok;
    }
    Rule rule;
    TBT_TRY(name, v.string_or("name", "rule " + std::to_string(i)));
    rule.name = name;
    if (!names.insert(rule.name).second) {
      return v.fail_at("name", "duplicate rule name " + named(rule.name));
    }
    TBT_TRY(sensors, v.array("sensors"));
    if (sensors.empty()) return sensors.fail("must be a non-empty array of sensor names");
    for (std::size_t s = 0; s < sensors.size(); ++s) {
      const Node e = sensors.element(s);
      TBT_TRY(index, r.sensor(e));
      if (std::ranges::find(rule.sensors, index) != rule.sensors.end()) {
        return e.fail("sensor given twice");
      }
      rule.sensors.push_back(index);
    }
    std::ranges::sort(rule.sensors);
    TBT_TRY(change, v.object("change"));
    if (change.empty()) return change.fail("must be a non-empty object {\"joint\": rad, ...}");
    rule.change.assign(r.motor_count(), 0.0);
    for (const auto& [joint, amount] : change.members()) {
      TBT_TRY(m, r.motor(joint, amount));
      TBT_TRY(x, amount.number(Bounds::within(-3.0, 3.0)));
      if (x == 0.0) return amount.fail("a zero change says nothing (leave the joint out)");
      rule.change[static_cast<std::size_t>(m)] = x;
    }
    RuleDefaults own = defaults;
    if (auto ok = read_defaults(v, own); !ok) return ok;
    rule.nominal = own.nominal;
    rule.min = own.min;
    rule.max = own.max;
    rule.duration = own.duration;
    rule.magnitude = own.magnitude;
    if (auto when = v.optional("when")) {
      TBT_TRY(c, read_condition(r, *when, p.keyframes.size(), version));
      rule.when = std::move(c);
    }
    p.rules.push_back(std::move(rule));
  }
  return {};
}

Result<void> read_noise(const Node& value, Profile& p) {
  TBT_TRY(v, value.object());
  if (auto ok = v.only({"pressure", "placement", "show", "show_fraction", "perception"}); !ok) {
    return ok;
  }
  for (auto [key, field, hi] :
       {std::tuple{"pressure", &p.noise.pressure, 0.5},
        std::tuple{"placement", &p.noise.placement, 1.0}, std::tuple{"show", &p.noise.show, 0.5},
        std::tuple{"perception", &p.noise.perception, 1.0}}) {
    TBT_TRY(x, v.number_or(key, *field, Bounds::within(0.0, hi)));
    *field = x;
  }
  if (auto f = v.optional("show_fraction")) {
    TBT_TRY(range, f->array(2, "end of [min, max]"));
    TBT_TRY(lo, range.element(0).number(Bounds::within(0.1, 2.0)));
    TBT_TRY(hi, range.element(1).number(Bounds::within(0.1, 2.0)));
    if (lo > hi) return range.fail("needs min <= max");
    p.noise.show_min = lo;
    p.noise.show_max = hi;
  }
  return {};
}

Result<void> read_judge(const Node& value, Profile& p) {
  TBT_TRY(v, value.object());
  if (auto ok = v.only({"kind", "slack", "min_progress", "notice_misplaced", "adapt"}); !ok) {
    return ok;
  }
  if (auto a = v.optional("adapt")) {
    TBT_TRY(b, a->boolean());
    p.adapt = b;
  }
  if (auto k = v.optional("kind")) {
    TBT_TRY(s, k->string());
    if (s == "intent") {
      p.judge = Judge::kIntent;
    } else if (s == "outcome") {
      p.judge = Judge::kOutcome;
    } else {
      return k->fail("unknown judge " + named(s) + " (intent, outcome)");
    }
  }
  const Bounds share = Bounds::within(0.0, 1.0);
  TBT_TRY(slack, v.number_or("slack", p.slack, share));
  TBT_TRY(min_progress, v.number_or("min_progress", p.min_progress, share));
  TBT_TRY(notice, v.number_or("notice_misplaced", p.notice_misplaced, share));
  p.slack = slack;
  p.min_progress = min_progress;
  p.notice_misplaced = notice;
  return {};
}

Result<void> read_time(const Node& value, Profile& p) {
  TBT_TRY(v, value.object());
  if (auto ok =
          v.only({"touch", "teach", "teach_per_joint", "slider_per_joint", "per_keyframe", "undo"});
      !ok) {
    return ok;
  }
  for (auto [key, field] :
       {std::pair{"touch", &p.time.touch}, std::pair{"teach", &p.time.teach},
        std::pair{"teach_per_joint", &p.time.teach_per_joint},
        std::pair{"slider_per_joint", &p.time.slider_per_joint},
        std::pair{"per_keyframe", &p.time.per_keyframe}, std::pair{"undo", &p.time.undo}}) {
    TBT_TRY(x, v.number_or(key, *field, Bounds::within(0.0, 3600.0)));
    *field = x;
  }
  return {};
}

Result<void> read_playback(const Node& value, Profile& p) {
  TBT_TRY(v, value.object());
  if (auto ok = v.only({"touch", "lead"}); !ok) return ok;
  if (auto touch = v.optional("touch")) {
    TBT_TRY(s, touch->string());
    if (s == "playing") {
      p.playback.playing = true;
    } else if (s == "paused") {
      p.playback.playing = false;
    } else {
      return touch->fail("unknown touch " + named(s) + " (paused, playing)");
    }
  }
  TBT_TRY(lead, v.number_or("lead", p.playback.lead, Bounds::within(0.0, 10.0)));
  p.playback.lead = lead;
  return {};
}

}  // namespace

Result<Profile> parse_profile(std::string_view text, std::string_view source,
                              const ProfileRobot& robot, const std::filesystem::path& base) {
  const json::Document doc(std::string(source), text);
  TBT_TRY(parsed, doc.parse(text));
  const Reader r(robot);
  TBT_TRY(root, Node(doc, parsed).object());
  if (auto ok = root.only({"format", "version", "name", "description", "seed", "tolerance",
                           "target", "protocol", "noise", "judge", "limits", "time", "playback"});
      !ok) {
    return std::unexpected(ok.error());
  }
  TBT_TRY(format, root.string("format"));
  if (format != kProfileFormat) {
    return root.fail_at("format", "unknown format " + json::quoted(format) + " (expected \"" +
                                      std::string(kProfileFormat) + "\")");
  }
  TBT_TRY(version, root.integer<std::int64_t>("version", 1));
  if (version > kProfileVersion) {
    return root.fail_at("version", "file is version " + std::to_string(version) +
                                       ", this build reads up to version " +
                                       std::to_string(kProfileVersion));
  }

  Profile p;
  TBT_TRY(name, root.string("name"));
  if (name.empty()) return root.fail_at("name", "empty");
  p.name = name;
  TBT_TRY(description, root.string_or("description", p.description));
  p.description = description;
  TBT_TRY(seed, root.integer_or<std::uint64_t>("seed", p.seed));
  p.seed = seed;
  TBT_TRY(tolerance, root.number("tolerance", Bounds::within(1e-4, 1.0)));
  p.tolerance = tolerance;

  TBT_TRY(target, root.required("target"));
  if (auto ok = read_target(r, target, base, version, p); !ok) return std::unexpected(ok.error());
  TBT_TRY(protocol, root.required("protocol"));
  if (auto ok = read_protocol(r, protocol, version, p); !ok) return std::unexpected(ok.error());
  if (auto noise = root.optional("noise")) {
    if (auto ok = read_noise(*noise, p); !ok) return std::unexpected(ok.error());
  }
  if (auto judge = root.optional("judge")) {
    if (auto ok = read_judge(*judge, p); !ok) return std::unexpected(ok.error());
  }
  if (auto limits_value = root.optional("limits")) {
    TBT_TRY(limits, limits_value->object());
    if (auto ok = limits.only({"touches_per_keyframe"}); !ok) return std::unexpected(ok.error());
    TBT_TRY(touches,
            limits.integer_or<int>("touches_per_keyframe", p.touches_per_keyframe, 1, 100000));
    p.touches_per_keyframe = touches;
  }
  if (auto time = root.optional("time")) {
    if (auto ok = read_time(*time, p); !ok) return std::unexpected(ok.error());
  }
  if (auto playback = root.optional("playback")) {
    if (auto ok = needs_version_2(*playback, version); !ok) {
      return std::unexpected(ok.error());
    }
    if (auto ok = read_playback(*playback, p); !ok) return std::unexpected(ok.error());
  }
  return p;
}

Result<Profile> load_profile(const std::filesystem::path& path, const ProfileRobot& robot) {
  // As a motion file: only a regular file (not /dev/zero, not a FIFO), of bounded size.
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec)) {
    return make_error(path.string() + ": not a regular file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(path.string() + ": cannot open");
  std::string text;
  char chunk[1 << 16];
  while (text.size() <= motion::kMaxFileBytes && in.read(chunk, sizeof chunk).gcount() > 0) {
    text.append(chunk, static_cast<std::size_t>(in.gcount()));
  }
  if (text.size() > motion::kMaxFileBytes) {
    return make_error(path.string() + ": larger than " +
                      std::to_string(motion::kMaxFileBytes >> 20) + " MiB");
  }
  auto p = parse_profile(text, path.string(), robot, path.parent_path());
  if (p) p->source = path;
  return p;
}

std::vector<std::string> coverage_gaps(const Profile& profile, const robot::Description& robot) {
  std::vector<std::string> gaps;
  std::vector<double> previous = profile.start;
  // With a draft, each keyframe is developed from the draft's posture at its instant.
  std::optional<motion::Motion> draft;
  if (!profile.draft.empty()) {
    std::vector<std::string> joints;
    for (std::size_t m = 0; m < robot.motor_count(); ++m)
      joints.push_back(robot.motor_joint(m).name);
    draft.emplace("draft", joints);
    (void)draft->insert_keyframe({0.0, profile.start, {}});
    for (const TargetKeyframe& k : profile.draft)
      (void)draft->insert_keyframe({k.time, k.posture, {}});
  }
  for (std::size_t k = 0; k < profile.keyframes.size(); ++k) {
    const std::vector<double>& q = profile.keyframes[k].posture;
    if (draft) {
      if (auto at = draft->posture_at(profile.keyframes[k].time, draft->interpolation())) {
        previous = std::move(*at);
      }
    }
    for (std::size_t j = 0; j < q.size(); ++j) {
      const double need = q[j] - previous[j];
      if (std::abs(need) <= profile.tolerance) continue;
      const bool covered = std::ranges::any_of(
          profile.rules, [&](const Rule& rule) { return rule.change[j] * need > 0.0; });
      if (!covered) {
        gaps.push_back("kf " + std::to_string(k) + ": " + robot.motor_joint(j).name + " " +
                       (need > 0.0 ? "+" : "-"));
      }
    }
    previous = q;
  }
  return gaps;
}

}  // namespace tbt::teach
