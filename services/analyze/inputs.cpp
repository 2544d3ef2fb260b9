#include "inputs.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>

#include "message_check.hpp"
#include "tbt/analysis/from_record.hpp"
#include "tbt/core/text.hpp"
#include "tbt/examples/database.hpp"
#include "tbt/mcap/mcap.hpp"
#include "tbt_msgs.h"
#include "tbt_msgsPubSubTypes.h"

namespace tbt::analyze {
namespace {

namespace msg = tbt_msgs::msg::dds_;

Result<void> check_regular_file(const std::filesystem::path& file) {
  std::error_code ec;
  const auto status = std::filesystem::status(file, ec);
  if (ec || !std::filesystem::exists(status)) return make_error(file.string() + ": no such file");
  if (!std::filesystem::is_regular_file(status)) {
    return make_error(file.string() + ": not a regular file");
  }
  if (std::filesystem::file_size(file, ec) == 0 || ec) {
    return make_error(file.string() + ": the file is empty");
  }
  return {};
}

// The sample of a recorded message, checked as tbt-recorder play checks it (message_check.hpp:
// it decodes, Fast CDR's exceptions caught, and its values are finite, its text UTF-8); the
// error says where in the file the message is and what is wrong.
template <class PubSub, class Sample>
Result<void> decode(const mcap::MessageView& m, Sample& sample) {
  auto r = recorder::check_message<PubSub>(m.data, sample);
  if (!r) {
    return make_error("the message on " + m.channel->topic + " " + mcap::where(m) + ": " +
                      to_valid_utf8(r.error().message));
  }
  return {};
}

// What IDL 7 appended to Interpretation_, at most: alignment to 4, two empty sequences' lengths.
constexpr std::size_t kIdl7Appended = 3 + 4 + 4;

// The header stamp, or the log time when the publisher left it zero.
double stamp_seconds(const std_msgs::msg::dds_::Header_& header, std::uint64_t log_time_ns) {
  const auto& t = header.stamp();
  if (t.sec() == 0 && t.nanosec() == 0) return static_cast<double>(log_time_ns) * 1e-9;
  return static_cast<double>(t.sec()) + static_cast<double>(t.nanosec()) * 1e-9;
}

// Keyframe postures in motor order. A joint the motion does not name, or a keyframe masks out,
// keeps the value of the keyframe before (the posture the robot holds there), 0 at the start.
MotionSnapshot to_snapshot(const msg::Motion_& motion, double time,
                           const robot::Description& robot) {
  MotionSnapshot s;
  s.time = time;
  s.name = motion.name();
  std::vector<int> motor_of;
  for (const std::string& name : motion.joint_names()) {
    const auto k = robot.motor_index(name);
    motor_of.push_back(k ? *k : -1);
  }
  std::vector<double> posture(robot.motor_count(), 0.0);
  for (const msg::Keyframe_& kf : motion.keyframes()) {
    for (std::size_t j = 0; j < motor_of.size() && j < kf.position().size(); ++j) {
      const bool set = kf.mask().empty() || (j < kf.mask().size() && kf.mask()[j]);
      if (motor_of[j] >= 0 && set && std::isfinite(kf.position()[j])) {
        posture[static_cast<std::size_t>(motor_of[j])] = kf.position()[j];
      }
    }
    s.frames.push_back(posture);
  }
  return s;
}

}  // namespace

Result<Dataset> load_database(const std::filesystem::path& file, const robot::Description& robot) {
  if (auto r = check_regular_file(file); !r) return std::unexpected(r.error());
  // The context is the joint angles then 2 orientation values, or 5 with the CoG velocity
  // (common/interp/README.md, "Context"): try both before reporting the first refusal.
  Result<std::unique_ptr<examples::Database>> db = make_error(file.string() + ": not opened");
  for (std::size_t extra : {std::size_t{2}, std::size_t{5}}) {
    examples::RobotInfo info{robot.name(), robot.fingerprint(), robot.motor_count(),
                             robot.sensor_count(), robot.motor_count() + extra};
    auto attempt = examples::Database::open(file, info);
    if (attempt) {
      db = std::move(attempt);
      break;
    }
    if (extra == 2) db = std::move(attempt);
  }
  if (!db) return std::unexpected(db.error());
  auto records = (*db)->all();
  if (!records) return std::unexpected(records.error());
  Dataset out;
  out.source = file.string();
  // What the interpreter uses: deleted examples are not in the database any more, disabled ones
  // are left out here as they are from its kernel.
  std::vector<examples::Record> active;
  std::size_t disabled = 0;
  for (auto& r : *records) {
    if (r.state == examples::ExampleState::kActive) {
      active.push_back(std::move(r));
    } else {
      ++disabled;
    }
  }
  if (disabled > 0) {
    out.warnings.push_back(std::to_string(disabled) +
                           " disabled examples left out (the interpreter does not use them)");
  }
  out.examples = analysis::to_examples(active);
  analysis::sort_by_time(out.examples);
  return out;
}

Result<Dataset> load_recording(const std::filesystem::path& file, const robot::Description& robot) {
  if (auto r = check_regular_file(file); !r) return std::unexpected(r.error());
  Dataset out;
  out.source = file.string();
  struct Final {
    double time;
    std::uint64_t episode;
  };
  std::vector<Final> finals;
  std::map<std::uint64_t, std::string> episode_user;         // from the examples taught
  std::vector<std::pair<double, std::string>> editor_users;  // (time, user) of editor states
  std::set<std::uint64_t> seen_ids;
  std::vector<std::uint64_t> example_ids;          // parallel to out.examples
  std::map<std::uint64_t, std::uint8_t> state_of;  // the latest state published per id
  std::string decode_error;
  // A damaged chunk costs its own messages only: the rest is found through the chunk index.
  mcap::ScanOptions scan_options;
  scan_options.recover = true;
  auto report = mcap::scan(file, scan_options, [&](const mcap::MessageView& m) {
    if (!decode_error.empty() || m.channel == nullptr) return;
    const std::string& topic = m.channel->topic;
    if (topic == "rt/tbt/examples") {
      msg::TeachingExample_ s;
      if (auto r = decode<msg::TeachingExample_PubSubType>(m, s); !r) {
        decode_error = r.error().message;
        return;
      }
      // An example is republished after an edit with its new state (a deleted one as a tombstone,
      // without data): the latest state of an id decides, the first sample gives the data.
      state_of[s.id()] = s.state();
      if (s.episode_id() != 0 && !s.user().empty()) episode_user[s.episode_id()] = s.user();
      if (s.state() == tbt_msgs::msg::EXAMPLE_DELETED) return;
      if (!seen_ids.insert(s.id()).second) return;  // republished: the same example
      example_ids.push_back(s.id());
      analysis::Example e;
      e.touch.assign(s.touch().begin(), s.touch().end());
      e.change = s.shown_change();
      const std::size_t motors = e.change.size();
      if (s.context_values().size() >= motors) {
        e.posture.assign(s.context_values().begin(),
                         s.context_values().begin() + static_cast<long>(motors));
      }
      e.user = s.user();
      e.time = stamp_seconds(s.header(), m.log_time);
      e.motion = s.motion();
      e.keyframe = s.keyframe();
      out.examples.push_back(std::move(e));
    } else if (topic == "rt/tbt/interpretation") {
      msg::Interpretation_ s;
      if (auto r = decode<msg::Interpretation_PubSubType>(m, s); !r) {
        // Recorded before IDL 7, which appended example_roles and guessed_sensors: the same
        // bytes with both sequences empty after them are the sample as IDL 7 reads it (only the
        // episode and whether it is final are read here). Anything else stays refused.
        std::vector<std::uint8_t> padded(m.data.begin(), m.data.end());
        padded.resize(padded.size() + kIdl7Appended, 0);
        mcap::MessageView older = m;
        older.data = padded;
        if (!decode<msg::Interpretation_PubSubType>(older, s)) {
          decode_error = r.error().message;
          return;
        }
      }
      if (s.is_final()) finals.push_back({stamp_seconds(s.header(), m.log_time), s.episode_id()});
    } else if (topic == "rt/tbt/editor_state") {
      msg::EditorState_ s;
      if (auto r = decode<msg::EditorState_PubSubType>(m, s); !r) {
        decode_error = r.error().message;
        return;
      }
      editor_users.emplace_back(stamp_seconds(s.header(), m.log_time), s.user());
    } else if (topic == "rt/tbt/motion") {
      msg::Motion_ s;
      if (auto r = decode<msg::Motion_PubSubType>(m, s); !r) {
        decode_error = r.error().message;
        return;
      }
      out.motions.push_back(to_snapshot(s, stamp_seconds(s.header(), m.log_time), robot));
    }
  });
  if (!report) return std::unexpected(report.error());  // names the file already
  if (!decode_error.empty()) return make_error(file.string() + ": " + decode_error);
  // Disabled and deleted examples are left out, as the interpreter leaves them out.
  std::vector<analysis::Example> kept;
  std::size_t left_out = 0;
  for (std::size_t i = 0; i < out.examples.size(); ++i) {
    if (state_of[example_ids[i]] == tbt_msgs::msg::EXAMPLE_ACTIVE) {
      kept.push_back(std::move(out.examples[i]));
    } else {
      ++left_out;
    }
  }
  out.examples = std::move(kept);
  if (left_out > 0) {
    out.warnings.push_back(std::to_string(left_out) +
                           " disabled or deleted examples left out (the interpreter does not use "
                           "them)");
  }
  if (!report->damaged.empty()) {
    out.warnings.push_back("the recording is damaged (" + report->cut_short +
                           "): the messages of the damaged records are not analysed");
  } else if (!report->cut_short.empty()) {
    out.warnings.push_back("the recording was cut short (" + report->cut_short +
                           "): only its readable part was analysed");
  }
  if (report->messages > 0) out.recording_start = static_cast<double>(report->start_time) * 1e-9;
  analysis::sort_by_time(out.examples);
  std::stable_sort(
      out.motions.begin(), out.motions.end(),
      [](const MotionSnapshot& a, const MotionSnapshot& b) { return a.time < b.time; });
  // Who was at the editor at time t: the latest editor state at or before it ("" before any).
  std::stable_sort(editor_users.begin(), editor_users.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  const auto editor_user = [&](double t) {
    std::string user;
    for (const auto& [time, u] : editor_users) {
      if (time > t) break;
      user = u;
    }
    return user;
  };
  for (MotionSnapshot& s : out.motions) s.user = editor_user(s.time);
  std::vector<Touch> touches;
  for (const Final& f : finals) {
    const auto taught = episode_user.find(f.episode);
    touches.push_back(
        {f.time, taught != episode_user.end() ? taught->second : editor_user(f.time)});
  }
  std::stable_sort(touches.begin(), touches.end(),
                   [](const Touch& a, const Touch& b) { return a.time < b.time; });
  out.touches = std::move(touches);
  return out;
}

}  // namespace tbt::analyze
