// tbt-editor (first slice, issue 4): owns the motion being developed, plays it by publishing
// rt/tbt/joint_command at a steady rate, and serves its control API (HTTP + JSON, loopback by
// default). Still to come with issue 4: applying interpretations at the paused instant, the pedal
// and teaching, undo over the API, the event stream, soft start.

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "tbt/cli/args.hpp"
#include "tbt/dds/diagnostics.hpp"
#include "tbt/dds/participant.hpp"
#include "tbt/dds/shutdown.hpp"
#include "tbt/dds/time.hpp"
#include "tbt/motion/motion.hpp"
#include "tbt/robot/description.hpp"

// Last: it pulls in <resolv.h>, whose `_res` macro breaks Eigen headers included after it.
#include <httplib.h>

namespace {

namespace tmsg = tbt_msgs::msg::dds_;
using json = nlohmann::json;
using tbt::dds::ShutdownSignal;
using Clock = std::chrono::steady_clock;

constexpr const char* kUsage =
    "usage: tbt-editor [--robot DIR] [--domain N] [--profiles FILE] [--motion FILE]\n"
    "                  [--http-host ADDR] [--http-port PORT] [--rate HZ]\n"
    "  --http-host ADDR  where the control API listens (default 127.0.0.1: this machine only)\n"
    "  --http-port PORT  default 8080; 0 picks a free port (printed on start)\n"
    "  --rate HZ         joint_command rate while playing (default 50)\n";

class Editor {
 public:
  Editor(const tbt::robot::Description& robot, tbt::dds::Participant& participant, double rate)
      : robot_(robot), participant_(participant), period_(1.0 / rate), motion_(empty_motion()) {}

  tbt::Result<void> start() {
    auto w = participant_.make_writer(tbt::topics::kJointCommand);
    auto s = participant_.make_writer(tbt::topics::kEditorState);
    auto m = participant_.make_writer(tbt::topics::kMotion);
    auto d = tbt::dds::DiagnosticsPublisher::create(participant_, "tbt-editor");
    if (!w || !s || !m || !d) return tbt::make_error("cannot create the editor's writers");
    command_writer_ = std::move(*w);
    auto t = participant_.make_writer(tbt::topics::kTeach);
    if (!t) return std::unexpected(t.error());
    teach_writer_ = std::move(*t);
    auto ir = participant_.make_reader(tbt::topics::kInterpretation,
                                       [this](const tmsg::Interpretation_& i, const auto&) {
                                         if (i.is_final()) on_final_interpretation(i);
                                       });
    auto pr = participant_.make_reader(tbt::topics::kPedal, [this](const tmsg::Pedal_& p, const auto&) {
      on_pedal(p.pressed());
    });
    if (!ir || !pr) return tbt::make_error("cannot subscribe to interpretations and the pedal");
    interpretation_reader_ = std::move(*ir);
    pedal_reader_ = std::move(*pr);
    state_writer_ = std::move(*s);
    motion_writer_ = std::move(*m);
    diagnostics_ = std::move(*d);
    publish_motion();
    return {};
  }

  tbt::motion::Motion empty_motion() const {
    std::vector<std::string> names;
    for (std::size_t k = 0; k < robot_.motor_count(); ++k) names.push_back(robot_.motor_joint(k).name);
    return tbt::motion::Motion("untitled", names);
  }

  // Replaces the motion; its joints must all be joints of this robot.
  tbt::Result<void> set_motion(tbt::motion::Motion motion) {
    for (const auto& name : motion.joint_names()) {
      if (!robot_.motor_index(name)) {
        return tbt::make_error("joint '" + name + "' of the motion is not a joint of robot '" + robot_.name() + "'");
      }
    }
    std::lock_guard<std::mutex> l(mutex_);
    motion_ = std::move(motion);
    playhead_ = 0.0;
    playing_ = false;
    ++revision_;
    publish_motion_locked();
    return {};
  }

  json state() {
    std::lock_guard<std::mutex> l(mutex_);
    return {{"playhead", playhead_},
            {"mode", playing_ ? "play" : teaching_ ? "teach" : "pause"},
            {"touches", touches_},
            {"taught", taught_},
            {"loop", loop_},
            {"speed", speed_},
            {"motion", motion_.name()},
            {"duration", motion_.duration()},
            {"keyframes", motion_.keyframes().size()},
            {"revision", revision_}};
  }

  std::string motion_json() {
    std::lock_guard<std::mutex> l(mutex_);
    return motion_.to_json_text();
  }

  tbt::Result<void> play(std::optional<double> speed, std::optional<bool> loop) {
    std::lock_guard<std::mutex> l(mutex_);
    if (motion_.keyframes().empty()) return tbt::make_error("the motion has no keyframes to play");
    if (speed) {
      if (!(*speed > 0.0 && *speed <= 10.0)) return tbt::make_error("speed must be in (0, 10]");
      speed_ = *speed;
    }
    if (loop) loop_ = *loop;
    if (playhead_ >= motion_.duration() && !loop_) playhead_ = 0.0;
    playing_ = true;
    return {};
  }

  void pause() {
    std::lock_guard<std::mutex> l(mutex_);
    playing_ = false;
    send_once_ = true;  // hold the paused posture
  }

  tbt::Result<void> seek(double t) {
    std::lock_guard<std::mutex> l(mutex_);
    if (!std::isfinite(t) || t < 0.0) return tbt::make_error("time must be a finite number >= 0");
    playhead_ = std::min(t, motion_.duration());
    send_once_ = true;
    return {};
  }

  tbt::Result<std::size_t> insert_keyframe(double t, std::vector<double> position) {
    std::lock_guard<std::mutex> l(mutex_);
    auto r = motion_.insert_keyframe({t, std::move(position), {}});
    if (!r) return std::unexpected(r.error());
    ++revision_;
    publish_motion_locked();
    return *r;
  }

  // Sliders: sets joints of the posture at the playhead (in a keyframe there, created if none).
  // While teaching (pedal held) this is how the teacher shows the intended posture.
  tbt::Result<void> set_joints(const std::vector<std::pair<std::string, double>>& values) {
    std::lock_guard<std::mutex> l(mutex_);
    if (playing_) return tbt::make_error("pause before editing the posture");
    std::vector<tbt::motion::JointValue> jv;
    for (const auto& [name, v] : values) {
      auto it = std::find(motion_.joint_names().begin(), motion_.joint_names().end(), name);
      if (it == motion_.joint_names().end()) return tbt::make_error("joint '" + name + "' is not in the motion");
      jv.push_back({static_cast<std::size_t>(it - motion_.joint_names().begin()), v});
    }
    auto r = edit_at_playhead_locked(jv);
    if (!r) return r;
    send_once_ = true;
    return {};
  }

  // Undo/redo of the motion's edits (the keyframe the interpretation created included).
  tbt::Result<void> undo(bool redo) {
    std::lock_guard<std::mutex> l(mutex_);
    if (playing_) return tbt::make_error("pause before undoing");
    if (!(redo ? motion_.redo() : motion_.undo())) return tbt::make_error(redo ? "nothing to redo" : "nothing to undo");
    ++revision_;
    publish_motion_locked();
    send_once_ = true;
    return {};
  }

  // The playback loop: a steady rate, paced on the clock, until shutdown.
  void run() {
    auto next = Clock::now();
    int ticks = 0;
    while (!ShutdownSignal::requested()) {
      next += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period_));
      {
        std::lock_guard<std::mutex> l(mutex_);
        if (playing_) {
          playhead_ += period_ * speed_;
          if (playhead_ >= motion_.duration()) {
            if (loop_ && motion_.duration() > 0.0) {
              playhead_ = std::fmod(playhead_, motion_.duration());
            } else {
              playhead_ = motion_.duration();
              playing_ = false;
            }
          }
          send_posture_locked();
        } else if (send_once_) {
          send_posture_locked();
        }
        send_once_ = false;
        if (++ticks % 5 == 0) publish_state_locked();
      }
      diagnostics_->publish_if_due();
      std::this_thread::sleep_until(next);
      if (Clock::now() - next > std::chrono::milliseconds(200)) next = Clock::now();
    }
  }

 private:
  // Writes `values` into the keyframe at the playhead, inserting one (at the interpolated posture)
  // when there is none: one undoable edit either way.
  tbt::Result<void> edit_at_playhead_locked(const std::vector<tbt::motion::JointValue>& values) {
    if (auto k = motion_.find_keyframe(playhead_)) {
      auto r = motion_.set_joints(*k, values);
      if (!r) return r;
    } else {
      auto base = motion_.posture_at(playhead_, motion_.interpolation());
      std::vector<double> p = base ? *base : std::vector<double>(motion_.joint_count(), 0.0);
      for (const auto& v : values) p[v.joint] = v.value;
      auto r = motion_.insert_keyframe({playhead_, p, {}});
      if (!r) return std::unexpected(r.error());
    }
    ++revision_;
    publish_motion_locked();
    return {};
  }

  // At the paused instant, the interpreter's final interpretation is applied to the posture there.
  void on_final_interpretation(const tmsg::Interpretation_& i) {
    std::lock_guard<std::mutex> l(mutex_);
    ++touches_;
    last_episode_ = i.episode_id();
    if (playing_ || teaching_) return;
    auto base = motion_.posture_at(playhead_, motion_.interpolation());
    base_ = base ? *base : std::vector<double>(motion_.joint_count(), 0.0);
    applied_ = false;
    std::vector<tbt::motion::JointValue> values;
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
    }
  }

  // Pedal pressed: the change just applied is undone and the sliders take over. Released: the
  // shown change (the posture now minus the one before the interpretation) is taught.
  void on_pedal(bool pressed) {
    std::lock_guard<std::mutex> l(mutex_);
    if (pressed == teaching_ || playing_) return;
    if (pressed) {
      if (last_episode_ == 0) return;  // nothing was touched: nothing to teach
      if (applied_) motion_.undo();
      applied_ = false;
      ++revision_;
      publish_motion_locked();
      auto base = motion_.posture_at(playhead_, motion_.interpolation());
      base_ = base ? *base : std::vector<double>(motion_.joint_count(), 0.0);
      teach_episode_ = last_episode_;
      teaching_ = true;
      send_once_ = true;
      return;
    }
    teaching_ = false;
    auto now = motion_.posture_at(playhead_, motion_.interpolation());
    if (!now) return;
    tmsg::TeachRequest_ r;
    r.header().stamp(tbt::dds::stamp_now());
    r.episode_id(teach_episode_);
    std::vector<double> shown(robot_.motor_count(), 0.0);
    for (std::size_t j = 0; j < motion_.joint_count(); ++j) {
      if (auto m = robot_.motor_index(motion_.joint_names()[j])) shown[*m] = (*now)[j] - base_[j];
    }
    r.shown_change(shown);
    r.motion(motion_.name());
    auto k = motion_.find_keyframe(playhead_);
    r.keyframe(k ? static_cast<int32_t>(*k) : -1);
    teach_writer_->write(r);
    ++taught_;
  }

  void send_posture_locked() {
    auto posture = motion_.posture_at(playhead_, motion_.interpolation());
    if (!posture) return;
    tmsg::JointCommand_ c;
    c.header().stamp(tbt::dds::stamp_now());
    c.name(motion_.joint_names());
    c.position(*posture);
    command_writer_->write(c);
  }

  void publish_state_locked() {
    tmsg::EditorState_ s;
    s.header().stamp(tbt::dds::stamp_now());
    s.playhead(playhead_);
    s.mode(playing_ ? tbt_msgs::msg::EDITOR_PLAY : tbt_msgs::msg::EDITOR_PAUSE);
    s.selected_keyframe(-1);
    s.motion(motion_.name());
    state_writer_->write(s);
  }

  void publish_motion() {
    std::lock_guard<std::mutex> l(mutex_);
    publish_motion_locked();
  }

  void publish_motion_locked() {
    tmsg::Motion_ m;
    m.header().stamp(tbt::dds::stamp_now());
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

  const tbt::robot::Description& robot_;
  tbt::dds::Participant& participant_;
  double period_;
  std::mutex mutex_;
  tbt::motion::Motion motion_;
  double playhead_ = 0.0;
  double speed_ = 1.0;
  bool playing_ = false;
  bool loop_ = false;
  bool send_once_ = false;
  std::uint32_t revision_ = 0;
  // Teaching loop state.
  std::uint64_t last_episode_ = 0, teach_episode_ = 0;
  std::vector<double> base_;  // posture at the playhead before the last interpretation was applied
  bool applied_ = false;
  bool teaching_ = false;
  std::uint64_t touches_ = 0, taught_ = 0;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kTeach)>>> teach_writer_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kInterpretation)>>>
      interpretation_reader_;
  std::unique_ptr<tbt::dds::Reader<std::remove_cvref_t<decltype(tbt::topics::kPedal)>>> pedal_reader_;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kJointCommand)>>> command_writer_;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kEditorState)>>> state_writer_;
  std::unique_ptr<tbt::dds::Writer<std::remove_cvref_t<decltype(tbt::topics::kMotion)>>> motion_writer_;
  std::unique_ptr<tbt::dds::DiagnosticsPublisher> diagnostics_;
};

// Every API error is a 4xx with a JSON reason.
void reply_error(httplib::Response& res, int status, const std::string& why) {
  res.status = status;
  res.set_content(json{{"error", why}}.dump(), "application/json");
}

json parse_body(const httplib::Request& req, httplib::Response& res, bool& ok) {
  ok = false;
  if (req.body.empty()) return json::object();
  try {
    json j = json::parse(req.body);
    if (!j.is_object()) {
      reply_error(res, 400, "the body must be a JSON object");
      return {};
    }
    ok = true;
    return j;
  } catch (const json::exception& e) {
    reply_error(res, 400, std::string("malformed JSON: ") + e.what());
    return {};
  }
}

void install_api(httplib::Server& server, Editor& editor) {
  auto ok_state = [&editor](httplib::Response& res) { res.set_content(editor.state().dump(), "application/json"); };
  server.Get("/api/state", [ok_state](const httplib::Request&, httplib::Response& res) { ok_state(res); });
  server.Get("/api/motion", [&editor](const httplib::Request&, httplib::Response& res) {
    res.set_content(editor.motion_json(), "application/json");
  });
  server.Put("/api/motion", [&editor, ok_state](const httplib::Request& req, httplib::Response& res) {
    auto m = tbt::motion::Motion::from_json_text(req.body, "request body");
    if (!m) return reply_error(res, 400, m.error().message);
    if (auto r = editor.set_motion(std::move(*m)); !r) return reply_error(res, 422, r.error().message);
    ok_state(res);
  });
  server.Post("/api/play", [&editor, ok_state](const httplib::Request& req, httplib::Response& res) {
    bool ok = true;
    json b = parse_body(req, res, ok);
    if (!req.body.empty() && !ok) return;
    std::optional<double> speed;
    std::optional<bool> loop;
    if (b.contains("speed")) {
      if (!b["speed"].is_number()) return reply_error(res, 400, "'speed' must be a number");
      speed = b["speed"].get<double>();
    }
    if (b.contains("loop")) {
      if (!b["loop"].is_boolean()) return reply_error(res, 400, "'loop' must be true or false");
      loop = b["loop"].get<bool>();
    }
    if (auto r = editor.play(speed, loop); !r) return reply_error(res, 409, r.error().message);
    ok_state(res);
  });
  server.Post("/api/pause", [&editor, ok_state](const httplib::Request&, httplib::Response& res) {
    editor.pause();
    ok_state(res);
  });
  server.Post("/api/seek", [&editor, ok_state](const httplib::Request& req, httplib::Response& res) {
    bool ok = false;
    json b = parse_body(req, res, ok);
    if (!ok) return req.body.empty() ? reply_error(res, 400, "a body {\"time\": seconds} is required") : void();
    if (!b.contains("time")) return reply_error(res, 400, "'time' (seconds) is required");
    if (!b["time"].is_number()) return reply_error(res, 400, "'time' must be a number (seconds)");
    if (auto r = editor.seek(b["time"].get<double>()); !r) return reply_error(res, 400, r.error().message);
    ok_state(res);
  });
  server.Post("/api/joints", [&editor, ok_state](const httplib::Request& req, httplib::Response& res) {
    bool ok = false;
    json b = parse_body(req, res, ok);
    if (!ok) return req.body.empty() ? reply_error(res, 400, "a body {\"joint name\": rad, ...} is required") : void();
    std::vector<std::pair<std::string, double>> values;
    for (const auto& [name, v] : b.items()) {
      if (!v.is_number()) return reply_error(res, 400, "joint '" + name + "': the value must be a number (rad)");
      values.emplace_back(name, v.get<double>());
    }
    if (values.empty()) return reply_error(res, 400, "no joints given");
    if (auto r = editor.set_joints(values); !r) return reply_error(res, 422, r.error().message);
    ok_state(res);
  });
  for (const bool redo : {false, true}) {
    server.Post(redo ? "/api/redo" : "/api/undo", [&editor, ok_state, redo](const httplib::Request&, httplib::Response& res) {
      if (auto r = editor.undo(redo); !r) return reply_error(res, 409, r.error().message);
      ok_state(res);
    });
  }
  server.Post("/api/keyframes", [&editor](const httplib::Request& req, httplib::Response& res) {
    bool ok = false;
    json b = parse_body(req, res, ok);
    if (!ok) return req.body.empty() ? reply_error(res, 400, "a body {\"time\", \"position\"} is required") : void();
    if (!b.contains("time") || !b["time"].is_number()) return reply_error(res, 400, "'time' (seconds) is required");
    if (!b.contains("position") || !b["position"].is_array()) {
      return reply_error(res, 400, "'position' (one angle per joint, rad) is required");
    }
    std::vector<double> position;
    for (const auto& v : b["position"]) {
      if (!v.is_number()) return reply_error(res, 400, "'position' must hold numbers only");
      position.push_back(v.get<double>());
    }
    auto index = editor.insert_keyframe(b["time"].get<double>(), std::move(position));
    if (!index) return reply_error(res, 422, index.error().message);
    res.set_content(json{{"index", *index}}.dump(), "application/json");
  });
}

int fail(const std::string& message) {
  std::fprintf(stderr, "tbt-editor: %s\n", message.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  auto args = tbt::cli::Args::parse(argc, argv, {"robot", "domain", "profiles", "motion", "http-host", "http-port", "rate"},
                                    {"help"});
  if (!args) {
    std::fprintf(stderr, "tbt-editor: %s\n%s", args.error().message.c_str(), kUsage);
    return 2;
  }
  if (args->flag("help")) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  auto port = args->number("http-port", 8080, 0, 65535);
  auto rate = args->number("rate", 50, 1, 1000);
  auto domain = args->number("domain", -1, -1, 232);
  for (const auto* r : {&port, &rate, &domain}) {
    if (!*r) return fail(r->error().message);
  }
  auto robot = tbt::robot::Description::load(args->get("robot", TBT_DEFAULT_ROBOT));
  if (!robot) return fail(robot.error().message);

  ShutdownSignal::install();
  tbt::dds::ParticipantOptions po;
  po.domain_id = static_cast<int>(*domain);
  po.profiles_file = args->get("profiles");
  po.name = "tbt-editor";
  auto participant = tbt::dds::Participant::create(po);
  if (!participant) return fail(participant.error().message);

  Editor editor(*robot, **participant, *rate);
  if (auto s = editor.start(); !s) return fail(s.error().message);
  if (args->has("motion")) {
    auto m = tbt::motion::Motion::load(args->get("motion"));
    if (!m) return fail(m.error().message);
    if (auto r = editor.set_motion(std::move(*m)); !r) return fail(args->get("motion") + ": " + r.error().message);
  }

  httplib::Server server;
  install_api(server, editor);
  const std::string host = args->get("http-host", "127.0.0.1");
  int bound = static_cast<int>(*port);
  if (bound == 0) {
    bound = server.bind_to_any_port(host);
  } else if (!server.bind_to_port(host, bound)) {
    bound = -1;
  }
  if (bound < 0) return fail("cannot listen on " + host + ":" + std::to_string(static_cast<int>(*port)));
  std::thread http([&server] { server.listen_after_bind(); });
  std::fprintf(stderr, "tbt-editor: control API on http://%s:%d/api/state, domain %d\n", host.c_str(), bound,
               (*participant)->domain_id());
  std::fflush(stderr);
  editor.run();
  server.stop();
  http.join();
  std::fprintf(stderr, "tbt-editor: stopped\n");
  return 0;
}
