// The interchange file's parser and writer (interchange.hpp).
#include "interchange.hpp"

#include <charconv>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tbt/json/fields.hpp"

namespace tbt::examples::interchange {
namespace {

template <class... A>
std::string cat(const A&... parts) {
  std::ostringstream out;
  (out << ... << parts);
  return out.str();
}

std::string describe(const RobotInfo& r, const char* verb) {
  return cat("'", r.name, "' ", verb, " ", r.motors, " motors, ", r.sensors,
             " sensors and context ", r.context, " (fingerprint ", hex16(r.fingerprint), ")");
}

std::optional<ExampleState> state_from_string(std::string_view s) {
  if (s == "active") return ExampleState::kActive;
  if (s == "disabled") return ExampleState::kDisabled;
  return std::nullopt;
}

#define TBT_TRY_ASSIGN(lhs, expr)                            \
  do {                                                       \
    auto tbt_tmp_ = (expr);                                  \
    if (!tbt_tmp_) return std::unexpected(tbt_tmp_.error()); \
    lhs = std::move(*tbt_tmp_);                              \
  } while (false)

// One line of the file, parsed; its errors read "file:line: field 'name': what" (tbt::json).
Result<json::Json> parse_line(const json::Document& line, std::string_view text) {
  TBT_TRY(value, line.parse(text));
  if (auto object = json::Node(line, value).object(); !object) {
    return std::unexpected(object.error());
  }
  return value;
}

struct Header {
  RobotInfo robot;
  std::optional<std::uint64_t> count;
  std::uint64_t version = 0;
};

Result<Header> read_header(const json::Document& line, std::string_view text) {
  TBT_TRY(value, parse_line(line, text));
  const json::Node j(line, value);
  TBT_TRY(format, j.string("format"));
  if (format != kFormat) return j.fail_at("format", cat("'", format, "' is not '", kFormat, "'"));
  TBT_TRY(version, j.integer<std::uint64_t>("version"));
  if (version < static_cast<std::uint64_t>(kOldestFileVersion) ||
      version > static_cast<std::uint64_t>(kFileVersion)) {
    return j.fail_at(
        "version", cat(version, " is not a version this build reads (", kOldestFileVersion, " to ",
                       kFileVersion, version > kFileVersion ? "; use a newer TbT)" : ")"));
  }
  TBT_TRY(robot, j.object("robot"));
  Header h;
  h.version = version;
  TBT_TRY_ASSIGN(h.robot.name, robot.string("name"));
  TBT_TRY(fp, robot.string("fingerprint"));
  auto parsed = parse_hex16(fp);
  if (!parsed) return robot.fail_at("fingerprint", cat("'", fp, "' is not 16 hex digits"));
  h.robot.fingerprint = *parsed;
  TBT_TRY_ASSIGN(h.robot.motors, robot.integer<std::size_t>("motors"));
  TBT_TRY_ASSIGN(h.robot.sensors, robot.integer<std::size_t>("sensors"));
  TBT_TRY_ASSIGN(h.robot.context, robot.integer<std::size_t>("context"));
  if (auto count = j.optional("count")) TBT_TRY_ASSIGN(h.count, count->integer<std::uint64_t>());
  return h;
}

// `context`: the length every example's context has (versions 1 and 2: the header's), or
// nothing: either layout, each example its own (version 3; check_record checks which).
Result<Record> read_example(const json::Document& line, std::string_view text,
                            const RobotInfo& robot, std::uint64_t version,
                            std::optional<std::size_t> context) {
  TBT_TRY(value, parse_line(line, text));
  const json::Node j(line, value);
  Record r;
  TBT_TRY_ASSIGN(r.original_id, j.integer<std::uint64_t>("id", 1));
  TBT_TRY_ASSIGN(r.episode, j.integer<std::uint64_t>("episode"));
  TBT_TRY_ASSIGN(r.user, j.string("user"));
  TBT_TRY_ASSIGN(r.time, j.number("time"));
  TBT_TRY_ASSIGN(r.touch, j.numbers<float>("touch", robot.sensors, "sensor"));
  if (context) {
    TBT_TRY_ASSIGN(r.context, j.numbers<double>("context", *context, "context component"));
  } else {
    TBT_TRY(values, j.required("context"));
    TBT_TRY_ASSIGN(r.context, values.numbers<double>());
  }
  TBT_TRY_ASSIGN(r.shown, j.numbers<double>("shown", robot.motors, "motor"));
  TBT_TRY_ASSIGN(r.stored, j.numbers<double>("stored", robot.motors, "motor"));
  TBT_TRY_ASSIGN(r.prediction_before,
                 j.numbers<double>("prediction_before", robot.motors, "motor"));
  TBT_TRY_ASSIGN(r.motion, j.string("motion"));
  TBT_TRY_ASSIGN(r.keyframe, j.integer<int>("keyframe", -1));
  TBT_TRY_ASSIGN(r.config, j.string("config"));
  if (version >= 2) {  // version 1 had no state: every example active
    TBT_TRY(state, j.string("state"));
    auto parsed = state_from_string(state);
    if (!parsed) return j.fail_at("state", cat("'", state, "' is not 'active' or 'disabled'"));
    r.state = *parsed;
  }
  // The same plausibility as the live path: an export cannot carry what teaching would refuse.
  if (auto problem = check_record(r, robot)) return line.fail({}, *problem);
  return r;
}

#undef TBT_TRY_ASSIGN

bool blank(std::string_view s) {
  return s.find_first_not_of(" \t\r") == std::string_view::npos;
}

}  // namespace

std::string hex16(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

std::optional<std::uint64_t> parse_hex16(std::string_view s) {
  if (s.size() != 16) return std::nullopt;
  std::uint64_t v = 0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v, 16);
  if (ec != std::errc{} || end != s.data() + s.size()) return std::nullopt;
  return v;
}

std::size_t base_of(std::size_t context, std::size_t motors) {
  return context == cog_context(motors) ? base_context(motors) : context;
}

std::optional<std::string> robot_mismatch(const RobotInfo& theirs, const RobotInfo& ours) {
  std::string differs;
  auto add = [&](bool d, const char* what) {
    if (d) differs += differs.empty() ? what : cat(", ", what);
  };
  add(theirs.fingerprint != ours.fingerprint, "fingerprint");
  add(theirs.motors != ours.motors, "motors");
  add(theirs.sensors != ours.sensors, "sensors");
  add(base_of(theirs.context, theirs.motors) != base_of(ours.context, ours.motors), "context");
  if (differs.empty()) return std::nullopt;
  return cat("made for robot ", describe(theirs, "with"), ", this robot ", describe(ours, "has"),
             " (differs in ", differs, ")");
}

Result<Parsed> parse(std::string_view name, std::string_view content, const RobotInfo& robot) {
  Parsed out;
  std::map<std::uint64_t, std::size_t> line_of_id;
  bool have_header = false;
  std::optional<std::uint64_t> announced;
  std::uint64_t version = 0;
  std::optional<std::size_t> context;  // every example's context length, where the file fixes one
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos < content.size()) {
    std::size_t end = content.find('\n', pos);
    if (end == std::string_view::npos) end = content.size();
    std::string_view text = content.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
    const json::Document line(cat(name, ":", line_no), json::Style::kField);
    if (!have_header) {
      auto h = read_header(line, text);
      if (!h) return std::unexpected(h.error());
      if (auto m = robot_mismatch(h->robot, robot)) return line.fail("robot", *m);
      announced = h->count;
      version = h->version;
      const std::size_t base = base_context(h->robot.motors);
      if (version >= 3 && h->robot.context != base) {
        return line.fail("robot.context",
                         cat(h->robot.context, ", not the base context length ", base,
                             " (the joints and the tilt) of a version-", version, " file"));
      }
      if (version < 3) context = h->robot.context;
      have_header = true;
      continue;
    }
    if (blank(text)) continue;
    auto r = read_example(line, text, robot, version, context);
    if (!r) return std::unexpected(r.error());
    auto [it, fresh] = line_of_id.emplace(r->original_id, line_no);
    if (!fresh) return line.fail("id", cat(r->original_id, " repeats line ", it->second));
    out.records.push_back(std::move(*r));
    out.lines.push_back(line_no);
  }
  if (!have_header) return make_error(cat(name, ":1: empty file, no header line"));
  if (announced && *announced != out.records.size()) {
    return make_error(cat(name, ":", line_no, ": the header announces ", *announced,
                          " examples, the file holds ", out.records.size(), " (truncated?)"));
  }
  return out;
}

Result<std::string> write(const RobotInfo& r, const std::vector<Record>& records,
                          std::int64_t exported) {
  using nlohmann::ordered_json;
  std::string out;
  try {
    const ordered_json header = {
        {"format", std::string(kFormat)},
        {"version", kFileVersion},
        {"robot",
         {{"name", r.name},
          {"fingerprint", hex16(r.fingerprint)},
          {"motors", r.motors},
          {"sensors", r.sensors},
          {"context", base_context(r.motors)}}},
        {"exported", exported},
        {"count", records.size()},
    };
    out += header.dump();
    out += '\n';
    for (const Record& e : records) {
      const ordered_json line = {
          {"id", e.id},
          {"episode", e.episode},
          {"user", e.user},
          {"time", e.time},
          {"touch", e.touch},
          {"context", e.context},
          {"shown", e.shown},
          {"stored", e.stored},
          {"prediction_before", e.prediction_before},
          {"motion", e.motion},
          {"keyframe", e.keyframe},
          {"config", e.config},
          {"state", to_string(e.state)},
      };
      out += line.dump();
      out += '\n';
    }
  } catch (const std::exception& ex) {
    return make_error(cat("cannot write the examples file: ", ex.what()));
  }
  return out;
}

}  // namespace tbt::examples::interchange
