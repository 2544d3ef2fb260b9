#pragma once
// What tbt-analyze reads: the taught examples (and, from a recording, the touch and keyframe
// history) of an examples database or an MCAP recording, as tbt::analysis inputs.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tbt/analysis/example.hpp"
#include "tbt/core/error.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::analyze {

// One rt/tbt/motion sample: its keyframe postures in motor order (length m each).
struct MotionSnapshot {
  double time = 0.0;  // s (header stamp, else log time)
  std::string name;   // Motion_.name
  std::string user;   // whose motion: the editor's user then (rt/tbt/editor_state), "" unknown
  std::vector<std::vector<double>> frames;
};

// One touch episode: its final rt/tbt/interpretation.
struct Touch {
  double time = 0.0;  // s (header stamp, else log time)
  // Who touched: the user of the example taught for this episode, else the editor's user at the
  // time (rt/tbt/editor_state); "" when the recording does not say.
  std::string user;
};

struct Dataset {
  std::string source;                       // the file, for messages and the index
  std::vector<analysis::Example> examples;  // in teaching order
  // The touches, in time order; empty optional: not known (a database).
  std::optional<std::vector<Touch>> touches;
  // A recording's first message (log time, s): examples stamped before it were taught before the
  // recording (the interpreter republishes its history at start).
  std::optional<double> recording_start;
  std::vector<MotionSnapshot> motions;  // in time order; empty: keyframes from the examples
  std::vector<std::string> warnings;    // e.g. a recording cut short
};

// Errors name the file: missing, empty, not a TbT examples database, another robot. Disabled
// examples are left out (a warning says how many); deleted ones are not in the database.
Result<Dataset> load_database(const std::filesystem::path& file, const robot::Description& robot);

// Errors name the file: missing, not MCAP, a sample that does not decode. Examples come from
// rt/tbt/examples (deduplicated by id; the latest state of an id decides: disabled and deleted
// ones are left out, with a warning), touches from rt/tbt/interpretation with is_final, keyframes
// from rt/tbt/motion (joints mapped to motors by name), users of touches and motions from
// rt/tbt/editor_state. A damaged chunk is skipped through the chunk index (with a warning saying
// how many chunks were read), as mcap::ScanOptions::recover does.
Result<Dataset> load_recording(const std::filesystem::path& file, const robot::Description& robot);

}  // namespace tbt::analyze
