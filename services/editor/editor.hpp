#pragma once
// tbt-editor's core: the adapter between a tbt::session::Session (the motion, the playhead, the
// mode, the teaching loop) and the bus, the files and the HTTP API (README.md here): it feeds the
// session what DDS brings, sends what the session asks for, tracks the other processes' health
// and keeps the examples list. Thread-safe: DDS callbacks, HTTP handlers and the playback loop
// share one mutex.
#include <chrono>
#include <condition_variable>
#include <expected>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "event_hub.hpp"
#include "tbt/core/error.hpp"
#include "tbt/core/text.hpp"
#include "tbt/dds/diagnostics.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/dds/source_selector.hpp"
#include "tbt/dds/topics.hpp"
#include "tbt/motion/motion.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/session/session.hpp"

namespace tbt::editor {

using json = nlohmann::json;

// JSON as text for the page and the API. Strings from the bus and from requests are made valid
// UTF-8 where they come in; the replacement here is the last line of defence (a dump never throws).
inline std::string to_text(const json& j) {
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

struct EditorOptions {
  double rate_hz = 50.0;    // joint_command rate while playing
  double soft_speed = 1.0;  // rad/s: soft start, seek, send-once
  // rad: soft start is over when every joint is this close (what is left then moves at full speed).
  double soft_tolerance = 0.01;
  std::filesystem::path motions_dir;  // save/load by name; autosave lives here
  bool autosave = true;
  std::string user;                // sent with teach requests ("" = the interpreter's own)
  double teach_ack_timeout = 5.0;  // s before an unacknowledged teach is reported failed
};

class Editor {
 public:
  Editor(const robot::Description& robot, dds::Participant& participant, EditorOptions options);
  Editor(const Editor&) = delete;
  Editor& operator=(const Editor&) = delete;

  Result<void> start();
  // The playback loop: a steady rate, paced on the clock, until shutdown.
  void run();

  EventHub& events() { return events_; }
  const robot::Description& robot() const { return robot_; }
  const EditorOptions& options() const { return options_; }

  json state();
  json robot_json() const;
  json counters();
  std::string motion_json();

  // Motion and files.
  Result<void> set_motion(motion::Motion motion);
  Result<std::string> save(const std::string& name);
  Result<void> load(const std::string& name);
  // Session::new_motion; nothing to save yet, so it counts as saved.
  Result<void> new_motion();
  Result<std::string> export_csv(const std::string& name, double rate_hz,
                                 motion::Interpolation interpolation);
  json list_motions();
  // The autosave file, if one was left by an earlier run: loaded at start-up when no --motion.
  std::filesystem::path autosave_path() const {
    return options_.motions_dir / "autosave.motion.json";
  }

  // Writes the autosave file if the motion changed since the last one (temporary file, fsync,
  // rename, directory fsync), one writer at a time. The API calls it after every request and
  // answers an error when it fails, so an edit answered 200 is on disk. `wait` false (the control
  // loop): skipped while another thread writes, and a failure is retried at most once a second.
  Result<void> autosave_if_due(bool wait = true);
  // The user's counters (touches, taught, failed) persist across restarts in
  // motions_dir/counters.USER.json; loaded once the user is known, written when they change.
  std::filesystem::path counters_path(const std::string& user) const {
    return options_.motions_dir / ("counters." + user + ".json");
  }

  // Playback.
  Result<void> play(std::optional<double> speed, std::optional<bool> loop);
  void pause();
  Result<void> seek(double t);
  Result<void> send_once();

  // Edits (each one undoable).
  Result<std::size_t> insert_keyframe(std::optional<double> t,
                                      std::optional<std::vector<double>> position);
  Result<std::size_t> move_keyframe(std::size_t index, double t);
  Result<void> delete_keyframe(std::size_t index);
  Result<void> delete_keyframes(const std::vector<std::size_t>& indices);
  Result<std::vector<std::size_t>> move_keyframes(const std::vector<std::size_t>& indices,
                                                  double shift);
  Result<void> mirror_keyframe(std::size_t index);
  // A paste: the keyframes written as one edit, whole or nothing (Session::write_keyframes).
  Result<std::vector<std::size_t>> write_keyframes(std::vector<motion::Keyframe> keyframes);
  Result<void> set_interpolation(motion::Interpolation interpolation);
  Result<void> set_joints(const std::vector<std::pair<std::string, double>>& values);
  Result<void> undo(bool redo);

  // Teaching.
  // The editor's own pedal: published on rt/tbt/pedal too. `episode` is the episode the page
  // shows: pressed with one, the pedal teaches exactly that episode or is refused (409) when it
  // is not the one it would teach (unknown, stale, or still live). Without one, as the bus pedal.
  Result<void> pedal(bool pressed, std::optional<std::uint64_t> episode = std::nullopt);
  Result<void> set_compliant(const std::vector<std::string>& joints);
  Result<void> touch(int sensor, double force, double duration);  // the simulator's finger

  // The simulated robot back on its feet: pauses, resets the simulator (tbt-sim's reset: upright
  // at its standing height, every joint at 0) and then moves it at the soft speed to the posture
  // at the playhead. 409 while teaching or without a simulator, 504 when it does not acknowledge.
  Result<void> stand_up();
  // A steady hand on the simulated robot's trunk (tbt-sim's SIM_HOLD: the trunk pulled back to
  // where it is, so a press does not throw it over), or let go (SIM_RELEASE). 409 without a
  // simulator, 504 when it does not acknowledge; health's "held" says what tbt-sim reports.
  Result<void> hold(bool held);

  // The user's taught examples (from rt/tbt/examples), newest first, deleted ones left out.
  json examples();
  enum class ExampleAction { kEnable, kDisable, kDelete };
  // Sends the edit to the interpreter and waits (bounded) for its acknowledgement: the example
  // republished with its new state. 404 no such example (or deleted), 504 no acknowledgement.
  // Returns the example as GET /api/examples lists it.
  Result<json> edit_example(std::uint64_t id, ExampleAction action);

 private:
  using Clock = std::chrono::steady_clock;

  double now_locked() const;  // the session's clock: seconds since the editor started
  // Publishes what the session has to say: the motion, teach requests, the state, counters.
  void flush_locked();
  // After the session's motion was replaced (`replaced`: how that went): flushed; on success the
  // motion is now `file`'s (empty: no file's), and counted as saved if `saved`.
  Result<void> motion_replaced_locked(Result<void> replaced, std::string file, bool saved);
  void send_command_locked(const session::Command& command);
  void on_interpretation(const tbt_msgs::msg::dds_::Interpretation_& i);
  void on_pedal(bool pressed, const std::string& source);
  json touch_json(std::span<const float> touch) const;
  json example_json(const tbt_msgs::msg::dds_::TeachingExample_& e) const;
  std::string user_locked() const;  // the user profile in use ("" when not known yet)
  void on_example(const tbt_msgs::msg::dds_::TeachingExample_& e);
  bool from_robot(dds::SourceSelector& selector, const eprosima::fastdds::dds::SampleInfo& info,
                  const char* topic);
  // The same rule for the interpreter's CoG estimate: one writer at a time, the others counted
  // (ignored_cog_samples) and named on diagnostics (second_cog_source).
  bool from_cog_source(const eprosima::fastdds::dds::SampleInfo& info);
  // Both: whether `info`'s writer is the one `selector` listens to; else counted in `ignored`
  // and named on diagnostics under `key` (at most once a second, `last_report`).
  bool from_source(dds::SourceSelector& selector, const eprosima::fastdds::dds::SampleInfo& info,
                   const char* topic, std::uint64_t& ignored, const char* key,
                   Clock::time_point& last_report);
  // A sample of rt/tbt/cog_state: checked whole (robot_io::check_cog_state, and its frame must
  // be the estimate's, "odom"), kept as the latest; a refused one is counted and never shown.
  void on_cog_state(const tbt_msgs::msg::dds_::CogState_& m);
  // The latest estimate for the page and the API (null when none came in the last second);
  // `worst` adds the most severe state since the last `cog` event.
  json cog_json_locked(Clock::time_point now, bool worst) const;
  void on_joint_states(const sensor_msgs::msg::dds_::JointState_& s);
  void on_tactile(const tbt_msgs::msg::dds_::TactileFrame_& t);
  void on_imu(const sensor_msgs::msg::dds_::Imu_& m);
  // The robot's base pose for the page: the orientation from the IMU, the position such that the
  // lowest collision-box corner (forward kinematics of the measured joints) is on the floor, x
  // and y at 0. Null while the IMU or the joints are not known.
  json base_pose_locked(Clock::time_point now) const;
  void on_diagnostics(const tbt_msgs::msg::dds_::Diagnostics_& d, const dds::ParticipantKey& from);
  json state_locked();  // all but the CoG (state() adds it; the page has the `cog` event)
  json health_locked(Clock::time_point now) const;
  void publish_state_locked();
  void publish_motion_locked();
  Result<std::filesystem::path> motion_path(const std::string& name, const char* extension) const;

  const robot::Description& robot_;
  dds::Participant& participant_;
  EditorOptions options_;
  EventHub events_;

  std::mutex mutex_;
  session::Session session_;  // the motion, the playhead, the mode, the teaching loop
  std::uint32_t saved_revision_ = 0;
  // The motion file (its name) the motion was loaded from or last saved to; empty for one made
  // here (New, PUT, recovered from the autosave): saving it under a saved name replaces another.
  std::string file_;
  std::uint32_t autosaved_revision_ = 0;
  std::mutex autosave_mutex_;  // one writer of the autosave file; taken before mutex_, never after
  std::optional<Clock::time_point> autosave_failed_;  // the last failure, while failing
  std::string counters_user_;    // whose counters are loaded ("" not yet: the user is not known)
  bool counters_dirty_ = false;  // changed since written
  void load_counters_locked();
  void save_counters_if_due();
  Clock::time_point started_ = Clock::now();

  // The examples as last published (latest sample per id; tombstones are EXAMPLE_DELETED).
  std::map<std::uint64_t, tbt_msgs::msg::dds_::TeachingExample_> examples_;
  struct PendingEdit {
    std::uint64_t id;
    std::uint8_t state;  // EXAMPLE_* the acknowledgement carries
    bool acked = false;
  };
  std::vector<std::shared_ptr<PendingEdit>> edits_;
  std::condition_variable edit_acked_;

  // What the robot reports (its joint positions are the session's).
  std::vector<int> state_to_motor_;  // joint_states index -> robot motor (-1: not the robot's)
  std::vector<std::string> state_names_;
  Clock::time_point last_joint_states_{};
  std::vector<float> tactile_peak_;  // per sensor, the maximum since the last event
  std::optional<Clock::time_point> interpreter_seen_, simulator_seen_;
  std::optional<dds::ParticipantKey> simulator_key_;  // the simulator that last spoke
  bool robot_fallen_ = false;  // tbt-sim's diagnostics say fallen (trunk tilted past 45 deg)
  bool robot_held_ = false;    // tbt-sim's diagnostics say held (a steady hand on the trunk)
  std::string robot_error_;    // the robot's diagnostics at the error level (its message)
  // tbt-sim's real-time factor while it runs free (not paused or stepped); NaN: unknown.
  double simulator_rtf_ = std::numeric_limits<double>::quiet_NaN();
  std::string control_priority_;     // the control loop's scheduling, as run() could set it
  std::uint64_t skipped_ticks_ = 0;  // control-loop ticks skipped, late by a period or more
  // One writer per robot topic (dds/source_selector.hpp); the others' samples counted.
  dds::SourceSelector joint_source_{std::chrono::seconds(1)};
  dds::SourceSelector imu_source_{std::chrono::seconds(1)};
  dds::SourceSelector tactile_source_{std::chrono::seconds(1)};
  std::uint64_t ignored_robot_samples_ = 0;
  std::uint64_t refused_pedals_ = 0;  // pedal samples from the bus whose source is not a name
  // The interpreter's CoG estimate (rt/tbt/cog_state): the latest accepted sample, when it came,
  // whether the page has had it, the most severe state since the last event (COG_*), and what
  // was refused or ignored.
  dds::SourceSelector cog_source_{std::chrono::seconds(1)};
  std::optional<tbt_msgs::msg::dds_::CogState_> cog_;
  Clock::time_point cog_received_{};
  bool cog_sent_ = true;
  std::uint8_t cog_worst_ = 0;
  std::uint64_t refused_cog_states_ = 0;
  std::uint64_t ignored_cog_samples_ = 0;
  Clock::time_point last_cog_report_{}, last_cog_ignored_report_{};
  Clock::time_point last_ignored_report_{};
  std::optional<Eigen::Quaterniond> imu_orientation_;  // world <- IMU frame
  Clock::time_point last_imu_{};
  std::string interpreter_user_, interpreter_config_, interpreter_skin_, interpreter_host_;
  std::uint32_t interpreter_pid_ = 0;
  std::string robot_source_;  // the process of the role "robot" (tbt-sim, tbt-bridge)

  template <class Spec>
  using WriterOf = std::unique_ptr<dds::Writer<std::remove_cvref_t<Spec>>>;
  template <class Spec>
  using ReaderOf = std::unique_ptr<dds::Reader<std::remove_cvref_t<Spec>>>;
  // Declared before the readers, so destroyed after them: their callbacks set values on it until
  // the last one is gone.
  std::unique_ptr<dds::DiagnosticsPublisher> diagnostics_;
  WriterOf<decltype(topics::kJointCommand)> command_writer_;
  WriterOf<decltype(topics::kEditorState)> state_writer_;
  WriterOf<decltype(topics::kMotion)> motion_writer_;
  WriterOf<decltype(topics::kTeach)> teach_writer_;
  WriterOf<decltype(topics::kPedal)> pedal_writer_;
  WriterOf<decltype(topics::kSimTouch)> touch_writer_;
  WriterOf<decltype(topics::kExampleEdit)> edit_writer_;
  WriterOf<decltype(topics::kSimControl)> control_writer_;
  // Writes `command` to the simulator and waits (bounded) for its acknowledgement; 409 with no
  // simulator ("... : <otherwise>"), 504 when the `what` is not acknowledged.
  Result<void> control_simulator(std::uint8_t command, const char* what, const char* otherwise);
  ReaderOf<decltype(topics::kInterpretation)> interpretation_reader_;
  ReaderOf<decltype(topics::kPedal)> pedal_reader_;
  ReaderOf<decltype(topics::kExamples)> example_reader_;
  ReaderOf<decltype(topics::kJointStates)> joint_state_reader_;
  ReaderOf<decltype(topics::kTactile)> tactile_reader_;
  ReaderOf<decltype(topics::kImu)> imu_reader_;
  ReaderOf<decltype(topics::kDiagnostics)> diagnostics_reader_;
  ReaderOf<decltype(topics::kCogState)> cog_reader_;
};

}  // namespace tbt::editor
