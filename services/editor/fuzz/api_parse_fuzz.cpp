// libFuzzer target: any byte string as the body of every request of the editor's API
// (api_parse.hpp). Beyond "no crash, no sanitizer report" it checks, for every input and every
// endpoint:
//   - the verdict is a plain reference's, written from the API's documentation over the value
//     nlohmann parses (accepted exactly when each field is present or absent as documented and of
//     its type: numbers, a non-negative index, a sensor id that an int holds, an episode >= 1, an
//     interpolation that exists, at least one joint);
//   - a refusal is a non-empty, valid UTF-8 message, short but for the names it quotes;
//   - an accepted request holds only finite numbers and valid UTF-8 names, and written back as a
//     body it parses to the same request;
//   - PUT /api/motion: what is accepted writes a file that reads back the same.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api_parse.hpp"
#include "tbt/core/text.hpp"
#include "tbt/json/fields.hpp"

namespace {

using namespace tbt::editor;
using Json = nlohmann::json;

void check(bool ok, const char* what, std::string_view detail = {}) {
  if (!ok) {
    std::fprintf(stderr, "api_parse_fuzz: check failed: %s [%.*s]\n", what,
                 static_cast<int>(std::min<std::size_t>(detail.size(), 2000)), detail.data());
    std::abort();
  }
}

// The verdict against the reference; a refusal's message; an acceptance passed to `accepted`.
template <class T, class F>
void verdict(const char* endpoint, const tbt::Result<T>& got, bool want, std::size_t size,
             F accepted) {
  if (got.has_value() != want) {
    check(false, endpoint,
          got ? "accepted, the reference refuses" : "refused: " + got.error().message);
  }
  if (!got) {
    const std::string& why = got.error().message;
    check(!why.empty(), "a refusal says why", endpoint);
    check(tbt::is_valid_utf8(why), "a refusal is valid UTF-8", why);
    check(why.size() <= 600 + 2 * size, "a refusal is short", why);
    return;
  }
  accepted(*got);
}

bool absent_or(const Json& body, const char* key, bool (Json::*is)() const noexcept) {
  return !body.contains(key) || (body[key].*is)();
}

bool is_interpolation(const Json& v) {
  return v.is_string() && (v.get<std::string>() == "linear" || v.get<std::string>() == "smooth");
}

bool is_index(const Json& v) {
  return v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0);
}

std::string text_of(const Json& j) {
  return j.dump();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // The reference sees what the editor's parser sees: tbt::json's document (its own fuzzer checks
  // that against nlohmann's), an object or nothing.
  const tbt::json::Document doc("");
  const auto parsed = text.empty() ? tbt::Result<Json>(Json::object()) : doc.parse(text);
  const bool object = parsed && parsed->is_object();
  const Json body = object ? *parsed : Json::object();
  const bool empty = text.empty();
  const auto has = [&](const char* key) { return object && body.contains(key); };
  const auto at = [&](const char* key) -> const Json& { return body.at(key); };

  verdict("name", parse_name_request(text), !empty && has("name") && at("name").is_string(), size,
          [&](const NameRequest& r) {
            check(tbt::is_valid_utf8(r.name), "a name is valid UTF-8");
            auto again = parse_name_request(text_of({{"name", r.name}}));
            check(again && again->name == r.name, "a name request round-trips");
          });

  verdict("export", parse_export_request(text),
          !empty && object && has("name") && at("name").is_string() &&
              absent_or(body, "rate", &Json::is_number) &&
              (!has("interpolation") || is_interpolation(at("interpolation"))),
          size, [&](const ExportRequest& r) {
            check(std::isfinite(r.rate), "an export rate is finite");
            auto again = parse_export_request(text_of(
                {{"name", r.name},
                 {"rate", r.rate},
                 {"interpolation", std::string(tbt::motion::to_string(r.interpolation))}}));
            check(again && again->name == r.name && again->rate == r.rate &&
                      again->interpolation == r.interpolation,
                  "an export request round-trips");
          });

  verdict("play", parse_play_request(text),
          (empty || object) && absent_or(body, "speed", &Json::is_number) &&
              absent_or(body, "loop", &Json::is_boolean),
          size, [&](const PlayRequest& r) {
            check(!r.speed || std::isfinite(*r.speed), "a speed is finite");
            Json j = Json::object();
            if (r.speed) j["speed"] = *r.speed;
            if (r.loop) j["loop"] = *r.loop;
            auto again = parse_play_request(text_of(j));
            check(again && again->speed == r.speed && again->loop == r.loop,
                  "a play request round-trips");
          });

  verdict("seek", parse_seek_request(text), has("time") && at("time").is_number(), size,
          [&](const SeekRequest& r) {
            check(std::isfinite(r.time), "a seek time is finite");
            auto again = parse_seek_request(text_of({{"time", r.time}}));
            check(again && again->time == r.time, "a seek request round-trips");
          });

  bool positions = true;
  if (has("position")) {
    positions = at("position").is_array();
    for (const Json& v : positions ? at("position") : Json::array()) {
      positions = positions && v.is_number();
    }
  }
  verdict("insert keyframe", parse_insert_keyframe_request(text),
          (empty || object) && absent_or(body, "time", &Json::is_number) && positions, size,
          [&](const InsertKeyframeRequest& r) {
            check(!r.time || std::isfinite(*r.time), "a keyframe time is finite");
            Json j = Json::object();
            if (r.time) j["time"] = *r.time;
            if (r.position) {
              for (double p : *r.position) check(std::isfinite(p), "a position is finite");
              j["position"] = *r.position;
            }
            auto again = parse_insert_keyframe_request(text_of(j));
            check(again && again->time == r.time && again->position == r.position,
                  "an insert request round-trips");
          });

  // A paste: a non-empty array of keyframes, each an object with a number "time", an array of
  // numbers "position" and, if present, a non-empty array of booleans "mask" (absent: a whole
  // keyframe; other members ignored).
  bool paste = !empty && has("keyframes") && at("keyframes").is_array() && !at("keyframes").empty();
  for (const Json& k : paste ? at("keyframes") : Json::array()) {
    paste = paste && k.is_object() && k.contains("time") && k["time"].is_number() &&
            k.contains("position") && k["position"].is_array();
    for (const Json& v : paste ? k["position"] : Json::array()) paste = paste && v.is_number();
    if (paste && k.contains("mask")) {
      paste = k["mask"].is_array() && !k["mask"].empty();
      for (const Json& v : paste ? k["mask"] : Json::array()) paste = paste && v.is_boolean();
    }
  }
  verdict("paste", parse_paste_request(text), paste, size, [&](const PasteRequest& r) {
    check(!r.keyframes.empty() && r.keyframes.size() == at("keyframes").size(),
          "every keyframe is given");
    Json list = Json::array();
    for (const tbt::motion::Keyframe& k : r.keyframes) {
      check(std::isfinite(k.time), "a pasted time is finite");
      for (double p : k.position) check(std::isfinite(p), "a pasted position is finite");
      Json j = {{"time", k.time}, {"position", k.position}};
      if (!k.mask.empty()) j["mask"] = k.mask;
      list.push_back(std::move(j));
    }
    auto again = parse_paste_request(text_of({{"keyframes", list}}));
    check(again && again->keyframes.size() == r.keyframes.size(), "a paste request round-trips");
    for (std::size_t i = 0; again && i < r.keyframes.size(); ++i) {
      check(again->keyframes[i].time == r.keyframes[i].time &&
                again->keyframes[i].position == r.keyframes[i].position &&
                again->keyframes[i].mask == r.keyframes[i].mask,
            "a pasted keyframe round-trips");
    }
  });

  verdict("move keyframe", parse_move_keyframe_request(text),
          has("index") && is_index(at("index")) && has("time") && at("time").is_number(), size,
          [&](const MoveKeyframeRequest& r) {
            check(std::isfinite(r.time), "a move time is finite");
            auto again = parse_move_keyframe_request(text_of({{"index", r.index}, {"time", r.time}}));
            check(again && again->index == r.index && again->time == r.time,
                  "a move request round-trips");
          });

  verdict("keyframe index", parse_keyframe_index_request(text),
          has("index") && is_index(at("index")), size, [&](const KeyframeIndexRequest& r) {
            auto again = parse_keyframe_index_request(text_of({{"index", r.index}}));
            check(again && again->index == r.index, "an index request round-trips");
          });

  // A selection: a non-empty array "indices" (at most kMaxSelection) of non-negative integers;
  // the shift's also a number "shift".
  bool selection = has("indices") && at("indices").is_array() && !at("indices").empty() &&
                   at("indices").size() <= kMaxSelection;
  for (const Json& v : selection ? at("indices") : Json::array())
    selection = selection && is_index(v);
  for (const bool with_shift : {false, true}) {
    verdict(with_shift ? "shift selection" : "delete selection",
            parse_selection_request(text, with_shift),
            selection && (!with_shift || (has("shift") && at("shift").is_number())), size,
            [&](const SelectionRequest& r) {
              check(r.indices.size() == at("indices").size(), "every index is given");
              check(std::isfinite(r.shift), "a shift is finite");
              check(with_shift || r.shift == 0.0, "a deletion has no shift");
              Json j = {{"indices", r.indices}};
              if (with_shift) j["shift"] = r.shift;
              auto again = parse_selection_request(text_of(j), with_shift);
              check(again && again->indices == r.indices && again->shift == r.shift,
                    "a selection request round-trips");
            });
  }

  verdict("interpolation", parse_interpolation_request(text),
          has("interpolation") && is_interpolation(at("interpolation")), size,
          [&](const InterpolationRequest& r) {
            auto again = parse_interpolation_request(text_of(
                {{"interpolation", std::string(tbt::motion::to_string(r.interpolation))}}));
            check(again && again->interpolation == r.interpolation,
                  "an interpolation request round-trips");
          });

  bool joints = object && !body.empty();
  for (const auto& [k, v] : body.items()) joints = joints && v.is_number();
  verdict("joints", parse_joints_request(text), !empty && joints, size,
          [&](const JointsRequest& r) {
            check(!r.values.empty() && r.values.size() == body.size(), "every joint is given");
            Json j = Json::object();
            for (std::size_t i = 0; i < r.values.size(); ++i) {
              const auto& [name, value] = r.values[i];
              check(tbt::is_valid_utf8(name), "a joint name is valid UTF-8");
              check(std::isfinite(value), "a joint value is finite");
              check(i == 0 || r.values[i - 1].first < name, "joints are in name order, once");
              j[name] = value;
            }
            auto again = parse_joints_request(text_of(j));
            check(again && again->values == r.values, "a joints request round-trips");
          });

  const bool episode = !has("episode") || at("episode").is_null() ||
                       (at("episode").is_number_unsigned() && at("episode").get<std::uint64_t>() >= 1) ||
                       (at("episode").is_number_integer() && at("episode").get<std::int64_t>() >= 1);
  verdict("pedal", parse_pedal_request(text),
          has("pressed") && at("pressed").is_boolean() && episode, size,
          [&](const PedalRequest& r) {
            check(!r.episode || *r.episode >= 1, "an episode id is >= 1");
            Json j = {{"pressed", r.pressed}};
            j["episode"] = r.episode ? Json(*r.episode) : Json(nullptr);
            auto again = parse_pedal_request(text_of(j));
            check(again && again->pressed == r.pressed && again->episode == r.episode,
                  "a pedal request round-trips");
          });

  bool names = has("joints") && at("joints").is_array();
  for (const Json& v : names ? at("joints") : Json::array()) names = names && v.is_string();
  verdict("compliant", parse_compliant_request(text), names, size,
          [&](const CompliantRequest& r) {
            for (const std::string& n : r.joints) check(tbt::is_valid_utf8(n), "valid UTF-8");
            auto again = parse_compliant_request(text_of({{"joints", r.joints}}));
            check(again && again->joints == r.joints, "a compliant request round-trips");
          });

  verdict("hold", parse_hold_request(text), has("held") && at("held").is_boolean(), size,
          [&](const HoldRequest& r) {
            auto again = parse_hold_request(text_of({{"held", r.held}}));
            check(again && again->held == r.held, "a hold request round-trips");
          });

  bool sensor = false;
  if (has("sensor") && at("sensor").is_number_integer()) {
    const Json& s = at("sensor");
    sensor = s.is_number_unsigned()
                 ? s.get<std::uint64_t>() <= std::numeric_limits<int>::max()
                 : s.get<std::int64_t>() >= 0 &&
                       s.get<std::int64_t>() <= std::numeric_limits<int>::max();
  }
  verdict("touch", parse_touch_request(text),
          sensor && has("force") && at("force").is_number() &&
              absent_or(body, "duration", &Json::is_number),
          size, [&](const TouchRequest& r) {
            check(r.sensor >= 0, "a sensor id is >= 0");
            check(std::isfinite(r.force) && std::isfinite(r.duration), "force, duration finite");
            auto again = parse_touch_request(
                text_of({{"sensor", r.sensor}, {"force", r.force}, {"duration", r.duration}}));
            check(again && again->sensor == r.sensor && again->force == r.force &&
                      again->duration == r.duration,
                  "a touch request round-trips");
          });

  // The whole motion: its own fuzzer checks the format; here, that a body it takes writes back.
  auto m = parse_motion_request(text);
  if (m) {
    auto again = parse_motion_request(m->to_json_text());
    check(again && again->keyframes() == m->keyframes() &&
              again->joint_names() == m->joint_names(),
          "a motion body round-trips");
  } else {
    check(tbt::is_valid_utf8(m.error().message) && !m.error().message.empty(),
          "a motion refusal is a valid message");
  }
  return 0;
}
