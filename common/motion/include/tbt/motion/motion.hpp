#pragma once
// tbt::motion — a keyframed motion, its edits with undo/redo, interpolation, and its file format
// (services/editor/README.md). No DDS and nothing robot-specific: joints are just named columns.
#include <cstddef>
#include <deque>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "tbt/core/error.hpp"

namespace tbt::motion {

enum class Interpolation {
  kLinear,
  // Monotone cubic Hermite (Fritsch–Butland tangents) with zero slope at the first and last
  // keyframe of each joint: C1, passes through every keyframe, never overshoots between two
  // keyframes (so it cannot push a joint past the values the user chose).
  kSmooth,
};

std::string_view to_string(Interpolation interpolation);
Result<Interpolation> interpolation_from_string(std::string_view text);

// Times closer than this count as the same instant: keeps Hermite segments well conditioned.
inline constexpr double kMinKeyframeSpacing = 1e-6;
// Undo depth: the oldest edit is forgotten beyond this many edits, or beyond this many bytes of
// snapshots (a 7 MB motion times 1000 steps was 1.6 GB of editor).
inline constexpr std::size_t kMaxHistory = 1000;
inline constexpr std::size_t kMaxHistoryBytes = 64u << 20;
// The latest a keyframe may be (a day): a motion is edited and played by people, and a keyframe
// at 1e12 s once froze the editor for 42 s.
inline constexpr double kMaxKeyframeTime = 86400.0;
// The largest motion file load() reads: what the editor's API accepts in one request.
inline constexpr std::size_t kMaxFileBytes = 16u << 20;

struct Keyframe {
  double time = 0.0;
  std::vector<double> position;  // one value per joint (unset joints' values are ignored)
  std::vector<bool> mask;        // empty: sets every joint; else one flag per joint

  bool sets(std::size_t joint) const { return mask.empty() || mask[joint]; }
  bool operator==(const Keyframe&) const = default;
};

struct JointValue {
  std::size_t joint;
  double value;
};

// Mirror pair: after mirroring, joint a takes sign * old b and b takes sign * old a (with its
// set/unset flag). a == b is a centre joint: its value is multiplied by sign.
struct MirrorPair {
  std::size_t a;
  std::size_t b;
  double sign;
};

class Motion {
 public:
  // Joint names must be non-empty and unique (a programming error otherwise:
  // std::invalid_argument). Use load() for names that come from outside.
  Motion(std::string name, std::vector<std::string> joint_names);

  const std::string& name() const { return state_.name; }
  const std::vector<std::string>& joint_names() const { return joint_names_; }
  std::size_t joint_count() const { return joint_names_.size(); }
  const std::vector<Keyframe>& keyframes() const { return state_.keyframes; }
  Interpolation interpolation() const { return state_.interpolation; }
  // Last keyframe time; 0 for an empty motion.
  double duration() const;
  // Index of the keyframe at `time` (within kMinKeyframeSpacing), if any.
  std::optional<std::size_t> find_keyframe(double time) const;

  // Edits. Each validates first and, on error, changes nothing (history included); on success
  // it is recorded for undo and clears the redo stack.
  Result<std::size_t> insert_keyframe(Keyframe keyframe);                 // returns its index
  Result<std::size_t> move_keyframe(std::size_t index, double new_time);  // returns new index
  Result<void> delete_keyframe(std::size_t index);
  // Sets the given joints (which become set in a partial keyframe); other joints untouched.
  Result<void> set_joints(std::size_t index, std::span<const JointValue> values);
  Result<void> mirror_keyframe(std::size_t index, std::span<const MirrorPair> pairs);
  // A batch edit (a paste): several keyframes written as ONE edit — one undo step, one redo —
  // whole or not at all. Each is written at its time: a new keyframe where none is (partial when
  // it has a mask), else into the keyframe there, which keeps its time: a whole keyframe (empty
  // mask) replaces it, a partial one sets its joints in it (they become set; the others are
  // kept). Each is checked as insert_keyframe checks one, and no two may be at one instant; a
  // refusal names the keyframe ("keyframes[2] at 1.5 s: ...") and changes nothing, history
  // included. Returns, per keyframe given, its index in the motion afterwards.
  Result<std::vector<std::size_t>> write_keyframes(std::span<const Keyframe> keyframes);
  // Batch edits of a selection, each ONE edit (one undo step), whole or not at all; the indices
  // are the keyframes' now, each in range and given once (a refusal names it: "indices[1]: ...").
  // Deletes them all.
  Result<void> delete_keyframes(std::span<const std::size_t> indices);
  // Moves them all by `shift` s: each new time valid (not negative, not past kMaxKeyframeTime) and
  // not on a keyframe that stays. Returns, per index given, the keyframe's index afterwards.
  Result<std::vector<std::size_t>> move_keyframes(std::span<const std::size_t> indices,
                                                  double shift);
  Result<void> set_name(std::string name);
  void set_interpolation(Interpolation interpolation);  // the default saved with the file

  // The motion as it is, without its undo history: cheap to copy out from under a lock.
  Motion snapshot() const;

  bool can_undo() const { return !undo_.empty(); }
  bool can_redo() const { return !redo_.empty(); }
  bool undo();  // false when there is nothing to undo
  bool redo();

  // Posture at time t: per joint, interpolated between the keyframes that set that joint, held
  // before the first and after the last of them. A joint no keyframe sets reads 0.
  // Errors: empty motion, non-finite t.
  Result<std::vector<double>> posture_at(double t, Interpolation interpolation) const;

  // File format: see common/motion/README.md. save() writes a temporary file then renames it.
  std::string to_json_text() const;
  // `source` names the text in error messages (the file path for load()).
  static Result<Motion> from_json_text(std::string_view text, std::string_view source);
  Result<void> save(const std::filesystem::path& path) const;
  static Result<Motion> load(const std::filesystem::path& path);
  // CSV: "time,<joints>" then rows at i / rate_hz from 0, the last row at exactly duration().
  Result<void> export_csv(const std::filesystem::path& path, double rate_hz,
                          Interpolation interpolation) const;

 private:
  // Undo stores whole snapshots: motions are small (hundreds of keyframes), and a snapshot
  // restores exactly, with no inverse operation to get wrong.
  struct State {
    std::string name;
    Interpolation interpolation = Interpolation::kLinear;
    std::vector<Keyframe> keyframes;
    bool operator==(const State&) const = default;
  };

  Result<void> validate(const Keyframe& keyframe) const;
  bool time_taken(double time, std::optional<std::size_t> except) const;
  void commit(State next);

  std::vector<std::string> joint_names_;
  State state_;
  std::deque<State> undo_;
  std::size_t undo_bytes_ = 0;  // the snapshots' approximate size
  std::vector<State> redo_;
};

}  // namespace tbt::motion
