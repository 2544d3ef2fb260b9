#include "editor.hpp"

#include "tbt/core/files.hpp"

#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <regex>
#include <thread>

#include "tbt/dds/shutdown.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/interp/refine.hpp"

namespace tbt::editor {

namespace tmsg = tbt_msgs::msg::dds_;

namespace {
// Liveness: a process that has not published diagnostics (1 Hz) for this long is lost; the robot
// is lost when joint_states stop for this long.
constexpr auto kProcessTimeout = std::chrono::milliseconds(3000);
constexpr auto kRobotTimeout = std::chrono::milliseconds(1000);
// Autosave: every edit is on disk before the API answers it (see api.cpp); edits that come from
// the bus (an applied interpretation, the pedal) are written by the loop's next tick.
constexpr auto kAutosaveDelay = std::chrono::milliseconds(0);
// Episode ids remembered to tell a stale episode (one seen) from an unknown one.
constexpr std::size_t kEpisodesRemembered = 256;
// Examples kept for the list (the oldest ids go first beyond it: memory stays bounded whatever
// is published on rt/tbt/examples).
constexpr std::size_t kExamplesKept = 100000;

json vector_json(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(x);
  return a;
}
}  // namespace

Editor::Editor(const robot::Description& robot, dds::Participant& participant,
               EditorOptions options)
    : robot_(robot),
      participant_(participant),
      options_(std::move(options)),
      motion_("untitled", {"_"}) {
  std::vector<std::string> names;
  for (std::size_t k = 0; k < robot_.motor_count(); ++k)
    names.push_back(robot_.motor_joint(k).name);
  motion_ = motion::Motion("untitled", names);
  measured_.assign(robot_.motor_count(), 0.0);
  measured_known_.assign(robot_.motor_count(), false);
  columns_changed_locked();
  tactile_peak_.assign(robot_.sensor_count(), 0.0F);
}

// The motion's columns changed: mirror pairs (from the robot's geometry, motor indices) mapped to
// the motion's joints, per-joint teaching state and the joint_states mapping start afresh.
void Editor::columns_changed_locked() {
  auto column = [this](int motor) -> std::optional<std::size_t> {
    const auto& names = motion_.joint_names();
    auto it = std::find(names.begin(), names.end(),
                        robot_.motor_joint(static_cast<std::size_t>(motor)).name);
    if (it == names.end()) return std::nullopt;
    return static_cast<std::size_t>(it - names.begin());
  };
  mirror_.clear();
  for (const auto& p : interp::mirror_pairs(robot_)) {
    auto a = column(p.a), b = column(p.b);
    if (a && b) mirror_.push_back({*a, *b, p.sign});
  }
  compliant_.assign(motion_.joint_count(), false);
  motor_of_column_.clear();
  for (const auto& name : motion_.joint_names())
    motor_of_column_.push_back(*robot_.motor_index(name));
}

const char* Editor::mode_name(Mode m) {
  switch (m) {
    case Mode::kPause:
      return "pause";
    case Mode::kSoftStart:
      return "soft_start";
    case Mode::kPlay:
      return "play";
    case Mode::kTeach:
      return "teach";
  }
  return "?";
}

Result<void> Editor::start() {
  auto cw = participant_.make_writer(topics::kJointCommand);
  auto sw = participant_.make_writer(topics::kEditorState);
  auto mw = participant_.make_writer(topics::kMotion);
  auto tw = participant_.make_writer(topics::kTeach);
  auto pw = participant_.make_writer(topics::kPedal);
  auto fw = participant_.make_writer(topics::kSimTouch);
  auto xw = participant_.make_writer(topics::kExampleEdit);
  auto sc = participant_.make_writer(topics::kSimControl);
  auto d = dds::DiagnosticsPublisher::create(participant_, "tbt-editor");
  if (!cw || !sw || !mw || !tw || !pw || !fw || !xw || !sc || !d)
    return make_error("cannot create the editor's writers");
  edit_writer_ = std::move(*xw);
  control_writer_ = std::move(*sc);
  command_writer_ = std::move(*cw);
  state_writer_ = std::move(*sw);
  motion_writer_ = std::move(*mw);
  teach_writer_ = std::move(*tw);
  pedal_writer_ = std::move(*pw);
  touch_writer_ = std::move(*fw);
  diagnostics_ = std::move(*d);

  auto ir = participant_.make_reader(topics::kInterpretation,
                                     [this](const tmsg::Interpretation_& i, const auto&) {
                                       on_interpretation_event(i);
                                       // An aborted episode (too long, the robot fell
                                       // or moved) has no meaning to apply or teach.
                                       if (i.is_final() && i.end_reason().empty()) {
                                         on_final_interpretation(i);
                                       }
                                     });
  auto pr = participant_.make_reader(topics::kPedal, [this](const tmsg::Pedal_& p, const auto&) {
    on_pedal(p.pressed(), p.source());
  });
  auto er = participant_.make_reader(
      topics::kExamples, [this](const tmsg::TeachingExample_& e, const auto&) { on_example(e); });
  auto jr = participant_.make_reader(
      topics::kJointStates,
      [this](const sensor_msgs::msg::dds_::JointState_& s, const auto&) { on_joint_states(s); });
  auto tr = participant_.make_reader(
      topics::kTactile, [this](const tmsg::TactileFrame_& t, const auto&) { on_tactile(t); });
  auto dr = participant_.make_reader(topics::kDiagnostics,
                                     [this](const tmsg::Diagnostics_& x, const auto& info) {
                                       on_diagnostics(x, dds::participant_of(info));
                                     });
  auto mr = participant_.make_reader(
      topics::kImu, [this](const sensor_msgs::msg::dds_::Imu_& m, const auto&) { on_imu(m); });
  if (!ir || !pr || !er || !jr || !tr || !dr || !mr)
    return make_error("cannot create the editor's readers");
  imu_reader_ = std::move(*mr);
  interpretation_reader_ = std::move(*ir);
  pedal_reader_ = std::move(*pr);
  example_reader_ = std::move(*er);
  joint_state_reader_ = std::move(*jr);
  tactile_reader_ = std::move(*tr);
  diagnostics_reader_ = std::move(*dr);
  std::lock_guard<std::mutex> l(mutex_);
  saved_revision_ = revision_;
  autosaved_revision_ = revision_;
  publish_motion_locked();
  return {};
}

// ---- state -------------------------------------------------------------------------------------

json Editor::health_locked(Clock::time_point now) const {
  const bool robot =
      last_joint_states_ != Clock::time_point{} && now - last_joint_states_ < kRobotTimeout;
  const bool interpreter = interpreter_seen_ && now - *interpreter_seen_ < kProcessTimeout;
  const bool simulator = simulator_seen_ && now - *simulator_seen_ < kProcessTimeout;
  // Ready: it has a skin baseline, so a touch now is interpreted (not taken for the tare).
  return {{"robot", robot},
          {"interpreter", interpreter},
          {"interpreter_ready", interpreter && interpreter_skin_ == "ready"},
          {"simulator", simulator},
          {"fallen", simulator && robot_fallen_},
          {"robot_source", robot_source_}};
}

json Editor::state_locked() {
  json compliant = json::array();
  for (std::size_t j = 0; j < compliant_.size(); ++j) {
    if (compliant_[j]) compliant.push_back(motion_.joint_names()[j]);
  }
  const double ratio =
      touches_ ? static_cast<double>(taught_) / static_cast<double>(touches_) : 0.0;
  // The episode the pedal teaches (held: is teaching), with the touch as the skin read it.
  json teach_episode_json;
  if (mode_ == Mode::kTeach) {
    teach_episode_json = {{"episode", teach_episode_}, {"touch", teach_touch_}};
  } else if (last_episode_ != 0) {
    teach_episode_json = {{"episode", last_episode_}, {"touch", last_touch_}};
  }
  return {{"playhead", playhead_},
          {"mode", mode_name(mode_)},
          {"touches", touches_},
          {"taught", taught_},
          {"teach_failed", failed_},
          {"ratio", ratio},
          {"pending_teach", pending_.size()},
          {"loop", loop_},
          {"speed", speed_},
          {"motion", motion_.name()},
          {"interpolation", std::string(motion::to_string(motion_.interpolation()))},
          {"duration", motion_.duration()},
          {"keyframes", motion_.keyframes().size()},
          {"keyframe_here",
           motion_.find_keyframe(playhead_) ? json(*motion_.find_keyframe(playhead_)) : json()},
          {"can_undo", motion_.can_undo()},
          {"can_redo", motion_.can_redo()},
          {"revision", revision_},
          {"saved", revision_ == saved_revision_},
          {"compliant", compliant},
          {"user", options_.user.empty() ? interpreter_user_ : options_.user},
          {"interpreter_config", interpreter_config_},
          {"health", health_locked(Clock::now())},
          {"teach_episode", teach_episode_json},
          {"latest_episode",
           latest_episode_ ? json{{"episode", latest_episode_}, {"final", latest_final_}} : json()},
          {"last_error", last_error_},
          {"posture", vector_json(posture_locked())}};
}

json Editor::state() {
  std::lock_guard<std::mutex> l(mutex_);
  return state_locked();
}

json Editor::robot_json() const {
  json motors = json::array();
  for (std::size_t k = 0; k < robot_.motor_count(); ++k) {
    const auto& j = robot_.motor_joint(k);
    motors.push_back({{"name", j.name},
                      {"lower", j.lower},
                      {"upper", j.upper},
                      {"max_velocity", j.max_velocity}});
  }
  json sensors = json::array();
  for (const auto& s : robot_.sensors()) {
    sensors.push_back({{"id", s.id},
                       {"name", s.name},
                       {"link", robot_.links()[s.link].name},
                       {"full_scale", s.full_scale}});
  }
  json mirror = json::array();
  for (const auto& p : interp::mirror_pairs(robot_)) {
    mirror.push_back({robot_.motor_joint(static_cast<std::size_t>(p.a)).name,
                      robot_.motor_joint(static_cast<std::size_t>(p.b)).name, p.sign});
  }
  return {{"name", robot_.name()},  {"motors", motors},          {"sensors", sensors},
          {"mirror_pairs", mirror}, {"urdf", "/api/robot/urdf"}, {"skin", "/api/robot/skin"}};
}

json Editor::counters() {
  std::lock_guard<std::mutex> l(mutex_);
  json series = json::array();
  for (const auto& s : series_)
    series.push_back({{"t", s.t}, {"touches", s.touches}, {"taught", s.taught}});
  return {{"touches", touches_},
          {"taught", taught_},
          {"teach_failed", failed_},
          {"ratio", touches_ ? static_cast<double>(taught_) / static_cast<double>(touches_) : 0.0},
          {"series", series}};
}

std::string Editor::motion_json() {
  std::lock_guard<std::mutex> l(mutex_);
  return motion_.to_json_text();
}

std::vector<double> Editor::posture_locked() const {
  auto p = motion_.posture_at(playhead_, motion_.interpolation());
  return p ? *p : std::vector<double>(motion_.joint_count(), 0.0);
}

std::optional<std::vector<double>> Editor::measured_locked() const {
  if (last_joint_states_ == Clock::time_point{}) return std::nullopt;
  std::vector<double> m;
  for (int motor : motor_of_column_) {
    if (!measured_known_[motor]) return std::nullopt;
    m.push_back(measured_[motor]);
  }
  return m;
}

// ---- motion and files
// ----------------------------------------------------------------------------

Result<void> Editor::set_motion(motion::Motion m) {
  // A motion may drive a subset of the robot's joints (in any order); all must be the robot's.
  for (const auto& name : m.joint_names()) {
    if (!robot_.motor_index(name)) {
      return make_error(
          ErrorCode::kOutOfRange,
          "joint '" + name + "' of the motion is not a joint of robot '" + robot_.name() + "'");
    }
  }
  std::lock_guard<std::mutex> l(mutex_);
  if (mode_ == Mode::kTeach)
    return make_error(ErrorCode::kFailedPrecondition,
                      "release the pedal before replacing the motion");
  motion_ = std::move(m);
  columns_changed_locked();
  playhead_ = 0.0;
  mode_ = Mode::kPause;
  applied_ = false;
  edited_locked();
  return {};
}

Result<std::filesystem::path> Editor::motion_path(const std::string& name,
                                                  const char* extension) const {
  // Names only, never paths: the API may not read or write outside the motions directory.
  static const std::regex ok("[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}");
  if (!std::regex_match(name, ok) || name.find("..") != std::string::npos) {
    return make_error(ErrorCode::kInvalidArgument,
                      "name '" + name + "': use 1-64 letters, digits, '_', '-', '.' (no path)");
  }
  return options_.motions_dir / (name + extension);
}

Result<std::string> Editor::save(const std::string& name) {
  auto path = motion_path(name, ".motion.json");
  if (!path) return std::unexpected(path.error());
  std::lock_guard<std::mutex> l(mutex_);
  if (motion_.name() != name) {
    if (auto r = motion_.set_name(name); !r)
      return make_error(ErrorCode::kOutOfRange, r.error().message);
    ++revision_;
    publish_motion_locked();
  }
  std::error_code ec;
  std::filesystem::create_directories(options_.motions_dir, ec);
  if (auto r = motion_.save(*path); !r) return make_error(ErrorCode::kDataLoss, r.error().message);
  saved_revision_ = revision_;
  return path->string();
}

Result<void> Editor::load(const std::string& name) {
  auto path = motion_path(name, ".motion.json");
  if (!path) return std::unexpected(path.error());
  if (!std::filesystem::exists(*path))
    return make_error(ErrorCode::kNotFound,
                      "no motion '" + name + "' in " + options_.motions_dir.string());
  auto m = motion::Motion::load(*path);
  if (!m) return make_error(ErrorCode::kOutOfRange, m.error().message);
  if (auto r = set_motion(std::move(*m)); !r) return r;
  std::lock_guard<std::mutex> l(mutex_);
  saved_revision_ = revision_;
  return {};
}

Result<std::string> Editor::export_csv(const std::string& name, double rate_hz,
                                       motion::Interpolation interpolation) {
  auto path = motion_path(name, ".csv");
  if (!path) return std::unexpected(path.error());
  if (!(rate_hz > 0.0 && rate_hz <= 10000.0))
    return make_error(ErrorCode::kInvalidArgument, "'rate' must be in (0, 10000] Hz");
  std::lock_guard<std::mutex> l(mutex_);
  std::error_code ec;
  std::filesystem::create_directories(options_.motions_dir, ec);
  if (auto r = motion_.export_csv(*path, rate_hz, interpolation); !r)
    return make_error(ErrorCode::kOutOfRange, r.error().message);
  return path->string();
}

json Editor::list_motions() {
  json names = json::array();
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(options_.motions_dir, ec)) {
    const std::string f = e.path().filename().string();
    const std::string suffix = ".motion.json";
    if (f.size() > suffix.size() && f.ends_with(suffix) && f != "autosave.motion.json") {
      names.push_back(f.substr(0, f.size() - suffix.size()));
    }
  }
  std::sort(names.begin(), names.end());
  return {{"directory", options_.motions_dir.string()}, {"motions", names}};
}

void Editor::autosave_if_due() {
  std::string text;
  std::uint32_t revision = 0;
  {
    std::lock_guard<std::mutex> l(mutex_);
    if (!options_.autosave || revision_ == autosaved_revision_ ||
        Clock::now() - last_edit_ < kAutosaveDelay)
      return;
    text = motion_.to_json_text();
    revision = revision_;
  }
  // Outside the lock: a slow disk never stalls playback. Written like Motion::save, so a crash
  // leaves the previous autosave or the new one, whole.
  std::error_code ec;
  std::filesystem::create_directories(options_.motions_dir, ec);
  const auto path = autosave_path();
  const auto written = write_file_atomically(path, text);
  std::lock_guard<std::mutex> l(mutex_);
  if (written) {
    autosaved_revision_ = revision;
  } else {
    last_error_ = "autosave failed: " + written.error().message;
    autosaved_revision_ = revision;  // do not retry at the loop's rate; the next edit retries
  }
}

// ---- playback
// ------------------------------------------------------------------------------------

Result<void> Editor::play(std::optional<double> speed, std::optional<bool> loop) {
  std::lock_guard<std::mutex> l(mutex_);
  if (motion_.keyframes().empty())
    return make_error(ErrorCode::kFailedPrecondition, "the motion has no keyframes to play");
  if (mode_ == Mode::kTeach)
    return make_error(ErrorCode::kFailedPrecondition, "release the pedal before playing");
  if (speed) {
    if (!(*speed > 0.0 && *speed <= 10.0))
      return make_error(ErrorCode::kInvalidArgument, "speed must be in (0, 10]");
    speed_ = *speed;
  }
  if (loop) loop_ = *loop;
  if (playhead_ >= motion_.duration() && !loop_) playhead_ = 0.0;
  // Soft start: where the robot is far from the posture at the playhead, it first goes there at
  // the soft speed; playback begins once it has arrived (or after the time that should take).
  // Where the robot's posture is not known (yet), assume the worst: the widest joint range.
  double distance = 0.0;
  if (auto m = measured_locked()) {
    const auto target = posture_locked();
    for (std::size_t j = 0; j < target.size(); ++j)
      distance = std::max(distance, std::abs(target[j] - (*m)[j]));
  } else {
    for (int motor : motor_of_column_) {
      const auto& joint = robot_.motor_joint(static_cast<std::size_t>(motor));
      distance =
          std::max(distance,
                   std::isfinite(joint.upper - joint.lower) ? joint.upper - joint.lower : 2 * M_PI);
    }
  }
  if (distance > options_.soft_tolerance) {
    // The servos' setpoints reach the target after distance / speed; the robot is there once it
    // also measures within the tolerance (or a second later, whatever it measures: a loaded joint
    // may sag by more than the tolerance).
    mode_ = Mode::kSoftStart;
    soft_arrival_ =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(distance / options_.soft_speed));
    soft_deadline_ = soft_arrival_ + std::chrono::seconds(1);
    send_once_ = true;
    send_velocity_ = options_.soft_speed;
  } else {
    mode_ = Mode::kPlay;
  }
  return {};
}

void Editor::pause() {
  std::lock_guard<std::mutex> l(mutex_);
  if (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart) {
    mode_ = Mode::kPause;
    send_once_ = true;  // hold the paused posture
    send_velocity_ = 0.0;
  }
}

Result<void> Editor::seek(double t) {
  std::lock_guard<std::mutex> l(mutex_);
  if (!std::isfinite(t) || t < 0.0)
    return make_error(ErrorCode::kInvalidArgument, "time must be a finite number >= 0");
  if (mode_ == Mode::kTeach)
    return make_error(ErrorCode::kFailedPrecondition, "release the pedal before seeking");
  playhead_ = std::min(t, motion_.duration());
  applied_ = false;
  if (mode_ != Mode::kPlay) {
    send_once_ = true;
    send_velocity_ = options_.soft_speed;  // a jump in time must not be a jump of the robot
  }
  return {};
}

Result<void> Editor::send_once() {
  std::lock_guard<std::mutex> l(mutex_);
  if (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart)
    return make_error(ErrorCode::kFailedPrecondition, "pause before sending one posture");
  send_once_ = true;
  send_velocity_ = options_.soft_speed;
  return {};
}

// ---- edits
// ---------------------------------------------------------------------------------------

void Editor::edited_locked() {
  ++revision_;
  last_edit_ = Clock::now();
  publish_motion_locked();
  events_.publish("motion",
                  json{{"revision", revision_}, {"keyframes", motion_.keyframes().size()}}.dump());
}

Result<std::size_t> Editor::insert_keyframe(std::optional<double> t,
                                            std::optional<std::vector<double>> position) {
  std::lock_guard<std::mutex> l(mutex_);
  if (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart)
    return make_error(ErrorCode::kFailedPrecondition, "pause before editing keyframes");
  const double time = t.value_or(playhead_);
  auto r = motion_.insert_keyframe({time, position ? std::move(*position) : posture_locked(), {}});
  if (!r) return make_error(ErrorCode::kOutOfRange, r.error().message);
  edited_locked();
  return *r;
}

Result<std::size_t> Editor::move_keyframe(std::size_t index, double t) {
  std::lock_guard<std::mutex> l(mutex_);
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before moving keyframes");
  auto r = motion_.move_keyframe(index, t);
  if (!r) return make_error(ErrorCode::kOutOfRange, r.error().message);
  edited_locked();
  return *r;
}

Result<void> Editor::delete_keyframe(std::size_t index) {
  std::lock_guard<std::mutex> l(mutex_);
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before deleting keyframes");
  if (auto r = motion_.delete_keyframe(index); !r)
    return make_error(ErrorCode::kOutOfRange, r.error().message);
  applied_ = false;
  edited_locked();
  send_once_ = true;
  send_velocity_ = options_.soft_speed;
  return {};
}

Result<void> Editor::mirror_keyframe(std::size_t index) {
  std::lock_guard<std::mutex> l(mutex_);
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before mirroring");
  if (auto r = motion_.mirror_keyframe(index, mirror_); !r)
    return make_error(ErrorCode::kOutOfRange, r.error().message);
  edited_locked();
  send_once_ = true;
  send_velocity_ = options_.soft_speed;
  return {};
}

Result<void> Editor::set_interpolation(motion::Interpolation interpolation) {
  std::lock_guard<std::mutex> l(mutex_);
  if (motion_.interpolation() == interpolation) return {};
  motion_.set_interpolation(interpolation);
  edited_locked();
  return {};
}

// Writes `values` into the keyframe at the playhead, inserting one (at the interpolated posture)
// when there is none: one undoable edit either way.
Result<void> Editor::edit_at_playhead_locked(const std::vector<motion::JointValue>& values) {
  if (auto k = motion_.find_keyframe(playhead_)) {
    if (auto r = motion_.set_joints(*k, values); !r)
      return make_error(ErrorCode::kOutOfRange, r.error().message);
  } else {
    std::vector<double> p = posture_locked();
    for (const auto& v : values) p[v.joint] = v.value;
    if (auto r = motion_.insert_keyframe({playhead_, p, {}}); !r)
      return make_error(ErrorCode::kOutOfRange, r.error().message);
  }
  edited_locked();
  return {};
}

// Sliders: sets joints of the posture at the playhead (in a keyframe there, created if none).
// While teaching (pedal held) this is how the teacher shows the intended posture.
Result<void> Editor::set_joints(const std::vector<std::pair<std::string, double>>& values) {
  std::lock_guard<std::mutex> l(mutex_);
  if (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart)
    return make_error(ErrorCode::kFailedPrecondition, "pause before editing the posture");
  std::vector<motion::JointValue> jv;
  for (const auto& [name, v] : values) {
    auto it = std::find(motion_.joint_names().begin(), motion_.joint_names().end(), name);
    if (it == motion_.joint_names().end())
      return make_error(ErrorCode::kOutOfRange, "joint '" + name + "' is not in the motion");
    if (!std::isfinite(v))
      return make_error(ErrorCode::kInvalidArgument,
                        "joint '" + name + "': the value must be finite");
    const auto& joint = robot_.motor_joint(static_cast<std::size_t>(*robot_.motor_index(name)));
    if (v < joint.lower || v > joint.upper) {
      return make_error(ErrorCode::kOutOfRange, "joint '" + name + "': " + std::to_string(v) +
                                                    " rad is outside its limits [" +
                                                    std::to_string(joint.lower) + ", " +
                                                    std::to_string(joint.upper) + "]");
    }
    jv.push_back({static_cast<std::size_t>(it - motion_.joint_names().begin()), v});
  }
  if (auto r = edit_at_playhead_locked(jv); !r) return r;
  if (mode_ != Mode::kTeach) applied_ = false;  // a manual edit is not the interpretation's
  send_once_ = true;
  send_velocity_ = options_.soft_speed;  // never a jump: the robot would fall
  return {};
}

// Undo/redo of the motion's edits (the keyframe the interpretation created included).
Result<void> Editor::undo(bool redo) {
  std::lock_guard<std::mutex> l(mutex_);
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before undoing");
  if (!(redo ? motion_.redo() : motion_.undo()))
    return make_error(ErrorCode::kFailedPrecondition, redo ? "nothing to redo" : "nothing to undo");
  applied_ = false;
  edited_locked();
  send_once_ = true;
  send_velocity_ = options_.soft_speed;
  return {};
}

// ---- teaching
// ------------------------------------------------------------------------------------

std::string Editor::pedal_refusal_locked(std::uint64_t episode) const {
  const std::string shown = "episode " + std::to_string(episode);
  const std::string would = last_episode_ ? "episode " + std::to_string(last_episode_)
                                          : "no episode (nothing touched yet)";
  if (mode_ == Mode::kTeach) {
    if (episode == teach_episode_) return {};
    return "the pedal is already teaching episode " + std::to_string(teach_episode_) +
           ", not the shown " + shown;
  }
  if (mode_ != Mode::kPause) return "pause before teaching (the page shows " + shown + ")";
  auto seen = seen_episodes_.find(episode);
  if (seen == seen_episodes_.end()) {
    return shown + " is not a touch this editor has seen; the pedal would teach " + would;
  }
  if (episode != latest_episode_) {
    return "the page shows " + shown + ", but a newer touch, episode " +
           std::to_string(latest_episode_) + (latest_final_ ? ", ended" : ", started") +
           " since; the pedal would teach " + would;
  }
  if (!seen->second && latest_final_) {  // ended, but not as a touch to apply (aborted)
    return shown + " ended without a meaning to teach; the pedal would teach " + would;
  }
  if (!seen->second) {
    return shown +
           " is still live (the touch has not ended): it can be taught once it ends; "
           "the pedal would now teach " +
           would;
  }
  return {};
}

Result<void> Editor::pedal(bool pressed, std::optional<std::uint64_t> episode) {
  {
    std::lock_guard<std::mutex> l(mutex_);
    if (pressed && episode) {
      // Refused before anything is published: our own pedal coming back through the bus would
      // otherwise start teaching the episode the page did not show.
      if (auto why = pedal_refusal_locked(*episode); !why.empty())
        return make_error(ErrorCode::kFailedPrecondition, why);
    }
    on_pedal_locked(pressed, "tbt-editor");
  }
  tmsg::Pedal_ p;
  p.header().stamp(dds::stamp_now());
  p.pressed(pressed);
  p.source("tbt-editor");
  pedal_writer_->write(p);  // others (recorder, page) see it; our own reader ignores a repeat
  return {};
}

Result<void> Editor::set_compliant(const std::vector<std::string>& joints) {
  std::lock_guard<std::mutex> l(mutex_);
  if (mode_ == Mode::kTeach)
    return make_error(ErrorCode::kFailedPrecondition,
                      "choose the compliant joints before pressing the pedal");
  std::vector<bool> c(motion_.joint_count(), false);
  for (const auto& name : joints) {
    auto it = std::find(motion_.joint_names().begin(), motion_.joint_names().end(), name);
    if (it == motion_.joint_names().end())
      return make_error(ErrorCode::kOutOfRange, "joint '" + name + "' is not in the motion");
    c[static_cast<std::size_t>(it - motion_.joint_names().begin())] = true;
  }
  compliant_ = std::move(c);
  return {};
}

Result<void> Editor::touch(int sensor, double force, double duration) {
  if (sensor < 0 || static_cast<std::size_t>(sensor) >= robot_.sensor_count()) {
    return make_error(ErrorCode::kOutOfRange, "sensor " + std::to_string(sensor) +
                                                  " does not exist (0.." +
                                                  std::to_string(robot_.sensor_count() - 1) + ")");
  }
  if (!(std::isfinite(force) && force > 0.0 && force <= 50.0))
    return make_error(ErrorCode::kInvalidArgument, "'force' must be in (0, 50] N");
  if (!(std::isfinite(duration) && duration > 0.0 && duration <= 10.0)) {
    return make_error(ErrorCode::kInvalidArgument, "'duration' must be in (0, 10] s");
  }
  tmsg::TouchStimulus_ t;
  t.header().stamp(dds::stamp_now());
  t.sensor_id(sensor);
  t.force(force);
  t.duration(duration);
  // Just after a start, discovery may still be matching us with the simulator: a touch written
  // before that would be lost, so wait (bounded) for it; a real board has no virtual finger.
  // Once the simulator has spoken, wait for *its* reader: a killed one's still counts as matched
  // until its lease ends, and its restarted successor may not have matched us yet.
  std::optional<dds::ParticipantKey> simulator;
  {
    std::lock_guard<std::mutex> l(mutex_);
    simulator = simulator_key_;
  }
  const auto wait = std::chrono::seconds(3);
  if (simulator ? !touch_writer_->wait_for_matched_in(*simulator, wait)
                : !touch_writer_->wait_for_matched(1, wait)) {
    return make_error(
        ErrorCode::kFailedPrecondition,
        "no simulator subscribes to rt/tbt/sim/touch: the virtual finger needs tbt-sim");
  }
  if (!touch_writer_->write(t))
    return make_error(ErrorCode::kFailedPrecondition, "the touch could not be sent");
  return {};
}

void Editor::count_locked() {
  series_.push_back(
      {std::chrono::duration<double>(Clock::now() - started_).count(), touches_, taught_});
  events_.publish(
      "counters",
      json{{"touches", touches_}, {"taught", taught_}, {"teach_failed", failed_}}.dump());
}

// The touch as the interpreter read it (pressed sensors, strongest first), so the page can show
// where the finger actually landed: a press on a neighbouring patch means that patch's.
json Editor::touch_json(const tmsg::Interpretation_& i) const {
  return touch_json(i.touch());
}

json Editor::touch_json(const std::vector<float>& t) const {
  json touch = json::array();
  std::vector<std::pair<float, std::size_t>> pressed;
  for (std::size_t s = 0; s < t.size() && s < robot_.sensor_count(); ++s) {
    if (std::isfinite(t[s]) && t[s] > 0.0f) pressed.emplace_back(t[s], s);
  }
  std::ranges::sort(pressed, std::greater<>());
  for (const auto& [v, s] : pressed) {
    touch.push_back({{"sensor", s}, {"name", robot_.sensors()[s].name}, {"intensity", v}});
  }
  return touch;
}

void Editor::on_interpretation_event(const tmsg::Interpretation_& i) {
  json touch = touch_json(i);
  {
    std::lock_guard<std::mutex> l(mutex_);
    latest_episode_ = i.episode_id();
    latest_final_ = i.is_final();
    seen_episodes_[i.episode_id()] = i.is_final() && i.end_reason().empty();
    while (seen_episodes_.size() > kEpisodesRemembered)
      seen_episodes_.erase(seen_episodes_.begin());
    if (i.is_final()) last_touch_ = touch;
  }
  if (!events_.has_subscribers()) return;
  json j{{"episode", i.episode_id()},      {"final", i.is_final()},
         {"touch", std::move(touch)},      {"change", vector_json(i.change())},
         {"example_ids", i.example_ids()}, {"weights", vector_json(i.weights())},
         {"end_reason", i.end_reason()}};
  // Text from the bus may hold any bytes: invalid UTF-8 is replaced, never thrown.
  events_.publish("interpretation", j.dump(-1, ' ', false, json::error_handler_t::replace));
}

// At the paused instant, the interpreter's final interpretation is applied to the posture there.
void Editor::on_final_interpretation(const tmsg::Interpretation_& i) {
  std::lock_guard<std::mutex> l(mutex_);
  ++touches_;
  count_locked();
  last_episode_ = i.episode_id();
  if (mode_ != Mode::kPause) return;
  base_ = posture_locked();
  applied_ = false;
  std::vector<motion::JointValue> values;
  for (std::size_t j = 0; j < motion_.joint_count(); ++j) {
    auto m = robot_.motor_index(motion_.joint_names()[j]);
    if (!m || static_cast<std::size_t>(*m) >= i.change().size()) continue;
    const double c = i.change()[*m];
    if (std::abs(c) > 1e-9) values.push_back({j, base_[j] + c});
  }
  if (values.empty()) return;  // nothing to apply: nothing moves
  if (edit_at_playhead_locked(values)) {
    applied_ = true;
    send_once_ = true;
    send_velocity_ = options_.soft_speed;  // never a jump: the robot would fall
  }
}

// Pedal pressed: the change just applied is undone and the chosen joints go compliant (or the
// sliders take over). Released: the shown change (posture now minus the one before the
// interpretation) is sent with the episode's touch as a TeachRequest.
void Editor::on_pedal(bool pressed, const std::string& source) {
  std::lock_guard<std::mutex> l(mutex_);
  on_pedal_locked(pressed, source);
}

void Editor::on_pedal_locked(bool pressed, const std::string& source) {
  const bool teaching = mode_ == Mode::kTeach;
  if (pressed == teaching) return;  // a repeat (our own pedal comes back through the bus)
  if (pressed) {
    if (mode_ != Mode::kPause) {
      last_error_ = "pedal (" + source + ") ignored: pause first";
      return;
    }
    if (last_episode_ == 0) {
      last_error_ = "pedal (" + source + ") ignored: touch the robot first (no episode to teach)";
      return;
    }
    if (applied_) {
      motion_.undo();
      edited_locked();
    }
    applied_ = false;
    base_ = posture_locked();
    teach_episode_ = last_episode_;
    teach_touch_ = last_touch_;
    mode_ = Mode::kTeach;
    last_error_.clear();
    send_once_ = true;
    send_velocity_ = options_.soft_speed;  // never a jump: the robot would fall
    publish_state_locked();
    return;
  }
  mode_ = Mode::kPause;
  // Compliant joints were shown by hand: what the robot measures is the intended posture.
  std::vector<motion::JointValue> shown_by_hand;
  for (std::size_t j = 0; j < compliant_.size(); ++j) {
    if (compliant_[j] && measured_known_[motor_of_column_[j]])
      shown_by_hand.push_back({j, measured_[motor_of_column_[j]]});
  }
  if (!shown_by_hand.empty()) (void)edit_at_playhead_locked(shown_by_hand);
  const auto now = posture_locked();
  tmsg::TeachRequest_ r;
  r.header().stamp(dds::stamp_now());
  r.episode_id(teach_episode_);
  std::vector<double> shown(robot_.motor_count(), 0.0);
  for (std::size_t j = 0; j < motion_.joint_count(); ++j) {
    if (auto m = robot_.motor_index(motion_.joint_names()[j])) shown[*m] = now[j] - base_[j];
  }
  r.shown_change(shown);
  r.user(options_.user);
  r.motion(motion_.name());
  auto k = motion_.find_keyframe(playhead_);
  r.keyframe(k ? static_cast<int32_t>(*k) : -1);
  teach_writer_->write(r);
  pending_.push_back({teach_episode_, Clock::now()});
  send_once_ = true;                     // stiff again, at the shown posture
  send_velocity_ = options_.soft_speed;  // never a jump: the robot would fall
  publish_state_locked();
}

void Editor::on_example(const tmsg::TeachingExample_& e) {
  std::lock_guard<std::mutex> l(mutex_);
  if (e.id() == 0 || e.state() > tbt_msgs::msg::EXAMPLE_DELETED) return;  // not an example
  const bool fresh = examples_.find(e.id()) == examples_.end();
  examples_[e.id()] = e;
  while (examples_.size() > kExamplesKept) examples_.erase(examples_.begin());
  // Text from the bus (user, motion) may hold any bytes: invalid UTF-8 is replaced, never thrown.
  events_.publish("example", example_json(e).dump(-1, ' ', false, json::error_handler_t::replace));
  // An edit acknowledged: the example republished with the state asked for.
  for (auto& p : edits_) {
    if (p->id == e.id() && p->state == e.state()) p->acked = true;
  }
  edit_acked_.notify_all();
  // Examples are history (transient local): only ours, new, still pending, count as taught (an
  // example republished after an edit or an interpreter restart is not taught again).
  if (!fresh || e.state() != tbt_msgs::msg::EXAMPLE_ACTIVE) return;
  auto it = std::find_if(pending_.begin(), pending_.end(),
                         [&](const PendingTeach& p) { return p.episode == e.episode_id(); });
  if (it == pending_.end()) return;
  pending_.erase(it);
  ++taught_;
  count_locked();
  events_.publish("taught", json{{"episode", e.episode_id()}, {"example", e.id()}}.dump());
}

std::string Editor::user_locked() const {
  return options_.user.empty() ? interpreter_user_ : options_.user;
}

// An example as the page lists it: the touch as read, the posture it was taught at (its largest
// joint angles, the trunk's tilt, the keyframe), the shown change as its largest joint changes.
json Editor::example_json(const tmsg::TeachingExample_& e) const {
  constexpr double kDeg = 180.0 / M_PI;
  constexpr std::size_t kLargest = 4;
  const char* state = e.state() == tbt_msgs::msg::EXAMPLE_DISABLED  ? "disabled"
                      : e.state() == tbt_msgs::msg::EXAMPLE_DELETED ? "deleted"
                                                                    : "active";
  // The joints of `v` (robot motor order) with the largest magnitudes, in degrees.
  auto largest = [&](const std::vector<double>& v, double at_least_deg) {
    std::vector<std::pair<double, std::size_t>> by_size;
    for (std::size_t k = 0; k < v.size() && k < robot_.motor_count(); ++k) {
      if (std::isfinite(v[k]) && std::abs(v[k]) * kDeg >= at_least_deg)
        by_size.emplace_back(std::abs(v[k]), k);
    }
    std::ranges::sort(by_size, std::greater<>());
    json out = json::array();
    for (std::size_t i = 0; i < by_size.size() && i < kLargest; ++i) {
      const std::size_t k = by_size[i].second;
      out.push_back(
          {{"joint", robot_.motor_joint(k).name}, {"deg", std::round(v[k] * kDeg * 10.0) / 10.0}});
    }
    return out;
  };
  std::vector<double> posture, orientation;
  const auto& c = e.context_values();
  for (std::size_t k = 0; k < c.size(); ++k)
    (k < robot_.motor_count() ? posture : orientation).push_back(c[k]);
  json tilt;  // the context's orientation is the tilt vector theta (cos phi, sin phi), rad
  if (orientation.size() >= 2 && std::isfinite(orientation[0]) && std::isfinite(orientation[1]))
    tilt = std::round(std::hypot(orientation[0], orientation[1]) * kDeg * 10.0) / 10.0;
  return {{"id", e.id()},
          {"episode", e.episode_id()},
          {"user", e.user()},
          {"time", dds::to_seconds(e.header().stamp())},
          {"state", state},
          {"touch", touch_json(e.touch())},
          {"posture", largest(posture, 0.5)},
          {"tilt_deg", tilt},
          {"motion", e.motion()},
          {"keyframe", e.keyframe()},
          {"change", largest(e.shown_change(), 0.05)}};
}

json Editor::examples() {
  std::lock_guard<std::mutex> l(mutex_);
  const std::string user = user_locked();
  std::vector<const tmsg::TeachingExample_*> list;
  std::size_t deleted = 0;
  for (const auto& [id, e] : examples_) {
    if (!user.empty() && e.user() != user) continue;  // another profile's interpreter
    if (e.state() == tbt_msgs::msg::EXAMPLE_DELETED) {
      ++deleted;
      continue;
    }
    list.push_back(&e);
  }
  // Newest first: by the time it was taught, then by id (ids increase).
  std::ranges::sort(list, [](const auto* a, const auto* b) {
    const double ta = dds::to_seconds(a->header().stamp()),
                 tb = dds::to_seconds(b->header().stamp());
    return ta != tb ? ta > tb : a->id() > b->id();
  });
  json out = json::array();
  for (const auto* e : list) out.push_back(example_json(*e));
  return {{"user", user}, {"examples", out}, {"deleted", deleted}};
}

Result<json> Editor::edit_example(std::uint64_t id, ExampleAction action) {
  const std::uint8_t want = action == ExampleAction::kDelete    ? tbt_msgs::msg::EXAMPLE_DELETED
                            : action == ExampleAction::kDisable ? tbt_msgs::msg::EXAMPLE_DISABLED
                                                                : tbt_msgs::msg::EXAMPLE_ACTIVE;
  const std::string what = "example " + std::to_string(id);
  auto pending = std::make_shared<PendingEdit>(PendingEdit{id, want});
  tmsg::ExampleEdit_ edit;
  {
    std::lock_guard<std::mutex> l(mutex_);
    auto it = examples_.find(id);
    const std::string user = user_locked();
    if (it == examples_.end() || (!user.empty() && it->second.user() != user)) {
      return make_error(ErrorCode::kNotFound,
                        "no " + what + (user.empty() ? "" : " of user '" + user + "'"));
    }
    if (it->second.state() == tbt_msgs::msg::EXAMPLE_DELETED) {
      if (action == ExampleAction::kDelete) return example_json(it->second);  // done already
      return make_error(ErrorCode::kNotFound, what + " was deleted");
    }
    edit.header().stamp(dds::stamp_now());
    edit.user(options_.user);
    edit.id(id);
    edit.action(action == ExampleAction::kDelete    ? tbt_msgs::msg::EXAMPLE_DELETE
                : action == ExampleAction::kDisable ? tbt_msgs::msg::EXAMPLE_DISABLE
                                                    : tbt_msgs::msg::EXAMPLE_ENABLE);
    edits_.push_back(pending);
  }
  auto forget = [&] {
    std::lock_guard<std::mutex> l(mutex_);
    std::erase(edits_, pending);
  };
  const auto timeout = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(options_.teach_ack_timeout));
  const auto deadline = Clock::now() + timeout;
  // Just after a start discovery may still be matching us with the interpreter (bounded).
  const auto match_wait = std::min<Clock::duration>(timeout, std::chrono::seconds(3));
  if (!edit_writer_->wait_for_matched(
          1, std::chrono::duration_cast<std::chrono::milliseconds>(match_wait))) {
    forget();
    return make_error(ErrorCode::kDeadlineExceeded,
                      what + ": no acknowledgement: no interpreter subscribes to " +
                          std::string(topics::kExampleEdit.name) +
                          " (is tbt-interpreter running?)");
  }
  if (!edit_writer_->write(edit)) {
    forget();
    return make_error(ErrorCode::kDeadlineExceeded, what + ": the edit could not be sent");
  }
  std::unique_lock<std::mutex> l(mutex_);
  const bool acked = edit_acked_.wait_until(l, deadline, [&] { return pending->acked; });
  std::erase(edits_, pending);
  if (!acked) {
    char seconds[32];
    std::snprintf(seconds, sizeof seconds, "%.1f", options_.teach_ack_timeout);
    return make_error(ErrorCode::kDeadlineExceeded,
                      what + ": the interpreter did not acknowledge the edit within " + seconds +
                          " s (it is down, or refused it: see its log)");
  }
  auto it = examples_.find(id);
  if (it == examples_.end()) return make_error(ErrorCode::kNotFound, "no " + what + " any more");
  return example_json(it->second);
}

void Editor::on_joint_states(const sensor_msgs::msg::dds_::JointState_& s) {
  std::lock_guard<std::mutex> l(mutex_);
  if (s.name() != state_names_) {  // the mapping is rebuilt only when the source's names change
    state_names_ = s.name();
    state_to_motor_.assign(s.name().size(), -1);
    for (std::size_t i = 0; i < s.name().size(); ++i)
      state_to_motor_[i] = robot_.motor_index(s.name()[i]).value_or(-1);
  }
  const std::size_t n = std::min(s.position().size(), state_to_motor_.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (state_to_motor_[i] < 0 || !std::isfinite(s.position()[i])) continue;
    measured_[state_to_motor_[i]] = s.position()[i];
    measured_known_[state_to_motor_[i]] = true;
  }
  last_joint_states_ = Clock::now();
}

void Editor::on_tactile(const tmsg::TactileFrame_& t) {
  std::lock_guard<std::mutex> l(mutex_);
  const std::size_t n = std::min(t.pressure().size(), tactile_peak_.size());
  for (std::size_t i = 0; i < n; ++i)
    tactile_peak_[i] = std::max(tactile_peak_[i], t.pressure()[i]);
}

void Editor::on_imu(const sensor_msgs::msg::dds_::Imu_& m) {
  const auto& o = m.orientation();
  const Eigen::Quaterniond q(o.w(), o.x(), o.y(), o.z());
  // ROS's convention: orientation_covariance[0] = -1 says there is no orientation estimate.
  const bool known = m.orientation_covariance()[0] != -1.0 && std::isfinite(q.w()) &&
                     std::isfinite(q.x()) && std::isfinite(q.y()) && std::isfinite(q.z()) &&
                     std::abs(q.norm() - 1.0) < 0.1;
  std::lock_guard<std::mutex> l(mutex_);
  if (!known) return;
  imu_orientation_ = q.normalized();
  last_imu_ = Clock::now();
}

json Editor::base_pose_locked(Clock::time_point now) const {
  if (!imu_orientation_ || now - last_imu_ > kRobotTimeout) return json();
  for (bool k : measured_known_) {
    if (!k) return json();
  }
  const auto poses = robot_.forward_kinematics(measured_);  // root frame
  const auto& imu = robot_.imu();
  if (imu.link < 0 || static_cast<std::size_t>(imu.link) >= poses.size()) return json();
  const Eigen::Matrix3d root_imu = (poses[imu.link] * imu.origin).rotation();
  const Eigen::Quaterniond world_root(imu_orientation_->toRotationMatrix() * root_imu.transpose());
  const Eigen::Matrix3d r = world_root.toRotationMatrix();
  double lowest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < poses.size(); ++i) {
    for (const auto& box : robot_.links()[i].collision) {
      const Eigen::Isometry3d frame = poses[i] * box.origin;
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d sign((corner & 1) ? 1 : -1, (corner & 2) ? 1 : -1,
                                   (corner & 4) ? 1 : -1);
        lowest = std::min(lowest, (r * (frame * (sign.cwiseProduct(box.size) / 2.0))).z());
      }
    }
  }
  if (!std::isfinite(lowest)) lowest = 0.0;  // no collision boxes: the root on the floor
  const Eigen::Quaterniond q = world_root.normalized();
  return {{"position", {0.0, 0.0, -lowest}}, {"orientation", {q.x(), q.y(), q.z(), q.w()}}};
}

Result<void> Editor::stand_up() {
  {
    std::lock_guard<std::mutex> l(mutex_);
    if (mode_ == Mode::kTeach)
      return make_error(ErrorCode::kFailedPrecondition,
                        "release the pedal before standing the robot up");
    if (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart) mode_ = Mode::kPause;
  }
  // Only the simulator can be reset; a real robot is stood up by hand.
  if (!control_writer_->wait_for_matched(1, std::chrono::seconds(2))) {
    return make_error(ErrorCode::kFailedPrecondition,
                      "no simulator subscribes to rt/tbt/sim/control: stand the robot up by hand");
  }
  tmsg::SimControl_ c;  // base pose all zero: tbt-sim's upright standing pose
  c.header().stamp(dds::stamp_now());
  c.command(tbt_msgs::msg::SIM_RESET);
  // The reset must be applied before the posture is sent, or it would undo the posture: wait
  // for the simulator's acknowledgement (reliable), bounded.
  if (!control_writer_->write(c) ||
      control_writer_->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0)) !=
          eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    return make_error(ErrorCode::kDeadlineExceeded, "the simulator did not acknowledge the reset");
  }
  std::lock_guard<std::mutex> l(mutex_);
  // Back at the posture at the playhead, at the soft speed (as after a seek).
  applied_ = false;
  send_once_ = true;
  send_velocity_ = options_.soft_speed;
  return {};
}

void Editor::on_diagnostics(const tmsg::Diagnostics_& d, const dds::ParticipantKey& from) {
  std::lock_guard<std::mutex> l(mutex_);
  const auto now = Clock::now();
  if (d.process() == "tbt-interpreter") {
    interpreter_seen_ = now;
    if (d.pid() != interpreter_pid_ || d.host() != interpreter_host_) {
      // Another process (a restart): what the last one said about its skin no longer holds.
      interpreter_pid_ = d.pid();
      interpreter_host_ = d.host();
      interpreter_skin_.clear();
    }
    for (const auto& kv : d.values()) {
      if (kv.key() == "user") interpreter_user_ = kv.value();
      if (kv.key() == "config") interpreter_config_ = kv.value();
      if (kv.key() == "skin") interpreter_skin_ = kv.value();
    }
  } else if (d.process() == "tbt-sim" || d.process() == "tbt-bridge") {
    simulator_seen_ = now;
    if (d.process() == "tbt-sim") simulator_key_ = from;
    robot_source_ = d.process();
    for (const auto& kv : d.values()) {
      if (kv.key() == "fallen") robot_fallen_ = kv.value() == "yes";
    }
  }
}

// ---- the loop
// ------------------------------------------------------------------------------------

void Editor::send_posture_locked(double max_velocity) {
  tmsg::JointCommand_ c;
  c.header().stamp(dds::stamp_now());
  c.name(motion_.joint_names());
  c.position(posture_locked());
  if (max_velocity > 0.0) {
    // A straight line in joint space: every joint arrives together, the one with the farthest to
    // go at the soft speed. Joints each at the full soft speed arrive one after another, and the
    // postures on the way are not the motion's: from a squat the hips and ankles straightened
    // before the knees and the robot fell backwards.
    std::vector<double> v(motion_.joint_count(), max_velocity);
    if (auto measured = measured_locked()) {
      double farthest = 0.0;
      for (std::size_t j = 0; j < v.size(); ++j) {
        farthest = std::max(farthest, std::abs(c.position()[j] - (*measured)[j]));
      }
      if (farthest > 0.02) {
        for (std::size_t j = 0; j < v.size(); ++j) {
          const double share = std::abs(c.position()[j] - (*measured)[j]) / farthest;
          v[j] = max_velocity * std::max(share, 0.05);  // never 0: a small residual still closes
        }
      }
    }
    c.max_velocity(std::move(v));
  }
  if (mode_ == Mode::kTeach &&
      std::find(compliant_.begin(), compliant_.end(), true) != compliant_.end()) {
    std::vector<uint8_t> modes(motion_.joint_count(), tbt_msgs::msg::JOINT_MODE_POSITION);
    for (std::size_t j = 0; j < modes.size(); ++j) {
      if (compliant_[j]) modes[j] = tbt_msgs::msg::JOINT_MODE_COMPLIANT;
    }
    c.mode(modes);
  }
  command_writer_->write(c);
}

void Editor::tick_locked(Clock::time_point now) {
  const double period = 1.0 / options_.rate_hz;
  if (mode_ == Mode::kSoftStart) {
    bool arrived = false;
    if (auto m = measured_locked(); m && now >= soft_arrival_) {
      const auto target = posture_locked();
      arrived = true;
      for (std::size_t j = 0; j < target.size(); ++j)
        arrived = arrived && std::abs(target[j] - (*m)[j]) <= options_.soft_tolerance;
    }
    if (arrived || now >= soft_deadline_) mode_ = Mode::kPlay;
  }
  if (mode_ == Mode::kPlay) {
    playhead_ += period * speed_;
    if (playhead_ >= motion_.duration()) {
      if (loop_ && motion_.duration() > 0.0) {
        playhead_ = std::fmod(playhead_, motion_.duration());
      } else {
        playhead_ = motion_.duration();
        mode_ = Mode::kPause;
      }
    }
    send_posture_locked(0.0);
  } else if (send_once_) {
    send_posture_locked(send_velocity_);
  }
  send_once_ = false;
  // Teach requests the interpreter never acknowledged (it is down, or refused the request).
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (now - it->sent > std::chrono::duration<double>(options_.teach_ack_timeout)) {
      ++failed_;
      last_error_ =
          "episode " + std::to_string(it->episode) + " was not acknowledged by the interpreter";
      events_.publish("teach_failed",
                      json{{"episode", it->episode}, {"reason", last_error_}}.dump());
      it = pending_.erase(it);
      count_locked();
    } else {
      ++it;
    }
  }
}

void Editor::run() {
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / options_.rate_hz));
  auto next = Clock::now();
  std::uint64_t ticks = 0;
  json last_health;
  const auto events_every =
      std::max<std::uint64_t>(1, static_cast<std::uint64_t>(options_.rate_hz / 20.0));
  while (!dds::ShutdownSignal::requested()) {
    next += period;
    {
      std::lock_guard<std::mutex> l(mutex_);
      const auto now = Clock::now();
      tick_locked(now);
      ++ticks;
      if (ticks % 5 == 0) publish_state_locked();
      json health = health_locked(now);
      if (!last_health.is_null() && health["robot"] == true && last_health["robot"] == false) {
        // The robot is back (perhaps a restarted simulator): the interpreter settles anew, so its
        // last word on the skin no longer holds until it speaks again (within a second).
        interpreter_skin_.clear();
        health = health_locked(now);
      }
      if (health != last_health) {
        if (!last_health.is_null()) {
          std::fprintf(stderr, "tbt-editor: robot %s, simulator %s, interpreter %s\n",
                       health["robot"].get<bool>() ? "up" : "LOST",
                       health["simulator"].get<bool>() ? "up" : "lost",
                       health["interpreter"].get<bool>() ? "up" : "LOST");
        }
        diagnostics_->set(health["robot"].get<bool>() && health["interpreter"].get<bool>()
                              ? tbt_msgs::msg::DIAG_OK
                              : tbt_msgs::msg::DIAG_WARN,
                          std::string("robot ") + (health["robot"].get<bool>() ? "up" : "lost") +
                              ", interpreter " +
                              (health["interpreter"].get<bool>() ? "up" : "lost"));
        events_.publish("health", health.dump());
        last_health = health;
      }
      // Live streams for the page at ~20 Hz: the robot's joints and the skin (peak since the
      // last event, so a short touch is not missed between two events).
      if (ticks % events_every == 0 && events_.has_subscribers()) {
        events_.publish("state", state_locked().dump());
        if (last_joint_states_ != Clock::time_point{}) {
          json joints{{"position", vector_json(measured_)}};  // robot motor order
          if (json base = base_pose_locked(now); !base.is_null()) joints["base"] = std::move(base);
          events_.publish("joints", joints.dump());
        }
        json p = json::array();
        for (float x : tactile_peak_) p.push_back(std::round(x * 1000.0F) / 1000.0F);
        events_.publish("tactile", json{{"pressure", p}}.dump());
        std::fill(tactile_peak_.begin(), tactile_peak_.end(), 0.0F);
      }
    }
    autosave_if_due();
    diagnostics_->publish_if_due();
    std::this_thread::sleep_until(next);
    if (Clock::now() - next > std::chrono::milliseconds(200)) next = Clock::now();
  }
  events_.close();
}

void Editor::publish_state_locked() {
  tmsg::EditorState_ s;
  s.header().stamp(dds::stamp_now());
  s.playhead(playhead_);
  s.mode(mode_ == Mode::kTeach                                 ? tbt_msgs::msg::EDITOR_TEACH
         : (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart) ? tbt_msgs::msg::EDITOR_PLAY
                                                               : tbt_msgs::msg::EDITOR_PAUSE);
  auto k = motion_.find_keyframe(playhead_);
  s.selected_keyframe(k ? static_cast<int32_t>(*k) : -1);
  s.motion(motion_.name());
  s.user(options_.user.empty() ? interpreter_user_ : options_.user);
  state_writer_->write(s);
}

void Editor::publish_motion_locked() {
  tmsg::Motion_ m;
  m.header().stamp(dds::stamp_now());
  m.name(motion_.name());
  m.revision(revision_);
  m.joint_names(motion_.joint_names());
  for (const auto& k : motion_.keyframes()) {
    tmsg::Keyframe_ kf;
    kf.time(k.time);
    kf.position(k.position);
    kf.mask(k.mask);
    m.keyframes().push_back(std::move(kf));
  }
  motion_writer_->write(m);
}

}  // namespace tbt::editor
