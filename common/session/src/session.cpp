#include "tbt/session/session.hpp"

#include "tbt/examples/record.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "tbt/interp/refine.hpp"

namespace tbt::session {
namespace {
// Episode ids remembered to tell a stale episode (one seen) from an unknown one.
constexpr std::size_t kEpisodesRemembered = 256;

std::vector<std::string> motor_names(const robot::Description& robot) {
  std::vector<std::string> names;
  for (std::size_t k = 0; k < robot.motor_count(); ++k) names.push_back(robot.motor_joint(k).name);
  return names;
}

// Every value of `position` (the motion's joint order, `motors` its robot motors) within its
// joint's limits: a keyframe is a posture the robot can take.
// `what` names the keyframe in a refusal ("keyframe at 1.5 s: joint ...").
Result<void> within_limits(const robot::Description& robot, const std::vector<std::string>& names,
                           const std::vector<std::size_t>& motors,
                           const std::vector<double>& position, double time,
                           const std::string& what = "keyframe") {
  for (std::size_t j = 0; j < position.size() && j < motors.size(); ++j) {
    const robot::Joint& joint = robot.motor_joint(motors[j]);
    if (!(position[j] >= joint.lower && position[j] <= joint.upper)) {
      char at[32];
      std::snprintf(at, sizeof at, " at %.9g s: joint '", time);
      return make_error(ErrorCode::kOutOfRange,
                        what + at + names[j] + "': " + std::to_string(position[j]) +
                            " rad is outside its limits [" + std::to_string(joint.lower) + ", " +
                            std::to_string(joint.upper) + "]");
    }
  }
  return {};
}

Result<void> out_of_range(const Result<void>& r) {
  if (r) return {};
  return make_error(ErrorCode::kOutOfRange, r.error().message);
}
}  // namespace

const char* to_string(Mode mode) {
  switch (mode) {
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

Session::Session(const robot::Description& robot, Options options)
    : robot_(robot), options_(options), motion_("untitled", motor_names(robot)) {
  measured_.assign(robot_.motor_count(), 0.0);
  measured_known_.assign(robot_.motor_count(), false);
  columns_changed();
}

// The motion's columns changed: mirror pairs (from the robot's geometry) mapped to the motion's
// joints, and the per-joint teaching state start afresh.
void Session::columns_changed() {
  const auto& names = motion_.joint_names();
  auto column = [&](int motor) -> std::optional<std::size_t> {
    auto it = std::ranges::find(names, robot_.motor_joint(static_cast<std::size_t>(motor)).name);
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
  for (const auto& name : names)
    motor_of_column_.push_back(static_cast<std::size_t>(*robot_.motor_index(name)));
}

void Session::edited() {
  ++revision_;
  outbox_.motion_changed = true;
}

void Session::count(double now) {
  series_.push_back({now, counters_.touches, counters_.taught});
  outbox_.counters_changed = true;
}

// The next tick sends the posture at the playhead once. Edits and jumps in time pass the soft
// speed: never a jump of the robot, which would fall.
void Session::send_soon(double velocity) {
  send_once_ = true;
  send_velocity_ = velocity;
}

Outbox Session::take_outbox() {
  return std::exchange(outbox_, Outbox{});
}

std::vector<double> Session::posture() const {
  auto p = motion_.posture_at(playhead_, motion_.interpolation());
  return p ? *p : std::vector<double>(motion_.joint_count(), 0.0);
}

bool Session::all_measured() const {
  return measured_count_ == measured_known_.size();
}

void Session::measure(std::size_t motor, double position) {
  if (motor >= measured_.size() || !std::isfinite(position)) return;
  measured_[motor] = position;
  if (measured_known_[motor]) return;
  measured_known_[motor] = true;
  // The robot's whole posture is known for the first time (the editor started before the robot,
  // or its first commands went out before the robot listened): the posture at the playhead goes
  // to it at the soft speed, so the robot stands as the page shows.
  if (++measured_count_ == measured_known_.size() && mode_ == Mode::kPause &&
      !motion_.keyframes().empty())
    send_soon(options_.soft_speed);
}

std::optional<std::vector<double>> Session::measured_columns() const {
  std::vector<double> m;
  for (std::size_t motor : motor_of_column_) {
    if (!measured_known_[motor]) return std::nullopt;
    m.push_back(measured_[motor]);
  }
  return m;
}

std::optional<EpisodeView> Session::teach_episode() const {
  if (mode_ == Mode::kTeach) return EpisodeView{teach_episode_, teach_touch_};
  if (last_episode_ != 0) return EpisodeView{last_episode_, last_touch_};
  return std::nullopt;
}

std::optional<LatestEpisode> Session::latest_episode() const {
  if (latest_episode_ == 0) return std::nullopt;
  return LatestEpisode{latest_episode_, latest_final_};
}

// ---- the motion --------------------------------------------------------------------------------

Result<void> Session::set_motion(motion::Motion m) {
  for (const auto& name : m.joint_names()) {
    if (!robot_.motor_index(name)) {
      return make_error(
          ErrorCode::kOutOfRange,
          "joint '" + name + "' of the motion is not a joint of robot '" + robot_.name() + "'");
    }
  }
  if (mode_ == Mode::kTeach)
    return make_error(ErrorCode::kFailedPrecondition,
                      "release the pedal before replacing the motion");
  std::vector<std::size_t> motors;
  for (const auto& name : m.joint_names())
    motors.push_back(static_cast<std::size_t>(*robot_.motor_index(name)));
  for (const motion::Keyframe& k : m.keyframes()) {
    std::vector<double> set;  // the values the keyframe sets (the others are ignored)
    std::vector<std::size_t> set_motors;
    std::vector<std::string> set_names;
    for (std::size_t j = 0; j < k.position.size(); ++j) {
      if (!k.sets(j)) continue;
      set.push_back(k.position[j]);
      set_motors.push_back(motors[j]);
      set_names.push_back(m.joint_names()[j]);
    }
    if (auto ok = within_limits(robot_, set_names, set_motors, set, k.time); !ok) return ok;
  }
  motion_ = std::move(m);
  columns_changed();
  playhead_ = 0.0;
  mode_ = Mode::kPause;
  applied_ = false;
  offer_.reset();  // a response in the motion replaced is nobody's to accept
  preview_.reset();
  edited();
  // Paused at 0, the robot goes to the posture there at the soft speed, as after a seek: a
  // motion loaded (or recovered at start) otherwise showed one posture while the robot stood in
  // another, and the first touch then moved it to the loaded posture plus the change at once.
  if (!motion_.keyframes().empty()) send_soon(options_.soft_speed);
  return {};
}

Result<void> Session::new_motion() {
  motion::Motion m("untitled", motor_names(robot_));
  motion::Keyframe k;
  k.time = 0.0;
  for (std::size_t j = 0; j < robot_.motor_count(); ++j) {
    const robot::Joint& joint = robot_.motor_joint(j);
    k.position.push_back(std::clamp(0.0, joint.lower, joint.upper));
  }
  if (auto r = m.insert_keyframe(std::move(k)); !r) return std::unexpected(r.error());
  // Its one keyframe is where it starts, not an edit to undo.
  return set_motion(m.snapshot());
}

Result<void> Session::rename(std::string name) {
  if (motion_.name() == name) return {};
  if (auto r = motion_.set_name(std::move(name)); !r) return out_of_range(r);
  edited();
  return {};
}

// ---- playback ----------------------------------------------------------------------------------

Result<void> Session::play(double now, std::optional<double> speed, std::optional<bool> loop) {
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
  settle_offer();
  if (playhead_ >= motion_.duration() && !loop_) playhead_ = 0.0;
  // Soft start: where the robot is far from the posture at the playhead, it first goes there at
  // the soft speed; playback begins once it has arrived (or after the time that should take).
  // Where the robot's posture is not known (yet), assume the worst: the widest joint range.
  double distance = 0.0;
  if (auto m = measured_columns()) {
    const auto target = posture();
    for (std::size_t j = 0; j < target.size(); ++j)
      distance = std::max(distance, std::abs(target[j] - (*m)[j]));
  } else {
    for (std::size_t motor : motor_of_column_) {
      const auto& joint = robot_.motor_joint(motor);
      const double range = joint.upper - joint.lower;
      distance = std::max(distance, std::isfinite(range) ? range : 2 * std::numbers::pi);
    }
  }
  if (distance > options_.soft_tolerance) {
    // The servos' setpoints reach the target after distance / speed; the robot is there once it
    // also measures within the tolerance (or a second later, whatever it measures: a loaded
    // joint may sag by more than the tolerance).
    mode_ = Mode::kSoftStart;
    soft_arrival_ = now + distance / options_.soft_speed;
    soft_deadline_ = soft_arrival_ + 1.0;
    send_soon(options_.soft_speed);
  } else {
    mode_ = Mode::kPlay;
    play_origin_time_ = now;
    play_origin_playhead_ = playhead_;
  }
  return {};
}

void Session::pause() {
  if (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart) {
    mode_ = Mode::kPause;
    send_soon(0.0);  // hold the paused posture
  }
}

Result<void> Session::seek(double time) {
  if (!std::isfinite(time) || time < 0.0)
    return make_error(ErrorCode::kInvalidArgument, "time must be a finite number >= 0");
  if (mode_ == Mode::kTeach)
    return make_error(ErrorCode::kFailedPrecondition, "release the pedal before seeking");
  settle_offer();
  playhead_ = std::min(time, motion_.duration());
  applied_ = false;
  play_origin_time_ = std::numeric_limits<double>::quiet_NaN();  // playing: on from here
  if (mode_ != Mode::kPlay) send_soon(options_.soft_speed);
  return {};
}

Result<void> Session::send_once() {
  if (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart)
    return make_error(ErrorCode::kFailedPrecondition, "pause before sending one posture");
  send_soon(options_.soft_speed);
  return {};
}

// ---- edits -------------------------------------------------------------------------------------

Result<std::size_t> Session::insert_keyframe(std::optional<double> time,
                                             std::optional<std::vector<double>> position) {
  if (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart)
    return make_error(ErrorCode::kFailedPrecondition, "pause before editing keyframes");
  const double at = time.value_or(playhead_);
  if (position) {
    if (auto ok = within_limits(robot_, motion_.joint_names(), motor_of_column_, *position, at);
        !ok)
      return std::unexpected(ok.error());
  }
  auto r = motion_.insert_keyframe({at, position ? std::move(*position) : posture(), {}});
  if (!r) return make_error(ErrorCode::kOutOfRange, r.error().message);
  applied_ = false;  // a manual edit is not the interpretation's: the pedal must not undo it
  edited();
  return *r;
}

Result<std::size_t> Session::move_keyframe(std::size_t index, double time) {
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before moving keyframes");
  auto r = motion_.move_keyframe(index, time);
  if (!r) return make_error(ErrorCode::kOutOfRange, r.error().message);
  applied_ = false;  // a manual edit is not the interpretation's: the pedal must not undo it
  edited();
  return *r;
}

Result<void> Session::delete_keyframe(std::size_t index) {
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before deleting keyframes");
  if (auto r = motion_.delete_keyframe(index); !r) return out_of_range(r);
  applied_ = false;
  edited();
  send_soon(options_.soft_speed);
  return {};
}

Result<void> Session::delete_keyframes(const std::vector<std::size_t>& indices) {
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before deleting keyframes");
  if (auto r = motion_.delete_keyframes(indices); !r) return out_of_range(r);
  applied_ = false;  // a manual edit is not the interpretation's: the pedal must not undo it
  edited();
  send_soon(options_.soft_speed);
  return {};
}

Result<std::vector<std::size_t>> Session::move_keyframes(const std::vector<std::size_t>& indices,
                                                         double shift) {
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before moving keyframes");
  auto r = motion_.move_keyframes(indices, shift);
  if (!r) return make_error(ErrorCode::kOutOfRange, r.error().message);
  applied_ = false;  // a manual edit is not the interpretation's: the pedal must not undo it
  edited();
  send_soon(options_.soft_speed);
  return r;
}

Result<void> Session::mirror_keyframe(std::size_t index) {
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before mirroring");
  if (auto r = motion_.mirror_keyframe(index, mirror_); !r) return out_of_range(r);
  applied_ = false;  // a manual edit is not the interpretation's: the pedal must not undo it
  edited();
  send_soon(options_.soft_speed);
  return {};
}

Result<void> Session::set_interpolation(motion::Interpolation interpolation) {
  if (motion_.interpolation() == interpolation) return {};
  motion_.set_interpolation(interpolation);
  applied_ = false;  // a manual edit is not the interpretation's: the pedal must not undo it
  edited();
  return {};
}

// Writes `values` into the keyframe at the playhead, inserting one (at the interpolated posture)
// when there is none: one undoable edit either way.
Result<void> Session::edit_at_playhead(const std::vector<motion::JointValue>& values) {
  if (auto k = motion_.find_keyframe(playhead_)) {
    if (auto r = motion_.set_joints(*k, values); !r) return out_of_range(r);
  } else {
    std::vector<double> p = posture();
    for (const auto& v : values) p[v.joint] = v.value;
    if (auto r = motion_.insert_keyframe({playhead_, p, {}}); !r)
      return make_error(ErrorCode::kOutOfRange, r.error().message);
  }
  edited();
  return {};
}

Result<void> Session::set_joints(const std::vector<std::pair<std::string, double>>& values) {
  if (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart)
    return make_error(ErrorCode::kFailedPrecondition, "pause before editing the posture");
  const auto& names = motion_.joint_names();
  std::vector<motion::JointValue> jv;
  for (const auto& [name, v] : values) {
    auto it = std::ranges::find(names, name);
    if (it == names.end())
      return make_error(ErrorCode::kOutOfRange, "joint '" + name + "' is not in the motion");
    if (!std::isfinite(v))
      return make_error(ErrorCode::kInvalidArgument,
                        "joint '" + name + "': the value must be finite");
    const auto column = static_cast<std::size_t>(it - names.begin());
    const auto& joint = robot_.motor_joint(motor_of_column_[column]);
    if (v < joint.lower || v > joint.upper) {
      return make_error(ErrorCode::kOutOfRange, "joint '" + name + "': " + std::to_string(v) +
                                                    " rad is outside its limits [" +
                                                    std::to_string(joint.lower) + ", " +
                                                    std::to_string(joint.upper) + "]");
    }
    jv.push_back({column, v});
  }
  if (auto r = edit_at_playhead(jv); !r) return r;
  if (mode_ != Mode::kTeach) applied_ = false;  // a manual edit is not the interpretation's
  send_soon(options_.soft_speed);
  return {};
}

Result<std::vector<std::size_t>> Session::write_keyframes(std::vector<motion::Keyframe> keyframes) {
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before pasting keyframes");
  const auto& names = motion_.joint_names();
  const std::size_t n = motion_.joint_count();
  for (std::size_t i = 0; i < keyframes.size(); ++i) {
    const motion::Keyframe& k = keyframes[i];
    // A keyframe of the wrong shape is the motion's to refuse, naming it too.
    if (k.position.size() != n || (!k.mask.empty() && k.mask.size() != n)) continue;
    std::vector<double> set;  // the values it sets (the others are ignored)
    std::vector<std::size_t> set_motors;
    std::vector<std::string> set_names;
    for (std::size_t j = 0; j < n; ++j) {
      if (!k.sets(j)) continue;
      set.push_back(k.position[j]);
      set_motors.push_back(motor_of_column_[j]);
      set_names.push_back(names[j]);
    }
    if (auto ok = within_limits(robot_, set_names, set_motors, set, k.time,
                                "keyframes[" + std::to_string(i) + "]");
        !ok)
      return std::unexpected(ok.error());
  }
  auto r = motion_.write_keyframes(keyframes);
  if (!r) return make_error(ErrorCode::kOutOfRange, r.error().message);
  applied_ = false;  // a paste is not the interpretation's: the pedal must not undo it
  edited();
  send_soon(options_.soft_speed);
  return r;
}

// Undo/redo of the motion's edits (the keyframe an interpretation created included).
Result<void> Session::undo(bool redo) {
  if (mode_ != Mode::kPause)
    return make_error(ErrorCode::kFailedPrecondition,
                      "pause (and release the pedal) before undoing");
  if (!(redo ? motion_.redo() : motion_.undo()))
    return make_error(ErrorCode::kFailedPrecondition, redo ? "nothing to redo" : "nothing to undo");
  applied_ = false;
  edited();
  send_soon(options_.soft_speed);
  return {};
}

// ---- teaching ----------------------------------------------------------------------------------

std::string Session::check_interpretation(const Interpretation& i) const {
  const std::string what = "interpretation of episode " + std::to_string(i.episode) + ": ";
  // A final interpretation with a meaning carries one change per motor and the touch per
  // sensor; an aborted or live one may carry none.
  const bool applied = (i.final && !i.aborted) || i.released;
  if ((applied || !i.change.empty()) && i.change.size() != robot_.motor_count()) {
    return what + std::to_string(i.change.size()) + " changes for " +
           std::to_string(robot_.motor_count()) + " motors";
  }
  if ((applied || !i.touch.empty()) && i.touch.size() != robot_.sensor_count()) {
    return what + std::to_string(i.touch.size()) + " touch values for " +
           std::to_string(robot_.sensor_count()) + " sensors";
  }
  for (std::size_t m = 0; m < i.change.size(); ++m) {
    const robot::Joint& joint = robot_.motor_joint(m);
    const double c = i.change[m];
    // The examples database's bound on a prediction (a residual kernel may predict past one
    // span; what is applied stops at the limits): beyond it a value is broken or forged.
    const double span = joint.upper - joint.lower;  // +inf for a continuous joint
    const double bound =
        examples::kDerivedSpans * (std::isfinite(span) ? span : examples::kContinuousSpan);
    if (!(std::abs(c) <= bound)) {
      char buf[192];
      std::snprintf(buf, sizeof buf,
                    "the change of %s (%g rad) is not within %g times its range (%g rad)",
                    joint.name.c_str(), c, examples::kDerivedSpans, bound);
      return what + buf;
    }
  }
  // A touch is an intensity in [0, 1] (up to the episode's seconds + 1 when integrated): 1000
  // is far past any, and no value a broken or forged sample should bring in.
  constexpr float kMaxTouch = 1000.0f;
  for (std::size_t s = 0; s < i.touch.size(); ++s) {
    if (!(i.touch[s] >= 0.0f && i.touch[s] <= kMaxTouch))
      return what + "the touch of " + robot_.sensors()[s].name + " is not within [0, 1000]";
  }
  return {};
}

void Session::on_interpretation(const Interpretation& i, double now) {
  if (auto why = check_interpretation(i); !why.empty()) {
    ++refused_interpretations_;
    last_error_ = "refused " + why;
    return;
  }
  if (offer_ && offer_->episode != i.episode) settle_offer();  // a new touch: the teacher moved on
  latest_episode_ = i.episode;
  latest_final_ = i.final;
  const bool meaningful = i.final && !i.aborted;
  seen_episodes_[i.episode] = meaningful;
  while (seen_episodes_.size() > kEpisodesRemembered) seen_episodes_.erase(seen_episodes_.begin());
  if (!i.final) {
    if (preview_ && preview_->episode != i.episode) withdraw_preview();  // its final never came
    if (i.released && !preview_ && mode_ == Mode::kPause) {
      // The finger lifted: move now; the final interpretation a hold later confirms it.
      preview_ = Preview{i.episode, i.change, apply_change(i), 0};
      preview_->revision = revision_;
    } else if (!i.released && preview_ && preview_->episode == i.episode) {
      withdraw_preview();  // pressed again within the hold: one touch, not over yet
    }
    return;
  }
  if (preview_ && meaningful && preview_->episode == i.episode && preview_->change == i.change &&
      preview_->revision == revision_ && mode_ == Mode::kPause) {
    // Confirmed as previewed: counted now, nothing moves again.
    if (i.inferred && preview_->edited) offer_ = Offer{i.episode, revision_};
    preview_.reset();
    ++counters_.touches;
    count(now);
    last_episode_ = i.episode;
    last_touch_ = i.touch;
    return;
  }
  if (preview_) withdraw_preview();
  if (meaningful) apply(i, now);
}

void Session::withdraw_preview() {
  if (preview_ && preview_->edited && preview_->revision == revision_ && mode_ == Mode::kPause &&
      motion_.undo()) {
    applied_ = false;
    edited();
    send_soon(options_.soft_speed);
  }
  preview_.reset();
}

// At the paused instant, a final interpretation is applied to the posture there.
void Session::apply(const Interpretation& i, double now) {
  ++counters_.touches;
  count(now);
  last_episode_ = i.episode;  // what the pedal teaches: an episode that ended without a meaning
  last_touch_ = i.touch;      // cannot be, so it keeps the one before, and that one's touch
  if (apply_change(i) && i.inferred) offer_ = Offer{i.episode, revision_};
}

void Session::settle_offer() {
  if (offer_ && offer_->revision == revision_ && mode_ == Mode::kPause) {
    // Before a seek or play moves the playhead: the keyframe is the one the response went into.
    auto k = motion_.find_keyframe(playhead_);
    outbox_.accepted.push_back(
        {offer_->episode, motion_.name(), k ? static_cast<std::int32_t>(*k) : -1});
  }
  offer_.reset();
}

bool Session::apply_change(const Interpretation& i) {
  if (mode_ != Mode::kPause) return false;
  base_ = posture();
  applied_ = false;
  std::vector<motion::JointValue> values;
  for (std::size_t j = 0; j < motion_.joint_count(); ++j) {
    const std::size_t motor = motor_of_column_[j];
    if (motor >= i.change.size()) continue;
    const double c = i.change[motor];
    if (!(std::abs(c) > 1e-9)) continue;  // finite: checked on arrival
    // Within the joint's limits, as a slider is: the interpreter keeps the *measured* posture
    // plus its change within them, and the measured posture is off the keyframe by the servo's
    // error, so the sum here can pass a limit by that much.
    const robot::Joint& joint = robot_.motor_joint(motor);
    values.push_back({j, std::clamp(base_[j] + c, joint.lower, joint.upper)});
  }
  if (values.empty()) return false;  // nothing to apply: nothing moves
  if (!edit_at_playhead(values)) return false;
  applied_ = true;
  send_soon(options_.soft_speed);
  return true;
}

std::string Session::pedal_refusal(std::uint64_t episode) const {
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

void Session::pedal(bool pressed, std::string_view source, double now) {
  const bool teaching = mode_ == Mode::kTeach;
  if (pressed == teaching) return;  // a repeat (the editor's own pedal comes back on the bus)
  const std::string who(source);
  if (pressed) {
    if (mode_ != Mode::kPause) {
      last_error_ = "pedal (" + who + ") ignored: pause first";
      return;
    }
    if (last_episode_ == 0) {
      last_error_ = "pedal (" + who + ") ignored: touch the robot first (no episode to teach)";
      return;
    }
    offer_.reset();  // taught instead
    if (applied_) {
      motion_.undo();
      edited();
    }
    applied_ = false;
    base_ = posture();
    teach_episode_ = last_episode_;
    teach_touch_ = last_touch_;
    mode_ = Mode::kTeach;
    last_error_.clear();
    send_soon(options_.soft_speed);
    outbox_.mode_changed = true;
    return;
  }
  mode_ = Mode::kPause;
  // Compliant joints were shown by hand: what the robot measures is the intended posture.
  std::vector<motion::JointValue> shown_by_hand;
  for (std::size_t j = 0; j < compliant_.size(); ++j) {
    if (compliant_[j] && measured_known_[motor_of_column_[j]])
      shown_by_hand.push_back({j, measured_[motor_of_column_[j]]});
  }
  if (!shown_by_hand.empty()) (void)edit_at_playhead(shown_by_hand);
  const auto after = posture();
  TeachRequest r;
  r.episode = teach_episode_;
  r.shown_change.assign(robot_.motor_count(), 0.0);
  for (std::size_t j = 0; j < motion_.joint_count(); ++j)
    r.shown_change[motor_of_column_[j]] = after[j] - base_[j];
  r.motion = motion_.name();
  auto k = motion_.find_keyframe(playhead_);
  r.keyframe = k ? static_cast<std::int32_t>(*k) : -1;
  outbox_.teach.push_back(std::move(r));
  pending_.push_back({teach_episode_, now});
  send_soon(options_.soft_speed);  // stiff again, at the shown posture
  outbox_.mode_changed = true;
}

Result<void> Session::set_compliant(const std::vector<std::string>& joints) {
  if (mode_ == Mode::kTeach)
    return make_error(ErrorCode::kFailedPrecondition,
                      "choose the compliant joints before pressing the pedal");
  const auto& names = motion_.joint_names();
  std::vector<bool> c(motion_.joint_count(), false);
  for (const auto& name : joints) {
    auto it = std::ranges::find(names, name);
    if (it == names.end())
      return make_error(ErrorCode::kOutOfRange, "joint '" + name + "' is not in the motion");
    c[static_cast<std::size_t>(it - names.begin())] = true;
  }
  compliant_ = std::move(c);
  return {};
}

bool Session::on_example(std::uint64_t episode, std::uint64_t example, double now) {
  auto it = std::ranges::find_if(pending_, [&](const Pending& p) { return p.episode == episode; });
  if (it == pending_.end()) return false;
  pending_.erase(it);
  ++counters_.taught;
  count(now);
  outbox_.taught.push_back({episode, example});
  return true;
}

// ---- the robot ---------------------------------------------------------------------------------

Result<void> Session::begin_stand_up() {
  if (mode_ == Mode::kTeach)
    return make_error(ErrorCode::kFailedPrecondition,
                      "release the pedal before standing the robot up");
  if (mode_ == Mode::kPlay || mode_ == Mode::kSoftStart) mode_ = Mode::kPause;
  return {};
}

void Session::robot_was_reset() {
  applied_ = false;
  send_soon(options_.soft_speed);  // back at the posture at the playhead, as after a seek
}

// ---- the loop ----------------------------------------------------------------------------------

Command Session::make_command(double max_velocity) const {
  Command c;
  c.position = posture();
  if (max_velocity > 0.0) {
    // A straight line in joint space: every joint arrives together, the one with the farthest
    // to go at the soft speed. Joints each at the full soft speed arrive one after another, and
    // the postures on the way are not the motion's: from a squat the hips and ankles
    // straightened before the knees and the robot fell backwards.
    c.max_velocity.assign(motion_.joint_count(), max_velocity);
    if (auto measured = measured_columns()) {
      double farthest = 0.0;
      for (std::size_t j = 0; j < c.position.size(); ++j)
        farthest = std::max(farthest, std::abs(c.position[j] - (*measured)[j]));
      if (farthest > 0.02) {
        for (std::size_t j = 0; j < c.position.size(); ++j) {
          const double share = std::abs(c.position[j] - (*measured)[j]) / farthest;
          // Never 0: a small residual still closes.
          c.max_velocity[j] = max_velocity * std::max(share, 0.05);
        }
      }
    }
  }
  if (mode_ == Mode::kTeach && std::ranges::find(compliant_, true) != compliant_.end())
    c.compliant = compliant_;
  return c;
}

std::optional<Command> Session::tick(double now) {
  if (mode_ == Mode::kSoftStart) {
    bool arrived = false;
    if (auto m = measured_columns(); m && now >= soft_arrival_) {
      const auto target = posture();
      arrived = true;
      for (std::size_t j = 0; j < target.size(); ++j)
        arrived = arrived && std::abs(target[j] - (*m)[j]) <= options_.soft_tolerance;
    }
    if (arrived || now >= soft_deadline_) {
      mode_ = Mode::kPlay;
      play_origin_time_ = std::numeric_limits<double>::quiet_NaN();
    }
  }
  std::optional<Command> command;
  if (mode_ == Mode::kPlay) {
    // On the clock: where the motion is at `now`, however late this tick (a stall skips ahead,
    // it never slows the motion nor makes it burst). Starting mid-way (a soft start's end, a
    // seek while playing), the first tick moves one period on.
    if (!std::isfinite(play_origin_time_) || now < play_origin_time_) {
      play_origin_time_ = now - 1.0 / options_.rate_hz;
      play_origin_playhead_ = playhead_;
    }
    playhead_ = play_origin_playhead_ + (now - play_origin_time_) * speed_;
    if (playhead_ >= motion_.duration()) {
      if (loop_ && motion_.duration() > 0.0) {
        playhead_ = std::fmod(playhead_, motion_.duration());
        // Re-anchored at the wrap, so the origin's sum never loses precision over hours.
        play_origin_time_ = now;
        play_origin_playhead_ = playhead_;
      } else {
        playhead_ = motion_.duration();
        mode_ = Mode::kPause;
      }
    }
    command = make_command(0.0);
    command->motion_time = playhead_;
    command->playback_rate = speed_;
    // The command carries its own bound: a joint moves at most twice as fast as the motion moves
    // it (never slower than the soft speed). Where the robot is not where the motion is (a soft
    // start that ended on its deadline while a loaded simulator lagged, a loop's wrap from the
    // end to the start), it goes there at that speed, not at the servo's.
    const double period = 1.0 / options_.rate_hz;
    auto before =
        motion_.posture_at(std::max(0.0, playhead_ - period * speed_), motion_.interpolation());
    command->max_velocity.assign(command->position.size(), options_.soft_speed);
    for (std::size_t j = 0; before && j < command->position.size(); ++j) {
      const double motion_speed = std::abs(command->position[j] - (*before)[j]) / period;
      command->max_velocity[j] = std::max(options_.soft_speed, 2.0 * motion_speed);
    }
  } else if (send_once_) {
    command = make_command(send_velocity_);
  }
  send_once_ = false;
  // Teach requests the interpreter never acknowledged (it is down, or refused the request).
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (now - it->sent > options_.teach_ack_timeout) {
      ++counters_.failed;
      last_error_ =
          "episode " + std::to_string(it->episode) + " was not acknowledged by the interpreter";
      outbox_.failed.push_back({it->episode, last_error_});
      it = pending_.erase(it);
      count(now);
    } else {
      ++it;
    }
  }
  return command;
}

}  // namespace tbt::session
