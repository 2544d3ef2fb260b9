#pragma once
// A taught example, the robot it belongs to, and the one check of what an example may hold: used
// by tbt-interpreter before it teaches, by Database::insert(), by the import of an examples
// export and by every row the database reads. Pure (no SQLite, no disk): fuzzed on its own.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace tbt::examples {

// What a robot's joints and skin can do, for the plausibility check (check_example). Made from
// the robot description by robot_info() (robot_info.hpp): one place, the URDF's limits.
struct Limits {
  std::vector<std::string> motors;   // joint name per motor (for messages)
  std::vector<double> lower, upper;  // per motor, rad (m if prismatic); -inf/+inf: continuous
  std::vector<std::string> sensors;  // sensor name per sensor (for messages)
  // The largest touch intensity a sensor gives: 1 with peak intensity (a reading is a fraction
  // of its full scale, [0, 1]); with integral intensity (pressure x seconds) the longest episode.
  double touch_max = 1.0;
};

// A measured joint may read a little past its limit (a servo pressed against its stop, a
// position estimate's noise); a context further out than this is not a measured posture.
inline constexpr double kJointSlack = 0.2;  // rad (m)
// |tilt| of the orientation in the context: an inclination from vertical, at most pi.
inline constexpr double kMaxTilt = 3.14159265358979323846;
// CoG velocity in the context (cog_velocity option), m/s: a humanoid's centre of mass moving
// faster than this is falling or flying.
inline constexpr double kMaxCogSpeed = 10.0;
// A continuous joint has no span: a shown change of one turn at most.
inline constexpr double kContinuousSpan = 2.0 * kMaxTilt;
// What the kernel stores (a residual, with --residual) and predicted may exceed the span where
// examples of one touch add up or contradict each other near one posture (three spans at most
// with tbt-avg at one posture); this many spans leaves room and still refuses absurd values.
inline constexpr double kDerivedSpans = 8.0;

// The context's two layouts: the measured joint angles (one per motor) then the tilt vector
// (kTiltValues), the base layout; or that followed by the CoG velocity (kCogVelocityValues, m/s,
// x y z), the CoG layout (RobotInfoOptions::cog_velocity). A database holds examples of both
// (README.md, "The context's two layouts"): an example keeps the layout it was taught with.
inline constexpr std::size_t kTiltValues = 2;
inline constexpr std::size_t kCogVelocityValues = 3;
constexpr std::size_t base_context(std::size_t motors) {
  return motors + kTiltValues;
}
constexpr std::size_t cog_context(std::size_t motors) {
  return base_context(motors) + kCogVelocityValues;
}

// A stored context in the layout an interpreter uses (`cog_velocity`: the CoG layout, else the
// base layout), for `motors` motors:
//   - a base-layout context for a CoG interpreter gets kCogVelocityValues zeros appended. The
//     assumption: an example taught without the CoG estimate was taught with the CoG at rest
//     (touches are taught on a paused robot);
//   - a CoG-layout context for a non-CoG interpreter loses its last kCogVelocityValues values;
//   - a context already in the wanted layout is returned as it is.
// Pure. A `stored` of neither layout's length is a programming error (std::invalid_argument):
// every record the database or an import hands out passes check_record.
std::vector<double> fit_context(std::span<const double> stored, std::size_t motors,
                                bool cog_velocity);

// What makes a database belong to one robot. A database of another robot is refused, not misread.
struct RobotInfo {
  std::string name;               // the description's robot name (informative)
  std::uint64_t fingerprint = 0;  // robot::Description::fingerprint()
  std::size_t motors = 0;
  std::size_t sensors = 0;
  // The context length this process uses: base_context(motors), or cog_context(motors) with
  // the CoG velocity. A database opens with either (the same robot); its examples may hold
  // either layout, each its own (check_record accepts both).
  std::size_t context = 0;
  // The plausibility bounds. Absent: lengths and finiteness only (a tool reading a database
  // without the robot's description); tbt-interpreter always has them (robot_info()).
  std::optional<Limits> limits;
};

// Whether the kernel uses an example. A deleted example is no Record at all: it leaves a
// Tombstone (see Database::remove).
enum class ExampleState { kActive = 0, kDisabled = 1 };
const char* to_string(ExampleState state);  // "active", "disabled"

struct Record {
  std::uint64_t id = 0;       // assigned by insert(): 1, 2, 3 ... never reused
  std::uint64_t episode = 0;  // the touch episode the example was taught from
  std::string user;
  double time = 0.0;                      // UNIX time, s
  std::vector<float> touch;               // sensors
  std::vector<double> context;            // context
  std::vector<double> shown;              // motors: the change the teacher showed
  std::vector<double> stored;             // motors: what the kernel stores (shown, or its residual)
  std::vector<double> prediction_before;  // motors: the interpretation before teaching
  std::string motion;                     // motion name, may be empty
  int keyframe = -1;                      // keyframe index, -1 when none
  std::string config;  // interpreter configuration it was taught under (free text)
  // Provenance of an imported example: its id in the database it was exported from. 0 when it was
  // taught here. insert() stores it as given; import_file() sets it from the file's `id`.
  std::uint64_t original_id = 0;
  ExampleState state = ExampleState::kActive;  // insert() stores it as given
};

// What is wrong with a teaching's input, or nothing: lengths against the robot (the context of
// either layout, base_context or cog_context of its motors, whatever robot.context is); every
// value finite; with limits, each touch value in [0, touch_max], each measured joint within its
// limits (kJointSlack past them at most), the orientation a tilt of at most pi, each CoG velocity
// value (CoG layout) at most kMaxCogSpeed, and each shown change at most its joint's span
// (upper - lower: a change between two postures the robot can take). The message names the field,
// the index, the joint or sensor and the bound: "field 'shown[12]' (joint m12.rHipP): 1e+30, more
// than the joint's range (2.4 between its limits)".
std::optional<std::string> check_teaching(std::span<const float> touch,
                                          std::span<const double> context,
                                          std::span<const double> shown, const RobotInfo& robot);

// The one set of rules for a whole example: check_teaching, then `stored` and
// `prediction_before` (lengths, finite, at most kDerivedSpans spans with limits), time finite,
// keyframe >= -1, strings valid UTF-8, a known state.
std::optional<std::string> check_record(const Record& record, const RobotInfo& robot);

}  // namespace tbt::examples
