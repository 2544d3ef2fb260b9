// The teacher profile file (teach/README.md): parse, validate against the robot, resolve names.
#include "tbt/teach/profile.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "json_lines.hpp"
#include "tbt/interp/refine.hpp"
#include "tbt/motion/motion.hpp"

namespace tbt::teach {

using nlohmann::json;

bool Condition::holds(const std::vector<double>& posture, int keyframe) const {
  for (const JointRange& r : joints) {
    const double v = posture[static_cast<std::size_t>(r.motor)];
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

// Reads one parsed document; every error carries "source:line: path: ".
class Reader {
 public:
  Reader(std::string_view text, std::string source, const robot::Description& robot)
      : source_(std::move(source)), lines_(json_value_lines(text)), robot_(robot) {}

  tbt::Error error(const std::string& path, const std::string& message) const {
    // The value's own line, or (for a missing member) the nearest enclosing one's.
    std::string at = path;
    auto it = lines_.find(at);
    while (it == lines_.end() && !at.empty()) {
      // Up to the last separator: "a.b[2].c" -> "a.b[2]" -> "a.b" -> "a" -> "".
      const std::size_t dot = at.rfind('.');
      const std::size_t bracket = at.rfind('[');
      const std::size_t cut = dot == std::string::npos       ? bracket
                              : bracket == std::string::npos ? dot
                                                             : std::max(dot, bracket);
      at = cut == std::string::npos ? std::string() : at.substr(0, cut);
      it = lines_.find(at);
    }
    const int line = it == lines_.end() ? 1 : it->second;
    return {tbt::ErrorCode::kInvalidArgument, source_ + ":" + std::to_string(line) + ": " +
                                                  (path.empty() ? "top level" : path) + ": " +
                                                  message};
  }
  std::unexpected<tbt::Error> fail(const std::string& path, const std::string& message) const {
    return std::unexpected(error(path, message));
  }

  // Members other than `allowed` are refused (a misspelt field would otherwise be silently
  // ignored); names starting with '_' and "comment" are free for notes.
  Result<void> only(const json& object, const std::string& path,
                    std::initializer_list<std::string_view> allowed) const {
    for (const auto& [key, value] : object.items()) {
      if (key.starts_with('_') || key == "comment") continue;
      if (std::ranges::find(allowed, key) == allowed.end()) {
        std::string list;
        for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        return fail(json_member_path(path, key), "unknown field (expected one of: " + list + ")");
      }
    }
    return {};
  }

  Result<double> number(const json& v, const std::string& path, double lo, double hi) const {
    if (!v.is_number()) return fail(path, "expected a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) return fail(path, "not a finite number");
    if (x < lo || x > hi) {
      std::ostringstream s;
      s << x << " is outside [" << lo << ", " << hi << "]";
      return fail(path, s.str());
    }
    return x;
  }

  Result<std::string> string(const json& v, const std::string& path) const {
    if (!v.is_string()) return fail(path, "expected a string");
    return v.get<std::string>();
  }

  Result<int> motor(const json& name_value, const std::string& path) const {
    auto name = string(name_value, path);
    if (!name) return std::unexpected(name.error());
    return motor(*name, path);
  }
  Result<int> motor(const std::string& name, const std::string& path) const {
    if (auto m = robot_.motor_index(name)) return *m;
    return fail(path, "no joint '" + name + "' among the motors of robot '" + robot_.name() + "'");
  }

  Result<int> sensor(const json& name_value, const std::string& path) const {
    auto name = string(name_value, path);
    if (!name) return std::unexpected(name.error());
    if (auto s = robot_.sensor_index(*name)) return *s;
    return fail(path, "no sensor '" + *name + "' on robot '" + robot_.name() + "'");
  }

  // A joint value inside the joint's limits.
  Result<double> angle(const json& v, const std::string& path, int motor) const {
    const robot::Joint& j = robot_.motor_joint(static_cast<std::size_t>(motor));
    return number(v, path, j.lower, j.upper);
  }

  const robot::Description& robot() const { return robot_; }

 private:
  std::string source_;
  std::map<std::string, int> lines_;
  const robot::Description& robot_;
};

const json* member(const json& object, const char* key) {
  auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

// A posture map {"joint": rad, ...} applied over `posture`; with `mirror`, each given joint's
// mirror partner takes the mirrored value unless the map gives the partner too.
Result<void> read_posture_map(const Reader& r, const json& map, const std::string& path,
                              bool mirror, const std::vector<interp::MirrorPair>& pairs,
                              std::vector<double>& posture) {
  if (!map.is_object()) return r.fail(path, "expected an object {\"joint\": rad, ...}");
  std::set<int> given;
  std::vector<std::pair<int, double>> values;
  for (const auto& [name, value] : map.items()) {
    const std::string where = json_member_path(path, name);
    auto m = r.motor(name, where);
    if (!m) return std::unexpected(m.error());
    auto a = r.angle(value, where, *m);
    if (!a) return std::unexpected(a.error());
    given.insert(*m);
    values.emplace_back(*m, *a);
  }
  for (auto [m, a] : values) posture[static_cast<std::size_t>(m)] = a;
  if (!mirror) return {};
  for (auto [m, a] : values) {
    for (const interp::MirrorPair& p : pairs) {
      const int other = p.a == m ? p.b : (p.b == m ? p.a : -1);
      if (other < 0 || other == m || given.contains(other)) continue;
      const double v = p.sign * a;
      const robot::Joint& j = r.robot().motor_joint(static_cast<std::size_t>(other));
      if (v < j.lower || v > j.upper) {
        std::ostringstream s;
        s << "mirrored onto " << j.name << " gives " << v << ", outside [" << j.lower << ", "
          << j.upper << "]";
        return r.fail(json_member_path(path, r.robot().motor_joint(m).name), s.str());
      }
      posture[static_cast<std::size_t>(other)] = v;
    }
  }
  return {};
}

Result<void> read_target(const Reader& r, const json& target, const std::filesystem::path& base,
                         Profile& p) {
  const std::string path = "target";
  if (!target.is_object()) return r.fail(path, "expected an object");
  if (auto ok = r.only(target, path, {"start", "keyframes", "motion"}); !ok) return ok;
  const auto pairs = interp::mirror_pairs(r.robot());
  p.start.assign(r.robot().motor_count(), 0.0);
  if (const json* start = member(target, "start")) {
    if (auto ok = read_posture_map(r, *start, "target.start", false, pairs, p.start); !ok) {
      return ok;
    }
  }
  const json* keyframes = member(target, "keyframes");
  const json* motion = member(target, "motion");
  if ((keyframes != nullptr) == (motion != nullptr)) {
    return r.fail(path, "give exactly one of \"keyframes\" and \"motion\"");
  }
  std::vector<double> previous = p.start;
  if (keyframes) {
    if (!keyframes->is_array() || keyframes->empty()) {
      return r.fail("target.keyframes", "expected a non-empty array");
    }
    for (std::size_t i = 0; i < keyframes->size(); ++i) {
      const std::string where = json_element_path("target.keyframes", i);
      const json& k = (*keyframes)[i];
      if (!k.is_object()) return r.fail(where, "expected an object");
      if (auto ok = r.only(k, where, {"time", "posture", "mirror"}); !ok) return ok;
      const json* time = member(k, "time");
      if (!time) return r.fail(where + ".time", "missing");
      auto t = r.number(*time, where + ".time", 0.0, 1e6);
      if (!t) return std::unexpected(t.error());
      if (!p.keyframes.empty() && *t < p.keyframes.back().time + motion::kMinKeyframeSpacing) {
        return r.fail(where + ".time", "not after the previous keyframe's time");
      }
      bool mirror = false;
      if (const json* m = member(k, "mirror")) {
        if (!m->is_boolean()) return r.fail(where + ".mirror", "expected true or false");
        mirror = m->get<bool>();
      }
      const json* posture = member(k, "posture");
      if (!posture) return r.fail(where + ".posture", "missing");
      // Joints not given hold the previous keyframe's value (the start's for the first).
      std::vector<double> q = previous;
      if (auto ok = read_posture_map(r, *posture, where + ".posture", mirror, pairs, q); !ok) {
        return ok;
      }
      p.keyframes.push_back({*t, q});
      previous = q;
    }
    return {};
  }
  auto name = r.string(*motion, "target.motion");
  if (!name) return std::unexpected(name.error());
  const std::filesystem::path file = base.empty() ? std::filesystem::path(*name) : base / *name;
  auto m = motion::Motion::load(file);
  if (!m) return r.fail("target.motion", m.error().message);
  if (m->keyframes().empty()) return r.fail("target.motion", file.string() + ": no keyframes");
  std::vector<int> column;
  for (const std::string& joint : m->joint_names()) {
    auto index = r.motor(joint, "target.motion");
    if (!index) return std::unexpected(index.error());
    column.push_back(*index);
  }
  for (std::size_t i = 0; i < m->keyframes().size(); ++i) {
    const motion::Keyframe& k = m->keyframes()[i];
    std::vector<double> q = previous;
    for (std::size_t c = 0; c < column.size(); ++c) {
      if (!k.sets(c)) continue;
      const robot::Joint& j = r.robot().motor_joint(static_cast<std::size_t>(column[c]));
      if (k.position[c] < j.lower || k.position[c] > j.upper) {
        std::ostringstream s;
        s << file.string() << ": keyframe " << i << ": " << j.name << " = " << k.position[c]
          << " is outside [" << j.lower << ", " << j.upper << "]";
        return r.fail("target.motion", s.str());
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

Result<Magnitude> read_magnitude(const Reader& r, const json& v, const std::string& path) {
  auto s = r.string(v, path);
  if (!s) return std::unexpected(s.error());
  if (*s == "proportional") return Magnitude::kProportional;
  if (*s == "fixed") return Magnitude::kFixed;
  if (*s == "to_target") return Magnitude::kToTarget;
  return r.fail(path, "unknown magnitude '" + *s + "' (proportional, fixed, to_target)");
}

// "pressure": a number (the nominal) or {"nominal", "min", "max"}, fractions of full scale.
Result<void> read_pressure(const Reader& r, const json& v, const std::string& path,
                           RuleDefaults& d) {
  if (v.is_number()) {
    auto x = r.number(v, path, 0.01, 1.0);
    if (!x) return std::unexpected(x.error());
    d.nominal = *x;
    d.min = std::min(d.min, d.nominal);
    d.max = std::max(d.max, d.nominal);
    return {};
  }
  if (!v.is_object()) return r.fail(path, "expected a number or {\"nominal\", \"min\", \"max\"}");
  if (auto ok = r.only(v, path, {"nominal", "min", "max"}); !ok) return ok;
  for (auto [key, field] :
       {std::pair{"nominal", &d.nominal}, std::pair{"min", &d.min}, std::pair{"max", &d.max}}) {
    if (const json* x = member(v, key)) {
      auto n = r.number(*x, path + "." + key, 0.01, 1.0);
      if (!n) return std::unexpected(n.error());
      *field = *n;
    }
  }
  if (!(d.min <= d.nominal && d.nominal <= d.max)) {
    return r.fail(path, "needs min <= nominal <= max");
  }
  return {};
}

Result<RuleDefaults> read_defaults(const Reader& r, const json& v, const std::string& path,
                                   RuleDefaults d) {
  if (const json* x = member(v, "pressure")) {
    if (auto ok = read_pressure(r, *x, path + ".pressure", d); !ok) {
      return std::unexpected(ok.error());
    }
  }
  if (const json* x = member(v, "duration")) {
    auto n = r.number(*x, path + ".duration", 0.02, 10.0);
    if (!n) return std::unexpected(n.error());
    d.duration = *n;
  }
  if (const json* x = member(v, "magnitude")) {
    auto m = read_magnitude(r, *x, path + ".magnitude");
    if (!m) return std::unexpected(m.error());
    d.magnitude = *m;
  }
  return d;
}

Result<Condition> read_condition(const Reader& r, const json& v, const std::string& path,
                                 std::size_t keyframe_count) {
  Condition c;
  if (!v.is_object()) return r.fail(path, "expected an object");
  if (auto ok = r.only(v, path, {"joints", "keyframes"}); !ok) return std::unexpected(ok.error());
  if (const json* joints = member(v, "joints")) {
    const std::string jpath = path + ".joints";
    if (!joints->is_object()) return r.fail(jpath, "expected {\"joint\": {\"min\", \"max\"}}");
    for (const auto& [name, range] : joints->items()) {
      const std::string where = json_member_path(jpath, name);
      auto m = r.motor(name, where);
      if (!m) return std::unexpected(m.error());
      if (!range.is_object()) return r.fail(where, "expected {\"min\": rad, \"max\": rad}");
      if (auto ok = r.only(range, where, {"min", "max"}); !ok) return std::unexpected(ok.error());
      Condition::JointRange jr;
      jr.motor = *m;
      if (const json* x = member(range, "min")) {
        auto n = r.number(*x, where + ".min", -1e3, 1e3);
        if (!n) return std::unexpected(n.error());
        jr.min = *n;
      }
      if (const json* x = member(range, "max")) {
        auto n = r.number(*x, where + ".max", -1e3, 1e3);
        if (!n) return std::unexpected(n.error());
        jr.max = *n;
      }
      if (!member(range, "min") && !member(range, "max")) {
        return r.fail(where, "give \"min\", \"max\" or both");
      }
      if (!(jr.min < jr.max)) return r.fail(where, "needs min < max");
      c.joints.push_back(jr);
    }
  }
  if (const json* keyframes = member(v, "keyframes")) {
    const std::string kpath = path + ".keyframes";
    if (!keyframes->is_array() || keyframes->empty()) {
      return r.fail(kpath, "expected a non-empty array of keyframe indices");
    }
    for (std::size_t i = 0; i < keyframes->size(); ++i) {
      const std::string where = json_element_path(kpath, i);
      const json& k = (*keyframes)[i];
      if (!k.is_number_integer()) return r.fail(where, "expected a keyframe index (integer)");
      const auto index = k.get<long long>();
      if (index < 0 || index >= static_cast<long long>(keyframe_count)) {
        return r.fail(where, "keyframe " + std::to_string(index) +
                                 " does not exist (the target has " +
                                 std::to_string(keyframe_count) + ")");
      }
      c.keyframes.push_back(static_cast<int>(index));
    }
  }
  return c;
}

Result<void> read_protocol(const Reader& r, const json& protocol, Profile& p) {
  const std::string path = "protocol";
  if (!protocol.is_object()) return r.fail(path, "expected an object");
  if (auto ok = r.only(protocol, path, {"superpose", "defaults", "rules"}); !ok) return ok;
  if (const json* s = member(protocol, "superpose")) {
    if (!s->is_number_integer() || s->get<long long>() < 1 || s->get<long long>() > 4) {
      return r.fail("protocol.superpose", "expected an integer from 1 to 4");
    }
    p.superpose = static_cast<int>(s->get<long long>());
  }
  RuleDefaults defaults;
  if (const json* d = member(protocol, "defaults")) {
    if (!d->is_object()) return r.fail("protocol.defaults", "expected an object");
    if (auto ok = r.only(*d, "protocol.defaults", {"pressure", "duration", "magnitude"}); !ok) {
      return ok;
    }
    auto read = read_defaults(r, *d, "protocol.defaults", defaults);
    if (!read) return std::unexpected(read.error());
    defaults = *read;
  }
  const json* rules = member(protocol, "rules");
  if (!rules) return r.fail("protocol.rules", "missing");
  if (!rules->is_array() || rules->empty()) {
    return r.fail("protocol.rules", "expected a non-empty array");
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < rules->size(); ++i) {
    const std::string where = json_element_path("protocol.rules", i);
    const json& v = (*rules)[i];
    if (!v.is_object()) return r.fail(where, "expected an object");
    if (auto ok = r.only(
            v, where, {"name", "sensors", "change", "pressure", "duration", "magnitude", "when"});
        !ok) {
      return ok;
    }
    Rule rule;
    if (const json* n = member(v, "name")) {
      auto s = r.string(*n, where + ".name");
      if (!s) return std::unexpected(s.error());
      rule.name = *s;
    } else {
      rule.name = "rule " + std::to_string(i);
    }
    if (!names.insert(rule.name).second) {
      return r.fail(where + ".name", "duplicate rule name '" + rule.name + "'");
    }
    const json* sensors = member(v, "sensors");
    if (!sensors) return r.fail(where + ".sensors", "missing");
    if (!sensors->is_array() || sensors->empty()) {
      return r.fail(where + ".sensors", "expected a non-empty array of sensor names");
    }
    for (std::size_t s = 0; s < sensors->size(); ++s) {
      const std::string spath = json_element_path(where + ".sensors", s);
      auto index = r.sensor((*sensors)[s], spath);
      if (!index) return std::unexpected(index.error());
      if (std::ranges::find(rule.sensors, *index) != rule.sensors.end()) {
        return r.fail(spath, "sensor given twice");
      }
      rule.sensors.push_back(*index);
    }
    std::ranges::sort(rule.sensors);
    const json* change = member(v, "change");
    if (!change) return r.fail(where + ".change", "missing");
    if (!change->is_object() || change->empty()) {
      return r.fail(where + ".change", "expected a non-empty object {\"joint\": rad, ...}");
    }
    rule.change.assign(r.robot().motor_count(), 0.0);
    for (const auto& [name, value] : change->items()) {
      const std::string cpath = json_member_path(where + ".change", name);
      auto m = r.motor(name, cpath);
      if (!m) return std::unexpected(m.error());
      auto x = r.number(value, cpath, -3.0, 3.0);
      if (!x) return std::unexpected(x.error());
      if (*x == 0.0) return r.fail(cpath, "a zero change says nothing (leave the joint out)");
      rule.change[static_cast<std::size_t>(*m)] = *x;
    }
    auto own = read_defaults(r, v, where, defaults);
    if (!own) return std::unexpected(own.error());
    rule.nominal = own->nominal;
    rule.min = own->min;
    rule.max = own->max;
    rule.duration = own->duration;
    rule.magnitude = own->magnitude;
    if (const json* when = member(v, "when")) {
      auto c = read_condition(r, *when, where + ".when", p.keyframes.size());
      if (!c) return std::unexpected(c.error());
      rule.when = std::move(*c);
    }
    p.rules.push_back(std::move(rule));
  }
  return {};
}

Result<void> read_noise(const Reader& r, const json& v, Profile& p) {
  const std::string path = "noise";
  if (!v.is_object()) return r.fail(path, "expected an object");
  if (auto ok = r.only(v, path, {"pressure", "placement", "show", "show_fraction"}); !ok) {
    return ok;
  }
  for (auto [key, field, hi] :
       {std::tuple{"pressure", &p.noise.pressure, 0.5},
        std::tuple{"placement", &p.noise.placement, 1.0}, std::tuple{"show", &p.noise.show, 0.5}}) {
    if (const json* x = member(v, key)) {
      auto n = r.number(*x, path + "." + key, 0.0, hi);
      if (!n) return std::unexpected(n.error());
      *field = *n;
    }
  }
  if (const json* f = member(v, "show_fraction")) {
    const std::string fpath = "noise.show_fraction";
    if (!f->is_array() || f->size() != 2) return r.fail(fpath, "expected [min, max]");
    auto lo = r.number((*f)[0], fpath + "[0]", 0.1, 2.0);
    if (!lo) return std::unexpected(lo.error());
    auto hi = r.number((*f)[1], fpath + "[1]", 0.1, 2.0);
    if (!hi) return std::unexpected(hi.error());
    if (*lo > *hi) return r.fail(fpath, "needs min <= max");
    p.noise.show_min = *lo;
    p.noise.show_max = *hi;
  }
  return {};
}

Result<void> read_judge(const Reader& r, const json& v, Profile& p) {
  const std::string path = "judge";
  if (!v.is_object()) return r.fail(path, "expected an object");
  if (auto ok = r.only(v, path, {"kind", "slack", "min_progress", "notice_misplaced"}); !ok) {
    return ok;
  }
  if (const json* k = member(v, "kind")) {
    auto s = r.string(*k, "judge.kind");
    if (!s) return std::unexpected(s.error());
    if (*s == "intent") {
      p.judge = Judge::kIntent;
    } else if (*s == "outcome") {
      p.judge = Judge::kOutcome;
    } else {
      return r.fail("judge.kind", "unknown judge '" + *s + "' (intent, outcome)");
    }
  }
  if (const json* x = member(v, "slack")) {
    auto n = r.number(*x, "judge.slack", 0.0, 1.0);
    if (!n) return std::unexpected(n.error());
    p.slack = *n;
  }
  if (const json* x = member(v, "min_progress")) {
    auto n = r.number(*x, "judge.min_progress", 0.0, 1.0);
    if (!n) return std::unexpected(n.error());
    p.min_progress = *n;
  }
  if (const json* x = member(v, "notice_misplaced")) {
    auto n = r.number(*x, "judge.notice_misplaced", 0.0, 1.0);
    if (!n) return std::unexpected(n.error());
    p.notice_misplaced = *n;
  }
  return {};
}

Result<void> read_time(const Reader& r, const json& v, Profile& p) {
  if (!v.is_object()) return r.fail("time", "expected an object");
  if (auto ok = r.only(v, "time",
                       {"touch", "teach", "teach_per_joint", "slider_per_joint", "per_keyframe"});
      !ok) {
    return ok;
  }
  for (auto [key, field] : {std::pair{"touch", &p.time.touch}, std::pair{"teach", &p.time.teach},
                            std::pair{"teach_per_joint", &p.time.teach_per_joint},
                            std::pair{"slider_per_joint", &p.time.slider_per_joint},
                            std::pair{"per_keyframe", &p.time.per_keyframe}}) {
    if (const json* x = member(v, key)) {
      auto n = r.number(*x, std::string("time.") + key, 0.0, 3600.0);
      if (!n) return std::unexpected(n.error());
      *field = *n;
    }
  }
  return {};
}

}  // namespace

Result<Profile> parse_profile(std::string_view text, std::string_view source_view,
                              const robot::Description& robot, const std::filesystem::path& base) {
  const std::string source(source_view);
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {
    // The parse error's message carries "at line L, column C".
    return make_error(source + ": malformed JSON: " + e.what());
  }
  const Reader r(text, source, robot);
  if (!doc.is_object()) return r.fail("", "expected a JSON object");
  if (auto ok = r.only(doc, "",
                       {"format", "version", "name", "description", "seed", "tolerance", "target",
                        "protocol", "noise", "judge", "limits", "time"});
      !ok) {
    return std::unexpected(ok.error());
  }
  const json* format = member(doc, "format");
  if (!format || !format->is_string()) return r.fail("format", "missing or not a string");
  if (format->get<std::string>() != kProfileFormat) {
    return r.fail("format", "unknown format \"" + format->get<std::string>() + "\" (expected \"" +
                                std::string(kProfileFormat) + "\")");
  }
  const json* version = member(doc, "version");
  if (!version || !version->is_number_integer()) {
    return r.fail("version", "missing or not an integer");
  }
  const auto v = version->get<long long>();
  if (v > kProfileVersion) {
    return r.fail("version", "file is version " + std::to_string(v) +
                                 ", this build reads up to version " +
                                 std::to_string(kProfileVersion));
  }
  if (v < 1) return r.fail("version", "invalid version " + std::to_string(v));

  Profile p;
  const json* name = member(doc, "name");
  if (!name) return r.fail("name", "missing");
  auto n = r.string(*name, "name");
  if (!n) return std::unexpected(n.error());
  if (n->empty()) return r.fail("name", "empty");
  p.name = *n;
  if (const json* d = member(doc, "description")) {
    auto s = r.string(*d, "description");
    if (!s) return std::unexpected(s.error());
    p.description = *s;
  }
  if (const json* s = member(doc, "seed")) {
    if (!s->is_number_unsigned()) return r.fail("seed", "expected a non-negative integer");
    p.seed = s->get<std::uint64_t>();
  }
  const json* tolerance = member(doc, "tolerance");
  if (!tolerance) return r.fail("tolerance", "missing");
  auto tol = r.number(*tolerance, "tolerance", 1e-4, 1.0);
  if (!tol) return std::unexpected(tol.error());
  p.tolerance = *tol;

  const json* target = member(doc, "target");
  if (!target) return r.fail("target", "missing");
  if (auto ok = read_target(r, *target, base, p); !ok) return std::unexpected(ok.error());
  const json* protocol = member(doc, "protocol");
  if (!protocol) return r.fail("protocol", "missing");
  if (auto ok = read_protocol(r, *protocol, p); !ok) return std::unexpected(ok.error());
  if (const json* noise = member(doc, "noise")) {
    if (auto ok = read_noise(r, *noise, p); !ok) return std::unexpected(ok.error());
  }
  if (const json* judge = member(doc, "judge")) {
    if (auto ok = read_judge(r, *judge, p); !ok) return std::unexpected(ok.error());
  }
  if (const json* limits = member(doc, "limits")) {
    if (!limits->is_object()) return r.fail("limits", "expected an object");
    if (auto ok = r.only(*limits, "limits", {"touches_per_keyframe"}); !ok) {
      return std::unexpected(ok.error());
    }
    if (const json* t = member(*limits, "touches_per_keyframe")) {
      if (!t->is_number_integer() || t->get<long long>() < 1 || t->get<long long>() > 100000) {
        return r.fail("limits.touches_per_keyframe", "expected an integer from 1 to 100000");
      }
      p.touches_per_keyframe = static_cast<int>(t->get<long long>());
    }
  }
  if (const json* time = member(doc, "time")) {
    if (auto ok = read_time(r, *time, p); !ok) return std::unexpected(ok.error());
  }
  return p;
}

Result<Profile> load_profile(const std::filesystem::path& path, const robot::Description& robot) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(path.string() + ": cannot open");
  std::ostringstream text;
  text << in.rdbuf();
  auto p = parse_profile(text.str(), path.string(), robot, path.parent_path());
  if (p) p->source = path;
  return p;
}

std::vector<std::string> coverage_gaps(const Profile& profile, const robot::Description& robot) {
  std::vector<std::string> gaps;
  std::vector<double> previous = profile.start;
  for (std::size_t k = 0; k < profile.keyframes.size(); ++k) {
    const std::vector<double>& q = profile.keyframes[k].posture;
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
