#pragma once
// How a request body of the editor's API becomes a typed request: pure (no HTTP, no editor, no
// bus), so that it is fuzzed alone (fuzz/api_parse_fuzz.cpp). Each parse_* takes the body as sent;
// a refusal is the Error whose message the API answers with 400 ("field 'time': must be a number,
// not null", "a body is required: {\"index\"}"). What a value means (a joint the robot has, a time
// within the motion) is the editor's to check, not the body's.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/motion/motion.hpp"

namespace tbt::editor {

// POST /api/save, /api/load: {"name"}.
struct NameRequest {
  std::string name;
};
// POST /api/export: {"name", "rate"?, "interpolation"?}.
struct ExportRequest {
  std::string name;
  double rate = 100.0;  // Hz
  motion::Interpolation interpolation = motion::Interpolation::kLinear;
};
// POST /api/play: {"speed"?, "loop"?}, or no body.
struct PlayRequest {
  std::optional<double> speed;
  std::optional<bool> loop;
};
// POST /api/seek: {"time"}.
struct SeekRequest {
  double time = 0.0;
};
// POST /api/keyframes: {"time"?, "position"?}, or no body (the playhead, the posture now).
struct InsertKeyframeRequest {
  std::optional<double> time;
  std::optional<std::vector<double>> position;
};
// POST /api/keyframes/paste: {"keyframes": [{"time", "position", "mask"?}, ...]}, at least one;
// each keyframe as in the motion file (common/motion/README.md). Their lengths, times and values
// are the editor's to check.
struct PasteRequest {
  std::vector<motion::Keyframe> keyframes;
};
// POST /api/keyframes/move: {"index", "time"}.
struct MoveKeyframeRequest {
  std::size_t index = 0;
  double time = 0.0;
};
// POST /api/keyframes/delete, /api/keyframes/mirror: {"index"}.
struct KeyframeIndexRequest {
  std::size_t index = 0;
};
// POST /api/keyframes/delete_selection: {"indices": [...]}; POST /api/keyframes/shift:
// {"indices": [...], "shift": s} (the keyframes' indices now, each once; at most
// kMaxSelection).
inline constexpr std::size_t kMaxSelection = 10000;
struct SelectionRequest {
  std::vector<std::size_t> indices;
  double shift = 0.0;
};
// POST /api/interpolation: {"interpolation": "linear" | "smooth"}.
struct InterpolationRequest {
  motion::Interpolation interpolation = motion::Interpolation::kLinear;
};
// POST /api/joints: {"joint name": rad, ...}, at least one, in name order.
struct JointsRequest {
  std::vector<std::pair<std::string, double>> values;
};
// POST /api/pedal: {"pressed", "episode"?: the shown episode's id (>= 1) or null}.
struct PedalRequest {
  bool pressed = false;
  std::optional<std::uint64_t> episode;
};
// POST /api/compliant: {"joints": [names]}.
struct CompliantRequest {
  std::vector<std::string> joints;
};
// POST /api/touch: {"sensor" (>= 0, never truncated: 4294967376 is not sensor 80), "force",
// "duration"? (0.3 s)}.
// POST /api/hold: {"held": true | false}.
struct HoldRequest {
  bool held = false;
};
struct TouchRequest {
  int sensor = 0;
  double force = 0.0;
  double duration = 0.3;
};

Result<NameRequest> parse_name_request(std::string_view body);
Result<ExportRequest> parse_export_request(std::string_view body);
Result<PlayRequest> parse_play_request(std::string_view body);
Result<SeekRequest> parse_seek_request(std::string_view body);
Result<InsertKeyframeRequest> parse_insert_keyframe_request(std::string_view body);
Result<PasteRequest> parse_paste_request(std::string_view body);
Result<MoveKeyframeRequest> parse_move_keyframe_request(std::string_view body);
Result<KeyframeIndexRequest> parse_keyframe_index_request(std::string_view body);
// `with_shift`: the shift request (else the deletion's, which has no "shift").
Result<SelectionRequest> parse_selection_request(std::string_view body, bool with_shift);
Result<InterpolationRequest> parse_interpolation_request(std::string_view body);
Result<JointsRequest> parse_joints_request(std::string_view body);
Result<PedalRequest> parse_pedal_request(std::string_view body);
Result<CompliantRequest> parse_compliant_request(std::string_view body);
Result<TouchRequest> parse_touch_request(std::string_view body);
Result<HoldRequest> parse_hold_request(std::string_view body);
// PUT /api/motion: a whole motion file (common/motion/README.md), named "request body" in errors.
Result<motion::Motion> parse_motion_request(std::string_view body);

}  // namespace tbt::editor
