#pragma once
// Touch episodes from the tactile stream (common/interp/README.md, "Touch episodes"): an episode
// begins when any sensor rises above its noise threshold over the baseline present before the touch
// (feet on the floor press the soles all the time), and ends when every sensor has been released
// for a hold time. Its intensity per sensor is the peak pressure over the baseline, or the integral
// over the press.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "tbt/core/error.hpp"

namespace tbt::interp {

struct EpisodeOptions {
  float on_threshold = 0.05f;   // fraction of full scale over the baseline that starts a press
  float off_threshold = 0.03f;  // below this a sensor counts as released (hysteresis)
  double hold = 0.25;           // s with every sensor released before the episode ends
  bool integral = false;        // intensity = integral of (p - baseline) dt over the press
  double baseline_tau = 1.0;    // s, how fast the baseline follows the skin between episodes
  // Sensors on a support link (a link one of whose sensors is loaded before the touch: the soles
  // of a standing robot) need this much more over their baseline to count as pressed: a touch
  // elsewhere shifts the robot's weight between them, which is not an instruction.
  float support_margin = 0.2f;
  // s after the first frame during which the baseline simply follows the skin and no episode
  // starts: a robot that was just switched on or dropped onto its feet is still settling.
  double settle = 0.5;
  // s: an episode still on after this long ends without a meaning (kAborted): a touch is a few
  // seconds at most, and one that never ends blocks every touch after it.
  double max_duration = 10.0;
};

// kAborted: the episode ended without a meaning (too long, or abort() was called: the robot moved
// or fell, the source restarted); end_reason() says why. It must not be applied or taught.
enum class EpisodeEvent { kNone, kStarted, kUpdated, kEnded, kAborted };

class EpisodeDetector {
 public:
  // `groups`: for each sensor, the link (or any group id) it sits on; empty: no support logic.
  EpisodeDetector(std::size_t sensors, EpisodeOptions options = {}, std::vector<int> groups = {});

  // One tactile frame at time t (s, increasing). Rejects wrong lengths, NaN and negative values
  // (the frame is then ignored entirely).
  Result<EpisodeEvent> update(double t, std::span<const float> pressure);

  // While the robot moves (a posture change loads the soles anew), the caller feeds frames here
  // instead of update(): between episodes the sensors of loaded (support) links take the frame
  // as their baseline, the others only follow it down, so a press elsewhere still starts an
  // episode; during an episode it is the same as update().
  Result<EpisodeEvent> retare(double t, std::span<const float> pressure);
  // The source restarted (a new simulator or board process): forget the baseline and any open
  // episode; the next frame primes afresh and the settling period starts again.
  void restart() {
    primed_ = false;
    active_ = false;
  }
  // Ends the current episode without a meaning; returns false when none was on.
  bool abort(std::string reason) {
    if (!active_) return false;
    active_ = false;
    end_reason_ = std::move(reason);
    return true;
  }
  // Why the last episode was aborted ("" when it ended normally).
  const std::string& end_reason() const { return end_reason_; }

  bool active() const { return active_; }
  // During an episode: every sensor is released, since released_at() (the episode ends after
  // the hold unless a sensor is pressed again first).
  bool released() const { return active_ && released_since_ >= 0.0; }
  double released_at() const { return released_since_; }
  // True once the settling time after the first frame has passed: touches are seen from then on.
  bool settled() const { return primed_ && last_t_ - primed_at_ >= options_.settle; }
  // Id of the current (or last ended) episode; 0 before the first.
  std::uint64_t id() const { return id_; }
  // Intensity per sensor of the current or last episode: 0 for sensors never pressed in it.
  const std::vector<float>& intensity() const { return intensity_; }
  const std::vector<float>& baseline() const { return baseline_; }
  double started_at() const { return started_at_; }
  // Continues numbering after `id` (e.g. the last episode id a restarted service remembers).
  void set_next_id(std::uint64_t id) { id_ = id; }

 private:
  EpisodeOptions options_;
  std::vector<float> baseline_;
  std::vector<float> intensity_;
  std::vector<bool> engaged_;  // crossed the on-threshold during this episode
  std::vector<int> groups_;
  std::vector<float> extra_;  // per sensor: support margin in force for this episode, or 0
  std::vector<bool> loaded_;  // per group: some sensor of it is loaded
  void update_support();
  bool primed_ = false;
  bool active_ = false;
  std::uint64_t id_ = 0;
  double last_t_ = 0.0;
  double released_since_ = -1.0;  // < 0: some sensor still pressed
  double started_at_ = 0.0;
  double primed_at_ = 0.0;
  std::string end_reason_;
};

}  // namespace tbt::interp
