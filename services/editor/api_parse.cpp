// Request bodies into typed requests (api_parse.hpp): tbt::json's checks, errors naming the field.
#include "api_parse.hpp"

#include "tbt/json/fields.hpp"

namespace tbt::editor {

namespace {

using tbt::json::Document;
using tbt::json::Json;
using tbt::json::Node;

// Errors read "field 'time': must be a number, not null" (no source: the request is the place).
const Document& body_document() {
  static const Document document("", tbt::json::Style::kField);
  return document;
}

// The body, a JSON object; an empty body is {} when `required` is false, else refused naming
// `what` should be sent.
Result<Json> read_body(std::string_view text, bool required, std::string_view what = "a JSON object") {
  if (text.empty()) {
    if (required) return make_error("a body is required: " + std::string(what));
    return Json::object();
  }
  TBT_TRY(value, body_document().parse(text));
  if (auto o = Node(body_document(), value).object(); !o) return std::unexpected(o.error());
  return value;
}

// An optional member: nullopt when absent, else `read` of it (its error when it fails).
template <class F>
auto optional_member(const Node& body, std::string_view key, F read)
    -> Result<std::optional<typename decltype(read(std::declval<Node>()))::value_type>> {
  using T = typename decltype(read(std::declval<Node>()))::value_type;
  const auto n = body.optional(key);
  if (!n) return std::optional<T>();
  auto v = read(*n);
  if (!v) return std::unexpected(v.error());
  return std::optional<T>(std::move(*v));
}

Result<motion::Interpolation> interpolation_of(const Node& body, std::string_view key,
                                               motion::Interpolation fallback, bool required) {
  std::string text;
  if (required) {
    TBT_TRY(s, body.string(key));
    text = std::move(s);
  } else {
    TBT_TRY(s, optional_member(body, key, [](const Node& n) { return n.string(); }));
    if (!s) return fallback;
    text = std::move(*s);
  }
  return motion::interpolation_from_string(text);
}

}  // namespace

Result<NameRequest> parse_name_request(std::string_view text) {
  TBT_TRY(value, read_body(text, true, "{\"name\": motion name}"));
  const Node body(body_document(), value);
  TBT_TRY(name, body.string("name"));
  return NameRequest{std::move(name)};
}

Result<ExportRequest> parse_export_request(std::string_view text) {
  TBT_TRY(value, read_body(text, true, "{\"name\", \"rate\"}"));
  const Node body(body_document(), value);
  ExportRequest r;
  TBT_TRY(name, body.string("name"));
  r.name = std::move(name);
  TBT_TRY(rate, optional_member(body, "rate", [](const Node& n) { return n.number(); }));
  r.rate = rate.value_or(r.rate);
  TBT_TRY(interpolation, interpolation_of(body, "interpolation", r.interpolation, false));
  r.interpolation = interpolation;
  return r;
}

Result<PlayRequest> parse_play_request(std::string_view text) {
  TBT_TRY(value, read_body(text, false));
  const Node body(body_document(), value);
  PlayRequest r;
  TBT_TRY(speed, optional_member(body, "speed", [](const Node& n) { return n.number(); }));
  r.speed = speed;
  TBT_TRY(loop, optional_member(body, "loop", [](const Node& n) { return n.boolean(); }));
  r.loop = loop;
  return r;
}

Result<SeekRequest> parse_seek_request(std::string_view text) {
  TBT_TRY(value, read_body(text, true, "{\"time\": seconds}"));
  const Node body(body_document(), value);
  TBT_TRY(time, body.number("time"));
  return SeekRequest{time};
}

Result<InsertKeyframeRequest> parse_insert_keyframe_request(std::string_view text) {
  TBT_TRY(value, read_body(text, false));
  const Node body(body_document(), value);
  InsertKeyframeRequest r;
  TBT_TRY(time, optional_member(body, "time", [](const Node& n) { return n.number(); }));
  r.time = time;
  TBT_TRY(position, optional_member(body, "position",
                                    [](const Node& n) { return n.numbers<double>(); }));
  r.position = std::move(position);
  return r;
}

Result<PasteRequest> parse_paste_request(std::string_view text) {
  TBT_TRY(value,
          read_body(text, true, "{\"keyframes\": [{\"time\", \"position\", \"mask\"?}, ...]}"));
  const Node body(body_document(), value);
  TBT_TRY(list, body.array("keyframes"));
  if (list.size() == 0) return list.fail("no keyframes given");
  PasteRequest r;
  for (std::size_t i = 0; i < list.size(); ++i) {
    TBT_TRY(k, list.element(i).object());
    motion::Keyframe keyframe;
    TBT_TRY(time, k.number("time"));
    keyframe.time = time;
    TBT_TRY(position_node, k.required("position"));
    TBT_TRY(position, position_node.numbers<double>());
    keyframe.position = std::move(position);
    if (auto mask = k.optional("mask")) {
      TBT_TRY(flags, mask->array());
      // [] would read as "no mask", a whole keyframe: what the file format refuses.
      if (flags.size() == 0)
        return flags.fail("must not be empty (leave it out: a whole keyframe)");
      for (std::size_t j = 0; j < flags.size(); ++j) {
        TBT_TRY(flag, flags.element(j).boolean());
        keyframe.mask.push_back(flag);
      }
    }
    r.keyframes.push_back(std::move(keyframe));
  }
  return r;
}

Result<MoveKeyframeRequest> parse_move_keyframe_request(std::string_view text) {
  TBT_TRY(value, read_body(text, true, "{\"index\", \"time\"}"));
  const Node body(body_document(), value);
  TBT_TRY(index, body.integer<std::size_t>("index"));
  TBT_TRY(time, body.number("time"));
  return MoveKeyframeRequest{index, time};
}

Result<KeyframeIndexRequest> parse_keyframe_index_request(std::string_view text) {
  TBT_TRY(value, read_body(text, true, "{\"index\"}"));
  const Node body(body_document(), value);
  TBT_TRY(index, body.integer<std::size_t>("index"));
  return KeyframeIndexRequest{index};
}

Result<SelectionRequest> parse_selection_request(std::string_view text, bool with_shift) {
  TBT_TRY(value, read_body(text, true, with_shift ? "{\"indices\": [...], \"shift\"}"
                                                  : "{\"indices\": [...]}"));
  const Node body(body_document(), value);
  TBT_TRY(list, body.array("indices"));
  if (list.size() == 0) return list.fail("no keyframe given");
  if (list.size() > kMaxSelection)
    return list.fail("has " + std::to_string(list.size()) + " indices, at most " +
                     std::to_string(kMaxSelection));
  SelectionRequest r;
  for (std::size_t i = 0; i < list.size(); ++i) {
    TBT_TRY(index, list.element(i).integer<std::size_t>());
    r.indices.push_back(index);
  }
  if (with_shift) {
    TBT_TRY(shift, body.number("shift"));
    r.shift = shift;
  }
  return r;
}

Result<InterpolationRequest> parse_interpolation_request(std::string_view text) {
  TBT_TRY(value, read_body(text, true, "{\"interpolation\": \"linear\" | \"smooth\"}"));
  const Node body(body_document(), value);
  TBT_TRY(interpolation,
          interpolation_of(body, "interpolation", motion::Interpolation::kLinear, true));
  return InterpolationRequest{interpolation};
}

Result<JointsRequest> parse_joints_request(std::string_view text) {
  TBT_TRY(value, read_body(text, true, "{\"joint name\": rad, ...}"));
  const Node body(body_document(), value);
  JointsRequest r;
  for (const auto& [name, node] : body.members()) {
    TBT_TRY(v, node.number());  // rad
    r.values.emplace_back(name, v);
  }
  if (r.values.empty()) return make_error("no joints given");
  return r;
}

Result<PedalRequest> parse_pedal_request(std::string_view text) {
  TBT_TRY(value,
          read_body(text, true, "{\"pressed\": true | false, \"episode\"?: shown episode id}"));
  const Node body(body_document(), value);
  PedalRequest r;
  TBT_TRY(pressed, body.boolean("pressed"));
  r.pressed = pressed;
  if (auto n = body.optional("episode"); n && !n->value().is_null()) {
    TBT_TRY(episode, n->integer<std::uint64_t>(1));  // the shown episode's id
    r.episode = episode;
  }
  return r;
}

Result<HoldRequest> parse_hold_request(std::string_view text) {
  TBT_TRY(value, read_body(text, true, "{\"held\": true | false}"));
  const Node body(body_document(), value);
  TBT_TRY(held, body.boolean("held"));
  return HoldRequest{held};
}

Result<CompliantRequest> parse_compliant_request(std::string_view text) {
  TBT_TRY(value, read_body(text, true, "{\"joints\": [names]}"));
  const Node body(body_document(), value);
  TBT_TRY(list, body.array("joints"));
  CompliantRequest r;
  for (std::size_t k = 0; k < list.size(); ++k) {
    TBT_TRY(name, list.element(k).string());
    r.joints.push_back(std::move(name));
  }
  return r;
}

Result<TouchRequest> parse_touch_request(std::string_view text) {
  TBT_TRY(value, read_body(text, true, "{\"sensor\", \"force\", \"duration\"}"));
  const Node body(body_document(), value);
  TouchRequest r;
  TBT_TRY(sensor, body.integer<int>("sensor", 0));
  r.sensor = sensor;
  TBT_TRY(force, body.number("force"));
  r.force = force;
  TBT_TRY(duration, optional_member(body, "duration", [](const Node& n) { return n.number(); }));
  r.duration = duration.value_or(r.duration);
  return r;
}

Result<motion::Motion> parse_motion_request(std::string_view text) {
  return motion::Motion::from_json_text(text, "request body");
}

}  // namespace tbt::editor
