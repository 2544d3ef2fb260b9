#pragma once
// The simulated teacher: develops a profile's target motion the way the papers' users
// did. For each keyframe instant, while the posture differs from the target by more than the
// tolerance: take the joint with the largest error, choose the touch the protocol uses to express
// that change (the rule that moves that joint the right way and removes the most error), press,
// look at the response; when it is wrong, pedal and show the intended change, which teaches the
// example. The teacher talks to a Studio — the editor's teaching loop — so the same teacher runs
// in process (FastStudio, fast.hpp) or, in principle, against the running editor.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/robot/description.hpp"
#include "tbt/teach/profile.hpp"

namespace tbt::teach {

// One sensor pressed: how hard (fraction of its full scale) and how long (s).
struct Press {
  int sensor = -1;
  double pressure = 0.0;
  double duration = 0.0;
};

// The editor's teaching loop as the teacher sees it (services/editor/README.md).
class Studio {
 public:
  virtual ~Studio() = default;
  // Moves the playhead to `time` (s) and returns the posture there.
  virtual Result<std::vector<double>> seek(double time) = 0;
  struct Response {
    bool seen = false;            // false: the press made no touch episode (too light)
    std::vector<double> change;   // the interpretation applied at the playhead, per motor
    std::vector<double> posture;  // the posture at the playhead afterwards
    // The sensors the skin read in the touch (the page's read-out), ascending; empty when the
    // studio cannot say (then noticing falls back to whether the finger really slipped).
    std::vector<int> read;
    // What answered, for the per-touch log: "taught", "part", "split", "guessed" (the push
    // prior), joined by '+' in that order, or "nothing"; empty when the studio cannot say.
    std::string answered;
  };
  // Presses the sensors together; the final interpretation is applied at the playhead.
  virtual Result<Response> touch(std::span<const Press> presses) = 0;
  // Pedal for the last touch: its change is undone and `shown` is shown and taught. Returns the
  // posture afterwards (the posture before the touch + shown, within the joint limits).
  virtual Result<std::vector<double>> teach(std::span<const double> shown) = 0;
  // Sliders: sets the posture at the playhead (no example is taught).
  virtual Result<void> set_posture(std::span<const double> posture) = 0;
  // The page's "add keyframe": a keyframe at the playhead with the posture shown there, unless
  // one is there. A teacher whose posture is already right (a hold) still makes its keyframe, or
  // the instant stays interpolated and moves when its neighbours change.
  virtual Result<void> keep_keyframe() = 0;

  // Touching while the motion plays (Profile::playback): plays the motion from `lead` s before
  // `time` (from 0 at the earliest) up to `time`, where the next touch() lands while the robot
  // still moves; the playback stops at that touch, whose response is applied at `time` (the
  // playhead is there, paused, afterwards). Returns the posture at `time` and each joint's
  // velocity arriving there (rad/s, motor order): which way the robot was going. A touch after
  // anything else is a touch on the paused motion. A studio that cannot (the running editor
  // applies a touch only when paused) says so: kUnsupported.
  struct Passing {
    std::vector<double> posture;
    std::vector<double> velocity;
  };
  virtual Result<Passing> play_to(double time, double lead);
};

struct TouchRecord {
  std::size_t index = 0;  // 0-based among the seen touches
  int keyframe = 0;
  bool playing = false;  // made while the motion played (Profile::playback)
  std::string rules;     // the rules pressed, joined by '+'
  std::string sensors;   // the sensors actually pressed, joined by '+'
  bool misplaced = false;
  bool taught = false;
  std::string why;            // for a teaching: new, misplaced, wrong, small or large
  double error_before = 0.0;  // max |target - posture| before the touch, rad
  double error_after = 0.0;
  double intended = 0.0;  // max |intended change|, rad
  double along = 0.0;     // the response's size along the intended change (1: as intended)
  double across = 0.0;    // max |response - along x intended|: what it moved besides, rad
  std::string answered;   // Studio::Response::answered
};

struct RunMetrics {
  std::size_t touches = 0;        // touch episodes the interpreter saw
  std::size_t taught = 0;         // instructions taught (pedal)
  std::size_t accepted = 0;       // responses the teacher kept
  std::size_t missed = 0;         // presses too light to make an episode
  std::size_t misplaced = 0;      // touches where a neighbouring sensor was pressed
  std::size_t slider_joints = 0;  // joints set by sliders where no rule could help
  std::size_t noticed = 0;  // wrong responses to a misplaced press undone (judge.notice_misplaced)
  std::size_t edits = 0;    // changes to the motion: kept responses + teachings + slider edits
  // Why each teaching was needed (they sum to `taught`): the sensors pressed had never been
  // taught together before; the finger landed on a neighbour; the response moved other joints
  // (or the wrong way) by more than the tolerance; it was right in direction but too small; too
  // large.
  std::size_t taught_new = 0;
  std::size_t taught_misplaced = 0;
  std::size_t taught_wrong = 0;
  std::size_t taught_small = 0;
  std::size_t taught_large = 0;
  double ratio = 0.0;  // taught / touches over the session
  // Every correction the teacher made, per touch: teachings + joints set by sliders + touches
  // undone and redone (noticed): what `ratio` leaves out.
  double corrections_per_touch = 0.0;
  // Touches that pressed a rule of the protocol for the first time in the session: no learner can
  // know what it means yet (the protocol reader knows every rule), so first_uses / touches is
  // about what any interpreter must add to the protocol floor's corrections.
  std::size_t first_uses = 0;
  double ratio_first_quarter = 0.0;  // over the first quarter of the touches
  double ratio_last_quarter = 0.0;
  double final_error = 0.0;  // max over keyframes and joints of |target - developed|, rad
  double final_rms = 0.0;    // rms over keyframes and joints, rad
  std::size_t keyframes = 0;
  std::size_t keyframes_within = 0;  // keyframes whose every joint is within the tolerance
  double modelled_minutes = 0.0;     // the profile's time model for this session
  double editor_minutes = 0.0;       // the same model, every changed joint set by a slider
  double wall_s = 0.0;               // computer time of the run
  std::vector<TouchRecord> log;
};

// Runs the teacher over every keyframe of the profile. Deterministic for (profile, studio, seed).
Result<RunMetrics> run_teacher(const Profile& profile, const robot::Description& robot,
                               Studio& studio, std::uint64_t seed);

// The protocol read exactly — the best any interpreter could do for a teacher whose touches mean
// what its rules say (the sweep's `protocol` row, a floor for the other configurations): the
// pressed sensors (as the finger actually landed, pressures as applied) split into the rules they
// make, the largest first (a combination before its parts), each rule only where its condition's
// joint ranges hold at `posture` (keyframe conditions count as holding: a reader of the touch
// cannot know which keyframe the teacher is developing); a rule means its change × the mean
// pressure of its sensors / nominal (`proportional`) or its change (`fixed`, and `to_target`: the
// reader cannot know the target). A velocity condition holds on `velocity` (per motor, rad/s:
// how the robot was moving at the touch, which a reader of the touch sees; empty: at rest).
// Sensors no rule explains mean nothing. Within the joint limits.
std::vector<double> read_protocol(const Profile& profile, const robot::Description& robot,
                                  std::span<const Press> presses, std::span<const double> posture,
                                  std::span<const double> velocity = {});

// Each sensor's neighbours (by distance between patch centres at the zero posture, within 6 cm,
// nearest first, at most 3): where a finger lands when it misses.
std::vector<std::vector<int>> sensor_neighbours(const robot::Description& robot);

// Taught/touches over the touches [begin, end) of a log (0 when empty).
double taught_ratio(const std::vector<TouchRecord>& log, std::size_t begin, std::size_t end);

}  // namespace tbt::teach
