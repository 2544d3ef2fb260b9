#include "editor.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>
#include <thread>

#include <pthread.h>
#include <sched.h>

#include "tbt/core/files.hpp"
#include "tbt/dds/shutdown.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/interp/refine.hpp"
#include "tbt/robot_io/cog_state.hpp"

namespace tbt::editor {

namespace tmsg = tbt_msgs::msg::dds_;

namespace {
// Liveness: a process that has not published diagnostics (1 Hz) for this long is lost; the robot
// is lost when joint_states stop for this long.
constexpr auto kProcessTimeout = std::chrono::milliseconds(3000);
constexpr auto kRobotTimeout = std::chrono::milliseconds(1000);
// The CoG estimate older than this is not shown (the page draws nothing, GET /api/state: null).
constexpr auto kCogTimeout = std::chrono::milliseconds(1000);
// Examples kept for the list (the oldest ids go first beyond it: memory stays bounded whatever
// is published on rt/tbt/examples).
constexpr std::size_t kExamplesKept = 100000;
// SCHED_FIFO priority of the control loop where allowed: above ordinary work, below the
// kernel's own real-time threads (50) and any servo loop a user runs at a higher one.
constexpr int kControlPriority = 20;
// tbt-sim below this real-time factor is "behind" (the page says so).
constexpr double kSimulatorBehind = 0.9;

// A real-time factor from the bus: a plain finite number in (0, 1e6], else unknown (NaN). Any
// peer may publish diagnostics; text that is not such a number never reaches the page.
double parse_real_time_factor(const std::string& text) {
  if (text.empty() || text.size() > 32) return std::numeric_limits<double>::quiet_NaN();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || end != text.c_str() + text.size() || !std::isfinite(v) || !(v > 0.0) ||
      v > 1e6) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return v;
}

json vector_json(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(x);
  return a;
}

session::Options session_options(const EditorOptions& o) {
  session::Options s;
  s.rate_hz = o.rate_hz;
  s.soft_speed = o.soft_speed;
  s.soft_tolerance = o.soft_tolerance;
  s.teach_ack_timeout = o.teach_ack_timeout;
  return s;
}
}  // namespace

Editor::Editor(const robot::Description& robot, dds::Participant& participant,
               EditorOptions options)
    : robot_(robot),
      participant_(participant),
      options_(std::move(options)),
      session_(robot, session_options(options_)) {
  tactile_peak_.assign(robot_.sensor_count(), 0.0F);
}

double Editor::now_locked() const {
  return std::chrono::duration<double>(Clock::now() - started_).count();
}

void Editor::flush_locked() {
  session::Outbox out = session_.take_outbox();
  if (out.motion_changed) {
    publish_motion_locked();
    events_.publish("motion", to_text({{"revision", session_.revision()},
                                       {"keyframes", session_.motion().keyframes().size()}}));
  }
  const auto request = [&](std::uint64_t episode, const std::vector<double>& shown,
                           const std::string& motion, std::int32_t keyframe) {
    tmsg::TeachRequest_ r;
    r.header().stamp(dds::stamp_now());
    r.episode_id(episode);
    r.shown_change(shown);
    r.user(options_.user);
    r.motion(motion);
    r.keyframe(keyframe);
    teach_writer_->write(r);
  };
  for (const session::TeachRequest& t : out.teach)
    request(t.episode, t.shown_change, t.motion, t.keyframe);
  // An inferred response the teacher let stand: a teach request without a shown change, which
  // the interpreter teaches as it answered (if its accept_inferred is on).
  for (const session::Accepted& a : out.accepted) request(a.episode, {}, a.motion, a.keyframe);
  if (out.mode_changed) publish_state_locked();
  for (const session::TeachFailure& f : out.failed)
    events_.publish("teach_failed", to_text({{"episode", f.episode}, {"reason", f.reason}}));
  if (out.counters_changed) {
    counters_dirty_ = true;
    const session::Counters c = session_.counters();
    events_.publish(
        "counters",
        to_text({{"touches", c.touches}, {"taught", c.taught}, {"teach_failed", c.failed}}));
  }
  for (const session::Taught& t : out.taught)
    events_.publish("taught", to_text({{"episode", t.episode}, {"example", t.example}}));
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

  auto ir = participant_.make_reader(
      topics::kInterpretation,
      [this](const tmsg::Interpretation_& i, const auto&) { on_interpretation(i); });
  // The editor's own pedal is applied when it is pressed and published for the others; its echo
  // on the bus is not a second press. Told apart by the writer's participant, not by timing: on
  // a loaded machine the echo of a press once arrived after the release and started a second,
  // empty teaching of the same episode.
  const dds::ParticipantKey self = participant_.key();
  auto pr = participant_.make_reader(topics::kPedal,
                                     [this, self](const tmsg::Pedal_& p, const auto& info) {
                                       if (dds::participant_of(info) == self) return;
                                       on_pedal(p.pressed(), p.source());
                                     });
  auto er = participant_.make_reader(
      topics::kExamples, [this](const tmsg::TeachingExample_& e, const auto&) { on_example(e); });
  auto jr = participant_.make_reader(
      topics::kJointStates, [this](const sensor_msgs::msg::dds_::JointState_& s, const auto& info) {
        if (from_robot(joint_source_, info, "joint_states")) on_joint_states(s);
      });
  auto tr = participant_.make_reader(topics::kTactile,
                                     [this](const tmsg::TactileFrame_& t, const auto& info) {
                                       if (from_robot(tactile_source_, info, "tactile"))
                                         on_tactile(t);
                                     });
  auto dr = participant_.make_reader(topics::kDiagnostics,
                                     [this](const tmsg::Diagnostics_& x, const auto& info) {
                                       on_diagnostics(x, dds::participant_of(info));
                                     });
  auto mr = participant_.make_reader(
      topics::kImu, [this](const sensor_msgs::msg::dds_::Imu_& m, const auto& info) {
        if (from_robot(imu_source_, info, "imu")) on_imu(m);
      });
  auto gr = participant_.make_reader(topics::kCogState,
                                     [this](const tmsg::CogState_& g, const auto& info) {
                                       if (from_cog_source(info)) on_cog_state(g);
                                     });
  if (!ir || !pr || !er || !jr || !tr || !dr || !mr || !gr)
    return make_error("cannot create the editor's readers");
  cog_reader_ = std::move(*gr);
  imu_reader_ = std::move(*mr);
  interpretation_reader_ = std::move(*ir);
  pedal_reader_ = std::move(*pr);
  example_reader_ = std::move(*er);
  joint_state_reader_ = std::move(*jr);
  tactile_reader_ = std::move(*tr);
  diagnostics_reader_ = std::move(*dr);
  std::lock_guard<std::mutex> l(mutex_);
  saved_revision_ = session_.revision();
  autosaved_revision_ = session_.revision();
  publish_motion_locked();
  load_counters_locked();  // with --user; else once the interpreter says whose examples it keeps
  return {};
}

// A user name that came from the bus names a file: the interpreter's own rule for --user, and
// short. Anything else is not a name to write under.
static bool valid_user_name(const std::string& user) {
  return !user.empty() && user.size() <= 64 && user[0] != '.' &&
         user.find_first_of("/\\") == std::string::npos && to_valid_utf8(user) == user;
}

void Editor::load_counters_locked() {
  if (!counters_user_.empty()) return;
  const std::string user = user_locked();
  if (!valid_user_name(user)) return;
  counters_user_ = user;
  const auto path = counters_path(user);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return;
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  const json j = json::parse(text.str(), nullptr, false);
  auto count = [&](const char* key) -> std::optional<std::uint64_t> {
    if (!j.is_object() || !j.contains(key) || !j[key].is_number_unsigned()) return std::nullopt;
    const auto v = j[key].get<std::uint64_t>();
    return v <= (1ull << 40) ? std::optional(v) : std::nullopt;
  };
  const auto touches = count("touches"), taught = count("taught"), failed = count("teach_failed");
  if (j.is_object() && j.value("format", "") == "tbt-counters" && j.value("version", 0) == 1 &&
      touches && taught && failed) {
    session_.add_counters({*touches, *taught, *failed});
    std::fprintf(stderr, "tbt-editor: user %s's counters: %llu touches, %llu taught\n",
                 user.c_str(), static_cast<unsigned long long>(*touches),
                 static_cast<unsigned long long>(*taught));
    return;
  }
  // Not ours to overwrite: kept aside, said, and counting starts again.
  auto aside = path;
  aside += ".unreadable";
  std::filesystem::rename(path, aside, ec);
  const std::string why = "counters file " + path.string() +
                          " is not a tbt-counters v1 file; kept as " + aside.string() +
                          ", counting from 0";
  std::fprintf(stderr, "tbt-editor: %s\n", why.c_str());
  session_.report_error(why);
}

void Editor::save_counters_if_due() {
  std::string text;
  std::filesystem::path path;
  {
    std::lock_guard<std::mutex> l(mutex_);
    if (counters_user_.empty()) load_counters_locked();
    if (!counters_dirty_ || counters_user_.empty()) return;
    const session::Counters c = session_.counters();
    text = json{{"format", "tbt-counters"}, {"version", 1},       {"user", counters_user_},
                {"touches", c.touches},     {"taught", c.taught}, {"teach_failed", c.failed}}
               .dump() +
           "\n";
    path = counters_path(counters_user_);
    counters_dirty_ = false;
  }
  std::error_code ec;
  std::filesystem::create_directories(options_.motions_dir, ec);
  if (auto w = write_file_atomically(path, text); !w) {
    std::lock_guard<std::mutex> l(mutex_);
    counters_dirty_ = true;  // again at the next tick
    session_.report_error("counters not saved: " + w.error().message);
  }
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
          {"held", simulator && robot_held_},
          {"robot_error", robot_error_},
          {"robot_source", robot_source_},
          // Below real time, the interpreter's release hold, playback and stamps stretch in wall
          // time: the page says so (null while paused, stepped or not yet measured).
          {"simulator_real_time_factor",
           simulator && std::isfinite(simulator_rtf_) ? json(simulator_rtf_) : json(nullptr)},
          {"simulator_behind",
           simulator && std::isfinite(simulator_rtf_) && simulator_rtf_ < kSimulatorBehind}};
}

json Editor::state_locked() {
  const motion::Motion& motion = session_.motion();
  json compliant = json::array();
  for (std::size_t j = 0; j < session_.compliant().size(); ++j) {
    if (session_.compliant()[j]) compliant.push_back(motion.joint_names()[j]);
  }
  const session::Counters counters = session_.counters();
  // The episode the pedal teaches (held: is teaching), with the touch as the skin read it.
  json teach_episode;
  if (auto e = session_.teach_episode())
    teach_episode = {{"episode", e->episode}, {"touch", touch_json(e->touch)}};
  json latest;
  if (auto e = session_.latest_episode()) latest = {{"episode", e->episode}, {"final", e->final}};
  const auto keyframe_here = motion.find_keyframe(session_.playhead());
  return {{"playhead", session_.playhead()},
          {"mode", session::to_string(session_.mode())},
          {"touches", counters.touches},
          {"taught", counters.taught},
          {"teach_failed", counters.failed},
          {"ratio", counters.ratio()},
          {"refused_interpretations", session_.refused_interpretations()},
          {"ignored_robot_samples", ignored_robot_samples_},
          {"refused_pedals", refused_pedals_},
          {"refused_cog_states", refused_cog_states_},
          {"ignored_cog_samples", ignored_cog_samples_},
          {"skipped_ticks", skipped_ticks_},
          {"control_priority", control_priority_},
          {"pending_teach", session_.pending_teach()},
          {"loop", session_.loop()},
          {"speed", session_.speed()},
          {"motion", motion.name()},
          {"interpolation", std::string(motion::to_string(motion.interpolation()))},
          {"duration", motion.duration()},
          {"keyframes", motion.keyframes().size()},
          {"keyframe_here", keyframe_here ? json(*keyframe_here) : json()},
          {"can_undo", motion.can_undo()},
          {"can_redo", motion.can_redo()},
          {"revision", session_.revision()},
          {"saved", session_.revision() == saved_revision_},
          {"file", file_.empty() ? json() : json(file_)},
          {"compliant", compliant},
          {"user", user_locked()},
          {"interpreter_config", interpreter_config_},
          {"health", health_locked(Clock::now())},
          {"teach_episode", teach_episode},
          {"latest_episode", latest},
          {"last_error", session_.last_error()},
          {"posture", vector_json(session_.posture())}};
}

json Editor::state() {
  std::lock_guard<std::mutex> l(mutex_);
  json s = state_locked();
  s["cog"] = cog_json_locked(Clock::now(), false);  // the `state` event leaves it out: see run()
  return s;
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
  for (const auto& s : session_.series())
    series.push_back({{"t", s.t}, {"touches", s.touches}, {"taught", s.taught}});
  const session::Counters c = session_.counters();
  return {{"touches", c.touches},
          {"taught", c.taught},
          {"teach_failed", c.failed},
          {"ratio", c.ratio()},
          {"series", series}};
}

std::string Editor::motion_json() {
  std::lock_guard<std::mutex> l(mutex_);
  return session_.motion().to_json_text();
}

// ---- motion and files --------------------------------------------------------------------------

Result<void> Editor::set_motion(motion::Motion m) {
  std::lock_guard<std::mutex> l(mutex_);
  return motion_replaced_locked(session_.set_motion(std::move(m)), "", false);
}

Result<void> Editor::motion_replaced_locked(Result<void> replaced, std::string file, bool saved) {
  flush_locked();
  if (replaced) {
    if (saved) saved_revision_ = session_.revision();
    file_ = std::move(file);
  }
  return replaced;
}

Result<std::filesystem::path> Editor::motion_path(const std::string& name,
                                                  const char* extension) const {
  // Names only, never paths: the API may not read or write outside the motions directory.
  static const std::regex ok("[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}");
  if (!std::regex_match(name, ok) || name.find("..") != std::string::npos) {
    return make_error(
        ErrorCode::kInvalidArgument,
        "name '" + to_valid_utf8(name) + "': use 1-64 letters, digits, '_', '-', '.' (no path)");
  }
  // The autosave's own file: a motion saved under it would be overwritten by the next edit.
  if (name == "autosave")
    return make_error(ErrorCode::kInvalidArgument,
                      "'autosave' is the autosave's name: choose another");
  return options_.motions_dir / (name + extension);
}

Result<std::string> Editor::save(const std::string& name) {
  auto path = motion_path(name, ".motion.json");
  if (!path) return std::unexpected(path.error());
  std::optional<motion::Motion> copy;
  std::uint32_t revision = 0;
  {
    std::lock_guard<std::mutex> l(mutex_);
    auto renamed = session_.rename(name);
    flush_locked();
    if (!renamed) return std::unexpected(renamed.error());
    copy.emplace(session_.motion().snapshot());
    revision = session_.revision();
  }
  // Written outside the lock (two fsyncs): a slow disk never stalls playback or the bus. An edit
  // made meanwhile is after what the file holds: the motion is not saved then.
  std::error_code ec;
  std::filesystem::create_directories(options_.motions_dir, ec);
  if (auto r = copy->save(*path); !r) return make_error(ErrorCode::kDataLoss, r.error().message);
  std::lock_guard<std::mutex> l(mutex_);
  saved_revision_ = revision;
  file_ = name;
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
  std::lock_guard<std::mutex> l(mutex_);
  return motion_replaced_locked(session_.set_motion(std::move(*m)), name, true);
}

Result<void> Editor::new_motion() {
  std::lock_guard<std::mutex> l(mutex_);
  return motion_replaced_locked(session_.new_motion(), "", true);
}

Result<std::string> Editor::export_csv(const std::string& name, double rate_hz,
                                       motion::Interpolation interpolation) {
  auto path = motion_path(name, ".csv");
  if (!path) return std::unexpected(path.error());
  if (!(rate_hz > 0.0 && rate_hz <= 10000.0))
    return make_error(ErrorCode::kInvalidArgument, "'rate' must be in (0, 10000] Hz");
  // A copy without the undo history, written outside the lock: a long export never stalls
  // playback.
  std::optional<motion::Motion> copy;
  {
    std::lock_guard<std::mutex> l(mutex_);
    copy.emplace(session_.motion().snapshot());
  }
  constexpr double kMaxRows = 1e6;  // ~200 MB of CSV for the whole robot
  if (copy->duration() * rate_hz > kMaxRows) {
    return make_error(ErrorCode::kOutOfRange, "export of " + std::to_string(copy->duration()) +
                                                  " s at " + std::to_string(rate_hz) +
                                                  " Hz would be more than 1000000 rows");
  }
  std::error_code ec;
  std::filesystem::create_directories(options_.motions_dir, ec);
  if (auto r = copy->export_csv(*path, rate_hz, interpolation); !r)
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

Result<void> Editor::autosave_if_due(bool wait) {
  std::unique_lock<std::mutex> writer(autosave_mutex_, std::defer_lock);
  if (wait) {
    writer.lock();
  } else if (!writer.try_lock()) {
    return {};  // a request is writing it: the loop does not wait for the disk
  }
  std::string text;
  std::uint32_t revision = 0;
  {
    std::lock_guard<std::mutex> l(mutex_);
    if (!options_.autosave || session_.revision() == autosaved_revision_) return {};
    // While the disk fails, the loop retries once a second; a request always tries.
    if (!wait && autosave_failed_ && Clock::now() - *autosave_failed_ < std::chrono::seconds(1))
      return {};
    text = session_.motion().to_json_text();
    revision = session_.revision();
  }
  // Outside the main lock: a slow disk never stalls playback. A crash leaves the previous
  // autosave or the new one, whole.
  std::error_code ec;
  std::filesystem::create_directories(options_.motions_dir, ec);
  const auto written = write_file_atomically(autosave_path(), text);
  std::lock_guard<std::mutex> l(mutex_);
  if (!written) {
    autosave_failed_ = Clock::now();
    const std::string why = "autosave failed: " + written.error().message;
    session_.report_error(why);
    return make_error(ErrorCode::kDataLoss, "the edit is made but not on disk: " + why);
  }
  autosaved_revision_ = revision;
  if (autosave_failed_) {
    autosave_failed_.reset();
    // The disk is back: the failure no longer holds.
    if (session_.last_error().rfind("autosave failed", 0) == 0) session_.report_error("");
  }
  return {};
}

// ---- playback and edits: the session's, under the lock -----------------------------------------

Result<void> Editor::play(std::optional<double> speed, std::optional<bool> loop) {
  std::lock_guard<std::mutex> l(mutex_);
  return session_.play(now_locked(), speed, loop);
}

void Editor::pause() {
  std::lock_guard<std::mutex> l(mutex_);
  session_.pause();
}

Result<void> Editor::seek(double t) {
  std::lock_guard<std::mutex> l(mutex_);
  return session_.seek(t);
}

Result<void> Editor::send_once() {
  std::lock_guard<std::mutex> l(mutex_);
  return session_.send_once();
}

Result<std::size_t> Editor::insert_keyframe(std::optional<double> t,
                                            std::optional<std::vector<double>> position) {
  std::lock_guard<std::mutex> l(mutex_);
  auto r = session_.insert_keyframe(t, std::move(position));
  flush_locked();
  return r;
}

Result<std::size_t> Editor::move_keyframe(std::size_t index, double t) {
  std::lock_guard<std::mutex> l(mutex_);
  auto r = session_.move_keyframe(index, t);
  flush_locked();
  return r;
}

Result<void> Editor::delete_keyframe(std::size_t index) {
  std::lock_guard<std::mutex> l(mutex_);
  auto r = session_.delete_keyframe(index);
  flush_locked();
  return r;
}

Result<void> Editor::delete_keyframes(const std::vector<std::size_t>& indices) {
  std::lock_guard<std::mutex> l(mutex_);
  auto r = session_.delete_keyframes(indices);
  flush_locked();
  return r;
}

Result<std::vector<std::size_t>> Editor::move_keyframes(const std::vector<std::size_t>& indices,
                                                        double shift) {
  std::lock_guard<std::mutex> l(mutex_);
  auto r = session_.move_keyframes(indices, shift);
  flush_locked();
  return r;
}

Result<void> Editor::mirror_keyframe(std::size_t index) {
  std::lock_guard<std::mutex> l(mutex_);
  auto r = session_.mirror_keyframe(index);
  flush_locked();
  return r;
}

Result<std::vector<std::size_t>> Editor::write_keyframes(std::vector<motion::Keyframe> keyframes) {
  std::lock_guard<std::mutex> l(mutex_);
  auto r = session_.write_keyframes(std::move(keyframes));
  flush_locked();
  return r;
}

Result<void> Editor::set_interpolation(motion::Interpolation interpolation) {
  std::lock_guard<std::mutex> l(mutex_);
  auto r = session_.set_interpolation(interpolation);
  flush_locked();
  return r;
}

Result<void> Editor::set_joints(const std::vector<std::pair<std::string, double>>& values) {
  std::lock_guard<std::mutex> l(mutex_);
  auto r = session_.set_joints(values);
  flush_locked();
  return r;
}

Result<void> Editor::undo(bool redo) {
  std::lock_guard<std::mutex> l(mutex_);
  auto r = session_.undo(redo);
  flush_locked();
  return r;
}

// ---- teaching ----------------------------------------------------------------------------------

Result<void> Editor::pedal(bool pressed, std::optional<std::uint64_t> episode) {
  {
    std::lock_guard<std::mutex> l(mutex_);
    if (pressed && episode) {
      // Refused before anything is published: our own pedal coming back through the bus would
      // otherwise start teaching the episode the page did not show.
      if (auto why = session_.pedal_refusal(*episode); !why.empty())
        return make_error(ErrorCode::kFailedPrecondition, why);
    }
    session_.pedal(pressed, "tbt-editor", now_locked());
    flush_locked();
  }
  tmsg::Pedal_ p;
  p.header().stamp(dds::stamp_now());
  p.pressed(pressed);
  p.source("tbt-editor");
  // Others (recorder, page) see it; our own reader ignores a repeat. Written outside the lock:
  // that reader gets the sample inside write(), and while it takes a board's pedal it holds its
  // own mutex and waits for ours.
  pedal_writer_->write(p);
  return {};
}

Result<void> Editor::set_compliant(const std::vector<std::string>& joints) {
  std::lock_guard<std::mutex> l(mutex_);
  return session_.set_compliant(joints);
}

Result<void> Editor::touch(int sensor, double force, double duration) {
  if (sensor < 0 || static_cast<std::size_t>(sensor) >= robot_.sensor_count()) {
    return make_error(ErrorCode::kOutOfRange, "sensor " + std::to_string(sensor) +
                                                  " does not exist (0.." +
                                                  std::to_string(robot_.sensor_count() - 1) + ")");
  }
  // Force 0 lifts the finger pressing there (the page holds a press by renewing it, then lifts).
  if (!(std::isfinite(force) && force >= 0.0 && force <= 50.0))
    return make_error(ErrorCode::kInvalidArgument, "'force' must be in [0, 50] N (0 lifts)");
  if (force > 0.0 && !(std::isfinite(duration) && duration > 0.0 && duration <= 10.0)) {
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

// The touch as the interpreter read it (pressed sensors, strongest first), so the page can show
// where the finger actually landed: a press on a neighbouring patch means that patch's.
json Editor::touch_json(std::span<const float> t) const {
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

// Every interpretation goes to the session (a final one with a meaning is applied at the paused
// instant) and to the page.
void Editor::on_interpretation(const tmsg::Interpretation_& i) {
  session::Interpretation x;
  x.episode = i.episode_id();
  x.final = i.is_final();
  // Final with a reason: too long, the robot fell or moved: no meaning. Live with "released":
  // every sensor let go, the final unless the touch resumes (applied at once as a preview).
  x.aborted = i.is_final() && !i.end_reason().empty();
  x.released = !i.is_final() && i.end_reason() == topics::kReleasedReason;
  x.change.assign(i.change().begin(), i.change().end());
  x.touch = i.touch();
  // Some of it inferred (a derived part or a split guess, no push guess): worth telling the
  // interpreter whether it stood (interp::inferred, on the wire's roles).
  x.inferred =
      i.guessed_sensors().empty() && std::ranges::any_of(i.example_roles(), [](std::uint8_t r) {
        return r == tbt_msgs::msg::EXAMPLE_ROLE_PART || r == tbt_msgs::msg::EXAMPLE_ROLE_SPLIT;
      });
  {
    std::lock_guard<std::mutex> l(mutex_);
    session_.on_interpretation(x, now_locked());
    flush_locked();
  }
  if (!events_.has_subscribers()) return;
  // What each example is to the answer, and the sensors the push prior guessed for: a peer's
  // roles that do not pair with its ids, or values no version defines, read as "unknown"; a
  // guessed sensor the robot lacks is left out.
  static constexpr const char* kRoles[] = {"taught", "part", "split"};
  json roles = json::array();
  const bool paired = i.example_roles().size() == i.example_ids().size();
  for (std::size_t k = 0; k < i.example_ids().size(); ++k) {
    const std::uint8_t r = paired ? i.example_roles()[k] : 0xff;
    roles.push_back(r < std::size(kRoles) ? kRoles[r] : "unknown");
  }
  json guessed = json::array();
  for (const std::uint16_t s : i.guessed_sensors()) {
    if (s < robot_.sensor_count() && guessed.size() < robot_.sensor_count()) {
      guessed.push_back({{"sensor", s}, {"name", robot_.sensors()[s].name}});
    }
  }
  json j{{"episode", i.episode_id()},      {"final", i.is_final()},
         {"touch", touch_json(x.touch)},   {"change", vector_json(x.change)},
         {"example_ids", i.example_ids()}, {"weights", vector_json(i.weights())},
         {"example_roles", roles},         {"guessed", guessed},
         {"end_reason", i.end_reason()}};
  // Text from the bus may hold any bytes: invalid UTF-8 is replaced, never thrown.
  events_.publish("interpretation", to_text(j));
}

// A pedal from the bus makes joints compliant and teaches: a sample whose source is not a short
// printable name (UTF-8, no control characters, at most 64 bytes) is broken or forged and is
// refused whole, counted, never half-applied with its name replaced.
void Editor::on_pedal(bool pressed, const std::string& source) {
  std::lock_guard<std::mutex> l(mutex_);
  constexpr std::size_t kMaxSource = 64;
  const bool printable = source.size() <= kMaxSource && is_valid_utf8(source) &&
                         std::none_of(source.begin(), source.end(), [](char c) {
                           return static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
                         });
  if (!printable) {
    ++refused_pedals_;
    const std::string shown = to_valid_utf8(source.substr(0, kMaxSource));
    session_.report_error("refused a pedal sample from '" + shown +
                          (source.size() > kMaxSource ? "…" : "") +
                          "': its source is not a printable name of at most 64 bytes of UTF-8");
    flush_locked();
    return;
  }
  session_.pedal(pressed, source, now_locked());
  flush_locked();
}

void Editor::on_example(const tmsg::TeachingExample_& e) {
  std::lock_guard<std::mutex> l(mutex_);
  if (e.id() == 0 || e.state() > tbt_msgs::msg::EXAMPLE_DELETED) return;  // not an example
  const bool fresh = examples_.find(e.id()) == examples_.end();
  examples_[e.id()] = e;
  while (examples_.size() > kExamplesKept) examples_.erase(examples_.begin());
  // Text from the bus (user, motion) may hold any bytes: invalid UTF-8 is replaced, never thrown.
  events_.publish("example", to_text(example_json(e)));
  // An edit acknowledged: the example republished with the state asked for.
  for (auto& p : edits_) {
    if (p->id == e.id() && p->state == e.state()) p->acked = true;
  }
  edit_acked_.notify_all();
  // Examples are history (transient local): only new ones, for a pending teach request, count as
  // taught (an example republished after an edit or an interpreter restart is not taught again).
  if (!fresh || e.state() != tbt_msgs::msg::EXAMPLE_ACTIVE) return;
  if (session_.on_example(e.episode_id(), e.id(), now_locked())) flush_locked();
}

std::string Editor::user_locked() const {
  return options_.user.empty() ? interpreter_user_ : options_.user;
}

namespace {
// An example whose shown change is what the robot answered before it (within a microradian) and
// moves something: an accepted response (the interpreter's accept_inferred), or a teaching that
// showed exactly that. (A pedal released on an untaught touch without moving a joint shows
// nothing where nothing was answered: not an accepted response.)
bool accepted(const tmsg::TeachingExample_& e) {
  const auto& shown = e.shown_change();
  const auto& before = e.prediction_before();
  if (shown.size() != before.size()) return false;
  bool moves = false;
  for (std::size_t k = 0; k < shown.size(); ++k) {
    if (!(std::abs(shown[k] - before[k]) <= 1e-6)) return false;
    moves = moves || std::abs(shown[k]) > 1e-6;
  }
  return moves;
}
}  // namespace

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
          {"change", largest(e.shown_change(), 0.05)},
          {"accepted", accepted(e)}};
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

// The robot's topics are listened to from one writer each, the first still speaking: a second
// robot, a replay or a hostile peer on the bus is counted and named, never blended in (its
// joint_states would keep a lost robot "up" and feed the posture the page shows and teaches).
bool Editor::from_robot(dds::SourceSelector& selector,
                        const eprosima::fastdds::dds::SampleInfo& info, const char* topic) {
  return from_source(selector, info, topic, ignored_robot_samples_, "second_robot_source",
                     last_ignored_report_);
}

// The CoG estimate is the interpreter's, listened to the same way: a second estimator (another
// interpreter, a replay) would draw its CoG under this robot.
bool Editor::from_cog_source(const eprosima::fastdds::dds::SampleInfo& info) {
  return from_source(cog_source_, info, "cog_state", ignored_cog_samples_, "second_cog_source",
                     last_cog_ignored_report_);
}

bool Editor::from_source(dds::SourceSelector& selector,
                         const eprosima::fastdds::dds::SampleInfo& info, const char* topic,
                         std::uint64_t& ignored, const char* key, Clock::time_point& last_report) {
  std::lock_guard<std::mutex> l(mutex_);
  const auto verdict = selector.offer(dds::writer_of(info), Clock::now());
  if (verdict != dds::SourceSelector::Verdict::kIgnored) return true;
  ++ignored;
  if (Clock::now() - last_report >= std::chrono::seconds(1)) {
    last_report = Clock::now();
    const std::string what = std::string(topic) + " from a second source, " +
                             dds::describe(*selector.last_ignored()) + ", ignored (listening to " +
                             dds::describe(*selector.current()) + ")";
    diagnostics_->set_value(key, what);
    std::fprintf(stderr, "tbt-editor: %s; %llu samples so far\n", what.c_str(),
                 static_cast<unsigned long long>(ignored));
  }
  return false;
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
    if (state_to_motor_[i] >= 0)
      session_.measure(static_cast<std::size_t>(state_to_motor_[i]), s.position()[i]);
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

void Editor::on_cog_state(const tmsg::CogState_& m) {
  auto why = robot_io::check_cog_state(m);
  // The simulator's truth (frame "world", rt/tbt/sim/cog_truth) is never drawn: a real robot
  // has none, and the page would show what no robot can know.
  if (!why && m.header().frame_id() != robot_io::kOdomFrame) {
    why = "header.frame_id: '" + m.header().frame_id() + "', not the estimate's '" +
          robot_io::kOdomFrame + "'";
  }
  std::lock_guard<std::mutex> l(mutex_);
  const auto now = Clock::now();
  if (why) {
    // Counted on diagnostics and in the state, said at most once a second; never shown.
    ++refused_cog_states_;
    diagnostics_->set_value("refused_cog_states", std::to_string(refused_cog_states_));
    if (now - last_cog_report_ >= std::chrono::seconds(1)) {
      last_cog_report_ = now;
      const std::string what = "refused a cog_state sample: " + to_valid_utf8(*why);
      diagnostics_->set_value("cog_state_refused", what);
      std::fprintf(stderr, "tbt-editor: %s; %llu so far\n", what.c_str(),
                   static_cast<unsigned long long>(refused_cog_states_));
    }
    return;
  }
  cog_ = m;
  cog_received_ = now;
  cog_sent_ = false;
  cog_worst_ = std::max(cog_worst_, m.state());
}

namespace {
const char* cog_state_name(std::uint8_t code) {
  switch (code) {
    case tbt_msgs::msg::COG_BALANCED:
      return "balanced";
    case tbt_msgs::msg::COG_OFF_BALANCE:
      return "off_balance";
    case tbt_msgs::msg::COG_FALLING:
      return "falling";
    default:
      return "unknown";
  }
}
// To 0.1 mm (or 0.1 mm/s): the page draws millimetres; 64 support points stay short.
double tenth_mm(double v) {
  return std::round(v * 1e4) / 1e4;
}
}  // namespace

json Editor::cog_json_locked(Clock::time_point now, bool worst) const {
  if (!cog_ || now - cog_received_ > kCogTimeout) return json();
  const tmsg::CogState_& m = *cog_;
  json support = json::array();
  for (const auto& p : m.support()) support.push_back({tenth_mm(p.x()), tenth_mm(p.y())});
  json j = {{"frame", m.header().frame_id()},
            {"stamp", dds::to_seconds(m.header().stamp())},
            {"age", std::chrono::duration<double>(now - cog_received_).count()},
            {"position",
             {tenth_mm(m.position().x()), tenth_mm(m.position().y()), tenth_mm(m.position().z())}},
            {"velocity",
             {tenth_mm(m.velocity().x()), tenth_mm(m.velocity().y()), tenth_mm(m.velocity().z())}},
            {"capture_point", {tenth_mm(m.capture_point().x()), tenth_mm(m.capture_point().y())}},
            {"support", support},
            {"support_margin", tenth_mm(m.support_margin())},
            {"capture_margin", tenth_mm(m.capture_margin())},
            {"state", cog_state_name(m.state())}};
  if (worst) j["worst_state"] = cog_state_name(std::max(cog_worst_, m.state()));
  return j;
}

json Editor::base_pose_locked(Clock::time_point now) const {
  if (!imu_orientation_ || now - last_imu_ > kRobotTimeout) return json();
  if (!session_.all_measured()) return json();
  const auto poses = robot_.forward_kinematics(session_.measured());  // root frame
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
    if (auto r = session_.begin_stand_up(); !r) return r;
  }
  // Only the simulator can be reset; a real robot is stood up by hand. The reset must be applied
  // before the posture is sent, or it would undo the posture: acknowledged first.
  if (auto r = control_simulator(tbt_msgs::msg::SIM_RESET, "reset", "stand the robot up by hand");
      !r) {
    return r;
  }
  std::lock_guard<std::mutex> l(mutex_);
  session_.robot_was_reset();
  return {};
}

Result<void> Editor::hold(bool held) {
  return held ? control_simulator(tbt_msgs::msg::SIM_HOLD, "hold", "hold the robot by hand")
              : control_simulator(tbt_msgs::msg::SIM_RELEASE, "release", "let go of it by hand");
}

Result<void> Editor::control_simulator(std::uint8_t command, const char* what,
                                       const char* otherwise) {
  if (!control_writer_->wait_for_matched(1, std::chrono::seconds(2))) {
    return make_error(ErrorCode::kFailedPrecondition,
                      std::string("no simulator subscribes to rt/tbt/sim/control: ") + otherwise);
  }
  tmsg::SimControl_ c;  // a reset's base pose all zero: tbt-sim's upright standing pose
  c.header().stamp(dds::stamp_now());
  c.command(command);
  // Reliable: the simulator's acknowledgement, bounded.
  if (!control_writer_->write(c) ||
      control_writer_->raw()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0)) !=
          eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
    return make_error(ErrorCode::kDeadlineExceeded,
                      std::string("the simulator did not acknowledge the ") + what);
  }
  return {};
}

void Editor::on_diagnostics(const tmsg::Diagnostics_& d, const dds::ParticipantKey& from) {
  std::lock_guard<std::mutex> l(mutex_);
  const auto now = Clock::now();
  // Peers are known by the roles they announce, not by process names.
  if (dds::has_role(d, dds::role::kInterpreter)) {
    interpreter_seen_ = now;
    if (d.pid() != interpreter_pid_ || d.host() != interpreter_host_) {
      // Another process (a restart): what the last one said about its skin no longer holds.
      interpreter_pid_ = d.pid();
      interpreter_host_ = d.host();
      interpreter_skin_.clear();
    }
    // Text from the bus may hold any bytes: made valid UTF-8 here, before it reaches the page.
    for (const auto& kv : d.values()) {
      if (kv.key() == "user") interpreter_user_ = to_valid_utf8(kv.value());
      if (kv.key() == "config") interpreter_config_ = to_valid_utf8(kv.value());
      if (kv.key() == "skin") interpreter_skin_ = to_valid_utf8(kv.value());
    }
    // Whose counters these are is known now: loaded before the health says the interpreter is
    // up, so a client that waits for it never sees them jump.
    load_counters_locked();
  } else if (dds::has_role(d, dds::role::kRobot)) {
    simulator_seen_ = now;
    if (dds::has_role(d, dds::role::kSimulator)) simulator_key_ = from;
    robot_source_ = to_valid_utf8(d.process());
    // An error the robot reports (the simulator's physics diverged, a board fault) is shown as
    // the robot's, so the page does not call a robot healthy that publishes nothing sound.
    robot_error_ = d.level() == tbt_msgs::msg::DIAG_ERROR ? to_valid_utf8(d.message()) : "";
    bool running = false;
    double rtf = std::numeric_limits<double>::quiet_NaN();
    for (const auto& kv : d.values()) {
      if (kv.key() == "fallen") robot_fallen_ = kv.value() == "yes";
      if (kv.key() == "held") robot_held_ = kv.value() == "yes";
      if (kv.key() == "mode") running = kv.value() == "running";
      if (kv.key() == "real_time_factor") rtf = parse_real_time_factor(kv.value());
    }
    if (dds::has_role(d, dds::role::kSimulator)) {
      simulator_rtf_ = running ? rtf : std::numeric_limits<double>::quiet_NaN();
    }
  }
}

// ---- the loop
// ------------------------------------------------------------------------------------

void Editor::send_command_locked(const session::Command& command) {
  tmsg::JointCommand_ c;
  c.header().stamp(dds::stamp_now());
  c.name(session_.motion().joint_names());
  c.position(command.position);
  c.motion_time(command.motion_time);
  c.playback_rate(command.playback_rate);
  if (!command.max_velocity.empty()) c.max_velocity(command.max_velocity);
  if (!command.compliant.empty()) {
    std::vector<uint8_t> modes(command.compliant.size(), tbt_msgs::msg::JOINT_MODE_POSITION);
    for (std::size_t j = 0; j < modes.size(); ++j) {
      if (command.compliant[j]) modes[j] = tbt_msgs::msg::JOINT_MODE_COMPLIANT;
    }
    c.mode(modes);
  }
  command_writer_->write(c);
}

void Editor::run() {
  // The control loop is the robot's clock: on a busy machine an ordinary thread is woken late by
  // a scheduler slice (4 ms median under stress-ng, tbt_playback_bench). A real-time priority
  // where the process may take one (root, CAP_SYS_NICE, an rtprio limit); said either way.
  {
    sched_param sp{};
    sp.sched_priority = kControlPriority;
    const int r = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    std::lock_guard<std::mutex> l(mutex_);
    control_priority_ = r == 0 ? "SCHED_FIFO " + std::to_string(kControlPriority)
                               : std::string("normal (") + std::strerror(r) + ")";
    std::fprintf(stderr, "tbt-editor: control loop at %s priority\n", control_priority_.c_str());
  }
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / options_.rate_hz));
  auto next = Clock::now();
  std::uint64_t ticks = 0;
  json last_health;
  bool simulator_seen = false;  // a real robot runs without one: not "lost" before it was seen
  const auto events_every =
      std::max<std::uint64_t>(1, static_cast<std::uint64_t>(options_.rate_hz / 20.0));
  while (!dds::ShutdownSignal::requested()) {
    next += period;
    {
      std::lock_guard<std::mutex> l(mutex_);
      const auto now = Clock::now();
      if (auto command = session_.tick(now_locked())) send_command_locked(*command);
      flush_locked();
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
        // The console says when a process comes or goes, not every change of the numbers in
        // the health (the simulator's real-time factor changes each second).
        const bool sim_up = health["simulator"].get<bool>();
        if (!last_health.is_null() && (health["robot"] != last_health["robot"] ||
                                       health["simulator"] != last_health["simulator"] ||
                                       health["interpreter"] != last_health["interpreter"])) {
          std::fprintf(stderr, "tbt-editor: robot %s, simulator %s, interpreter %s\n",
                       health["robot"].get<bool>() ? "up" : "LOST",
                       sim_up ? "up" : (simulator_seen ? "lost" : "not seen"),
                       health["interpreter"].get<bool>() ? "up" : "LOST");
        }
        simulator_seen = simulator_seen || sim_up;
        diagnostics_->set(health["robot"].get<bool>() && health["interpreter"].get<bool>()
                              ? tbt_msgs::msg::DIAG_OK
                              : tbt_msgs::msg::DIAG_WARN,
                          std::string("robot ") + (health["robot"].get<bool>() ? "up" : "lost") +
                              ", interpreter " +
                              (health["interpreter"].get<bool>() ? "up" : "lost"));
        events_.publish("health", to_text(health));
        last_health = health;
      }
      // Live streams for the page at ~20 Hz: the robot's joints and the skin (peak since the
      // last event, so a short touch is not missed between two events).
      if (ticks % events_every == 0 && events_.has_subscribers()) {
        events_.publish("state", to_text(state_locked()));
        if (last_joint_states_ != Clock::time_point{}) {
          json joints{{"position", vector_json(session_.measured())}};  // robot motor order
          if (json base = base_pose_locked(now); !base.is_null()) joints["base"] = std::move(base);
          events_.publish("joints", to_text(joints));
        }
        // The CoG estimate (100 Hz from the interpreter): the latest, when a new one came, with
        // the most severe state since the last event (a fall flagged for 30 ms is not missed).
        if (!cog_sent_) {
          if (json cog = cog_json_locked(now, true); !cog.is_null())
            events_.publish("cog", to_text(cog));
        }
        json p = json::array();
        for (float x : tactile_peak_) p.push_back(std::round(x * 1000.0F) / 1000.0F);
        events_.publish("tactile", to_text({{"pressure", p}}));
        std::fill(tactile_peak_.begin(), tactile_peak_.end(), 0.0F);
      }
      if (ticks % events_every == 0) {  // with or without a page: a later one starts afresh
        cog_sent_ = true;
        cog_worst_ = 0;
      }
    }
    (void)autosave_if_due(false);                 // a failure is in last_error; requests answer it
    if (ticks % 50 == 0) save_counters_if_due();  // once a second at most
    diagnostics_->publish_if_due();
    std::this_thread::sleep_until(next);
    // Late by a period or more (a stall, a busy machine): skip the ticks missed rather than
    // send them in a burst; the playhead is on the clock (Session::tick), so the motion itself
    // neither slows nor hurries.
    if (const auto late = Clock::now() - next; late >= period) {
      const auto missed = late / period;
      next += missed * period;
      std::lock_guard<std::mutex> l(mutex_);
      skipped_ticks_ += static_cast<std::uint64_t>(missed);
    }
  }
  save_counters_if_due();  // what changed in the last second
  events_.close();
}

void Editor::publish_state_locked() {
  tmsg::EditorState_ s;
  s.header().stamp(dds::stamp_now());
  const session::Mode mode = session_.mode();
  s.playhead(session_.playhead());
  s.mode(mode == session::Mode::kTeach ? tbt_msgs::msg::EDITOR_TEACH
         : (mode == session::Mode::kPlay || mode == session::Mode::kSoftStart)
             ? tbt_msgs::msg::EDITOR_PLAY
             : tbt_msgs::msg::EDITOR_PAUSE);
  auto k = session_.motion().find_keyframe(session_.playhead());
  s.selected_keyframe(k ? static_cast<int32_t>(*k) : -1);
  s.motion(session_.motion().name());
  s.user(user_locked());
  state_writer_->write(s);
}

void Editor::publish_motion_locked() {
  tmsg::Motion_ m;
  m.header().stamp(dds::stamp_now());
  const motion::Motion& motion = session_.motion();
  m.name(motion.name());
  m.revision(session_.revision());
  m.joint_names(motion.joint_names());
  for (const auto& k : motion.keyframes()) {
    tmsg::Keyframe_ kf;
    kf.time(k.time);
    kf.position(k.position);
    kf.mask(k.mask);
    m.keyframes().push_back(std::move(kf));
  }
  motion_writer_->write(m);
}

}  // namespace tbt::editor
