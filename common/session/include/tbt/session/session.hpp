#pragma once
// tbt::session — the motion being developed and the teaching loop, as a pure state machine: no
// DDS, no JSON, no HTTP, no mutex and no clock of its own (README.md here). tbt-editor wraps it in
// DDS, a lock and an HTTP API; tbt-teach's fast mode drives it in process, so the simulated
// teachers are taught by the same rules a user is.
//
// Time is whatever monotonic seconds the caller passes as `now` (the editor: seconds since it
// started). The motion is edited only while paused or teaching; a touch's final interpretation is
// applied at the playhead when paused; the pedal undoes it and turns what the teacher then shows
// into a teach request. What the caller has to send comes back from tick() (a posture command)
// and take_outbox() (teach requests, notices).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/motion/motion.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::session {

enum class Mode : std::uint8_t {
  kPause,
  kSoftStart,  // play was asked for far from the posture at the playhead: going there first
  kPlay,
  kTeach,  // the pedal is held
};
const char* to_string(Mode mode);

struct Options {
  double rate_hz = 50.0;    // tick() rate while playing: the playhead advances 1/rate_hz a tick
  double soft_speed = 1.0;  // rad/s: soft start, seek, edits, one-off postures
  // rad: soft start is over when every joint is this close (what is left then moves at full speed).
  double soft_tolerance = 0.01;
  double teach_ack_timeout = 5.0;  // s before an unacknowledged teach request has failed
};

// An interpretation as the interpreter published it (live while the touch goes on, then final).
struct Interpretation {
  std::uint64_t episode = 0;
  bool final = false;
  bool aborted = false;  // final without a meaning (too long, the robot fell or moved)
  // Live, every sensor released (each live sample while it is so): what the final
  // interpretation will be unless the touch resumes within the interpreter's release hold.
  // Applied at once as a preview (paused), so the robot starts moving when the finger lifts, not
  // a hold later; the final confirms or replaces it.
  bool released = false;
  std::vector<double> change;  // robot motor order
  std::vector<float> touch;    // per sensor, the touch as the skin read it
  // Some of the change is what the interpreter inferred (a derived part or a split guess), not
  // a taught example's: whether the teacher let it stand is worth telling the interpreter.
  bool inferred = false;
};

// A posture to command: the one at the playhead.
struct Command {
  std::vector<double> position;      // the motion's joint order
  std::vector<double> max_velocity;  // rad/s per joint; empty: the servos' own speed
  std::vector<bool> compliant;       // per joint; empty: every joint holds its position
  // Playback: the motion time `position` is at and the play speed (JointCommand_'s stamp, so
  // the robot side can move between commands); playback_rate 0 for anything else.
  double motion_time = 0.0;
  double playback_rate = 0.0;
};

// The pedal was released: teach `episode` that its meaning is `shown_change`.
struct TeachRequest {
  std::uint64_t episode = 0;
  std::vector<double> shown_change;  // robot motor order (0 for joints not in the motion)
  std::string motion;
  std::int32_t keyframe = -1;  // the keyframe at the playhead, -1 none
};

struct TeachFailure {
  std::uint64_t episode = 0;
  std::string reason;
};

struct Taught {
  std::uint64_t episode = 0;
  std::uint64_t example = 0;
};

// The teacher let an inferred response stand: the final interpretation of `episode` was applied
// at the paused playhead and nothing undid or edited it before the next touch, seek or play.
struct Accepted {
  std::uint64_t episode = 0;
  std::string motion;
  std::int32_t keyframe = -1;  // the keyframe the response was applied in, -1 none
};

// What happened since the last take_outbox(), for the caller to publish.
struct Outbox {
  bool motion_changed = false;    // edited or renamed: revision() is new
  bool mode_changed = false;      // the pedal changed the mode: worth telling at once
  bool counters_changed = false;  // counters() and series() have news
  std::vector<TeachRequest> teach;
  std::vector<TeachFailure> failed;
  std::vector<Taught> taught;
  std::vector<Accepted> accepted;
};

struct Counters {
  std::uint64_t touches = 0;  // final interpretations with a meaning
  std::uint64_t taught = 0;   // teach requests acknowledged
  std::uint64_t failed = 0;   // teach requests never acknowledged
  double ratio() const {
    return touches ? static_cast<double>(taught) / static_cast<double>(touches) : 0.0;
  }
};

struct CounterSample {
  double t = 0.0;
  std::uint64_t touches = 0, taught = 0;
};

// The touch the pedal teaches (or is teaching).
struct EpisodeView {
  std::uint64_t episode = 0;
  std::span<const float> touch;
};

struct LatestEpisode {
  std::uint64_t episode = 0;
  bool final = false;
};

class Session {
 public:
  // The motion starts empty, named "untitled", with every motor of `robot` as a joint.
  Session(const robot::Description& robot, Options options);
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  const robot::Description& robot() const { return robot_; }
  const Options& options() const { return options_; }

  // ---- the motion
  const motion::Motion& motion() const { return motion_; }
  // Increases with every edit or rename.
  std::uint32_t revision() const { return revision_; }
  // Replaces the motion (a subset of the robot's joints, any order): kOutOfRange for a joint
  // the robot lacks, kFailedPrecondition while teaching. The playhead goes to 0, paused.
  Result<void> set_motion(motion::Motion motion);
  // A new motion (as a page's "New"): untitled, every joint of the robot, one keyframe at 0 with
  // each joint at zero (the robot's reference posture; a joint whose range excludes zero at its
  // nearest limit), no undo history; the robot goes there at the soft speed. kFailedPrecondition
  // while teaching.
  Result<void> new_motion();
  Result<void> rename(std::string name);

  // ---- playback
  // kFailedPrecondition without keyframes or while teaching; kInvalidArgument for a speed
  // outside (0, 10]. Far from the posture at the playhead, a soft start goes there first.
  Result<void> play(double now, std::optional<double> speed, std::optional<bool> loop);
  void pause();                    // holds the posture at the playhead
  Result<void> seek(double time);  // clamped to the duration; goes there at the soft speed
  Result<void> send_once();        // the posture at the playhead, at the soft speed, when paused

  // ---- edits (each undoable; refused while playing, some while teaching)
  Result<std::size_t> insert_keyframe(std::optional<double> time,
                                      std::optional<std::vector<double>> position);
  Result<std::size_t> move_keyframe(std::size_t index, double time);
  Result<void> delete_keyframe(std::size_t index);
  Result<void> mirror_keyframe(std::size_t index);
  // A selection deleted, or moved by `shift` s, as one edit and one undo step, whole or nothing
  // (motion::Motion::delete_keyframes, move_keyframes). Paused only. The move returns each
  // keyframe's index afterwards.
  Result<void> delete_keyframes(const std::vector<std::size_t>& indices);
  Result<std::vector<std::size_t>> move_keyframes(const std::vector<std::size_t>& indices,
                                                  double shift);
  Result<void> set_interpolation(motion::Interpolation interpolation);
  // Sliders: joints of the posture at the playhead, in the keyframe there (made if none). While
  // the pedal is held this is how the teacher shows the meaning. Whole or nothing: a joint not
  // in the motion, a non-finite value or one outside the joint's limits refuses all.
  Result<void> set_joints(const std::vector<std::pair<std::string, double>>& values);
  // A paste: several keyframes (the motion's joint order) written as one edit, one undo step,
  // whole or nothing (motion::Motion::write_keyframes: a new keyframe where none is — partial
  // with a mask —, else into the one there). Paused only (kFailedPrecondition); every value a
  // keyframe sets within its joint's limits, else kOutOfRange naming it ("keyframes[2] at 1.5 s:
  // joint ..."), as is any keyframe the motion refuses. Returns each keyframe's index afterwards.
  Result<std::vector<std::size_t>> write_keyframes(std::vector<motion::Keyframe> keyframes);
  Result<void> undo(bool redo);

  // ---- teaching
  // Every interpretation; a final one with a meaning counts as a touch and, when paused, is
  // applied at the playhead (the changed joints only; an all-zero change moves nothing).
  // An implausible one (sizes other than the robot's motors and sensors, a change that is not
  // finite or larger than the examples database allows (8 spans of its joint), a touch outside [0,
  // 1000]) is refused whole: not a touch, nothing applied, counted, last_error() says why.
  void on_interpretation(const Interpretation& interpretation, double now);
  // Why `interpretation` is implausible; empty: it is not.
  std::string check_interpretation(const Interpretation& interpretation) const;
  std::uint64_t refused_interpretations() const { return refused_interpretations_; }
  // Why the pedal may not teach `episode` now (the episode a page shows); empty: it may.
  std::string pedal_refusal(std::uint64_t episode) const;
  // Pressed: the applied change is undone, the chosen joints go compliant; released: the shown
  // change goes out as a TeachRequest. A repeat is ignored; a press that cannot teach (playing,
  // nothing touched yet) is ignored with last_error() saying why. `source` names the pedal.
  void pedal(bool pressed, std::string_view source, double now);
  // The joints that go compliant while the pedal is held (kFailedPrecondition while held).
  Result<void> set_compliant(const std::vector<std::string>& joints);
  // The interpreter stored an example for `episode`: counts as taught if it was pending.
  bool on_example(std::uint64_t episode, std::uint64_t example, double now);

  // ---- the robot
  // A measured joint position (robot motor order): soft start, even speeds, joints shown by hand.
  void measure(std::size_t motor, double position);
  const std::vector<double>& measured() const { return measured_; }  // robot motor order
  bool all_measured() const;
  // Standing the robot up: refuses while teaching, pauses playback. After the robot's reset it
  // goes back to the posture at the playhead at the soft speed.
  Result<void> begin_stand_up();
  void robot_was_reset();

  // ---- the loop
  // Once per period: soft start, the playhead, teach requests that timed out. Returns the
  // posture to send, if any is due.
  std::optional<Command> tick(double now);
  Outbox take_outbox();
  // An error of the caller's (a failed autosave) shown with the session's own.
  void report_error(std::string message) { last_error_ = std::move(message); }

  // ---- views
  Mode mode() const { return mode_; }
  double playhead() const { return playhead_; }
  double speed() const { return speed_; }
  bool loop() const { return loop_; }
  std::vector<double> posture() const;  // at the playhead; zeros for an empty motion
  const std::vector<bool>& compliant() const { return compliant_; }  // the motion's joints
  Counters counters() const { return counters_; }
  // Adds a user's counts from before this session (the editor keeps them per user on disk).
  void add_counters(const Counters& earlier) {
    counters_.touches += earlier.touches;
    counters_.taught += earlier.taught;
    counters_.failed += earlier.failed;
    outbox_.counters_changed = true;
  }
  const std::vector<CounterSample>& series() const { return series_; }
  std::size_t pending_teach() const { return pending_.size(); }
  std::optional<EpisodeView> teach_episode() const;
  std::optional<LatestEpisode> latest_episode() const;
  const std::string& last_error() const { return last_error_; }

 private:
  void columns_changed();
  void edited();
  void count(double now);
  void send_soon(double velocity);
  Result<void> edit_at_playhead(const std::vector<motion::JointValue>& values);
  std::optional<std::vector<double>> measured_columns() const;  // the motion's order, all known
  Command make_command(double max_velocity) const;
  void apply(const Interpretation& interpretation, double now);
  // The edit an interpretation makes at the paused instant; false when nothing moved.
  bool apply_change(const Interpretation& interpretation);
  // Takes back the preview of a touch that resumed or ended otherwise (one undo step, if the
  // motion was not edited since).
  void withdraw_preview();
  // The teacher moved on (another touch, a seek, play): the offered response was accepted if
  // the motion is as it left it.
  void settle_offer();

  const robot::Description& robot_;
  Options options_;
  motion::Motion motion_;
  std::vector<motion::MirrorPair> mirror_;  // the motion's joints
  std::vector<std::size_t> motor_of_column_;
  std::uint32_t revision_ = 0;

  double playhead_ = 0.0;
  double speed_ = 1.0;
  // Playing, the playhead follows the caller's clock from this origin (time, playhead): a late
  // tick finds it where the clock says, so a stall never slows the motion. NaN: set at the next
  // tick (after a seek while playing), one period before it.
  double play_origin_time_ = std::numeric_limits<double>::quiet_NaN();
  double play_origin_playhead_ = 0.0;
  // The released touch applied as a preview, until its final interpretation.
  struct Preview {
    std::uint64_t episode = 0;
    std::vector<double> change;
    bool edited = false;         // the preview moved something (one undo step)
    std::uint64_t revision = 0;  // revision_ right after it
  };
  std::optional<Preview> preview_;
  // The last applied response that was inferred (Interpretation::inferred), with revision_
  // right after it, until settle_offer() or the pedal.
  struct Offer {
    std::uint64_t episode = 0;
    std::uint64_t revision = 0;
  };
  std::optional<Offer> offer_;
  bool loop_ = false;
  Mode mode_ = Mode::kPause;
  bool send_once_ = false;
  double send_velocity_ = 0.0;  // for the next one-off command: 0 = the servos' own speed
  double soft_arrival_ = 0.0, soft_deadline_ = 0.0;

  // last_episode_: the last final interpretation with a meaning (what the pedal teaches);
  // latest_episode_: the last interpretation of any kind.
  std::uint64_t last_episode_ = 0, teach_episode_ = 0, latest_episode_ = 0;
  bool latest_final_ = false;
  std::vector<float> last_touch_, teach_touch_;
  std::map<std::uint64_t, bool> seen_episodes_;  // recent ids -> final with a meaning (bounded)
  std::vector<double> base_;  // the posture at the playhead before the last change was applied
  bool applied_ = false;
  std::vector<bool> compliant_;
  struct Pending {
    std::uint64_t episode;
    double sent;
  };
  std::vector<Pending> pending_;
  Counters counters_;
  std::uint64_t refused_interpretations_ = 0;
  std::vector<CounterSample> series_;
  std::string last_error_;

  std::vector<double> measured_;
  std::vector<bool> measured_known_;
  std::size_t measured_count_ = 0;  // of measured_known_ true
  Outbox outbox_;
};

}  // namespace tbt::session
