#include "tbt/interp/episode.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace tbt::interp {

EpisodeDetector::EpisodeDetector(std::size_t sensors, EpisodeOptions options,
                                 std::vector<int> groups)
    : options_(options),
      baseline_(sensors, 0.0f),
      intensity_(sensors, 0.0f),
      engaged_(sensors, false),
      groups_(std::move(groups)),
      extra_(sensors, 0.0f) {
  if (!groups_.empty() && groups_.size() != sensors) groups_.clear();
  for (int g : groups_) {
    if (g < 0) {
      groups_.clear();
      break;
    }
    loaded_.resize(std::max<std::size_t>(loaded_.size(), static_cast<std::size_t>(g) + 1), false);
  }
}

void EpisodeDetector::update_support() {
  if (groups_.empty()) return;
  // A group (link) is support when any of its sensors is loaded; two passes, O(sensors).
  loaded_.assign(loaded_.size(), false);
  for (std::size_t s = 0; s < baseline_.size(); ++s) {
    if (baseline_[s] > options_.on_threshold) loaded_[groups_[s]] = true;
  }
  for (std::size_t s = 0; s < baseline_.size(); ++s) {
    extra_[s] = loaded_[groups_[s]] ? options_.support_margin : 0.0f;
  }
}

Result<EpisodeEvent> EpisodeDetector::retare(double t, std::span<const float> pressure) {
  if (active_ || !primed_ || pressure.size() != baseline_.size()) return update(t, pressure);
  for (float p : pressure) {
    if (!std::isfinite(p) || p < 0.0f) return update(t, pressure);  // update() says what is wrong
  }
  // Only the links that carry the robot (loaded before) take the new load as it is: a posture
  // change moves the weight between them. Every other sensor may only go down — a press that
  // starts while the robot still moves is a touch, not a new baseline (it used to be absorbed,
  // and its episode was lost when it ended below that baseline).
  for (std::size_t s = 0; s < baseline_.size(); ++s) {
    baseline_[s] = loaded_[groups_[s]] ? pressure[s] : std::min(baseline_[s], pressure[s]);
  }
  update_support();
  return update(t, pressure);
}

Result<EpisodeEvent> EpisodeDetector::update(double t, std::span<const float> pressure) {
  if (pressure.size() != baseline_.size()) {
    return make_error("tactile frame has " + std::to_string(pressure.size()) +
                      " values, the robot " + std::to_string(baseline_.size()) + " sensors");
  }
  for (std::size_t s = 0; s < pressure.size(); ++s) {
    if (!std::isfinite(pressure[s]) || pressure[s] < 0.0f) {
      return make_error("tactile frame: sensor " + std::to_string(s) + " reads " +
                        std::to_string(pressure[s]) + " (must be finite and >= 0)");
    }
  }
  if (primed_ && t < last_t_) {
    // Time went back: the source restarted (a new simulator or board). An episode open across
    // the restart would never end on the new clock; start afresh, settling included.
    primed_ = false;
    active_ = false;
  }
  if (!primed_) {
    std::copy(pressure.begin(), pressure.end(), baseline_.begin());
    update_support();
    primed_ = true;
    primed_at_ = t;
    last_t_ = t;
    return EpisodeEvent::kNone;
  }
  const double dt = std::max(0.0, t - last_t_);
  last_t_ = t;

  if (!active_ && t - primed_at_ < options_.settle) {
    last_t_ = t;
    std::copy(pressure.begin(), pressure.end(), baseline_.begin());
    update_support();
    return EpisodeEvent::kNone;
  }
  if (!active_) {
    bool pressed = false;
    for (std::size_t s = 0; s < pressure.size(); ++s) {
      if (pressure[s] - baseline_[s] > options_.on_threshold + extra_[s]) pressed = true;
    }
    if (!pressed) {
      // Idle: the baseline follows slow changes (a new posture loads the soles differently).
      const float a = static_cast<float>(dt / (options_.baseline_tau + dt));
      for (std::size_t s = 0; s < pressure.size(); ++s) {
        baseline_[s] += a * (pressure[s] - baseline_[s]);
      }
      update_support();
      return EpisodeEvent::kNone;
    }
    active_ = true;
    ++id_;
    end_reason_.clear();
    started_at_ = t;
    released_since_ = -1.0;
    std::fill(intensity_.begin(), intensity_.end(), 0.0f);
    std::fill(engaged_.begin(), engaged_.end(), false);
  }

  bool any_pressed = false;
  for (std::size_t s = 0; s < pressure.size(); ++s) {
    const float over = pressure[s] - baseline_[s];
    if (over > options_.on_threshold + extra_[s]) engaged_[s] = true;
    if (!engaged_[s]) continue;  // noise on untouched sensors never enters the pattern
    if (over > options_.off_threshold + extra_[s]) any_pressed = true;
    const float v = std::max(0.0f, over);
    if (options_.integral) {
      intensity_[s] += static_cast<float>(v * dt);
    } else {
      intensity_[s] = std::max(intensity_[s], v);
    }
  }
  const bool just_started = started_at_ == t;
  if (t - started_at_ > options_.max_duration) {
    active_ = false;
    // What presses all the time becomes the baseline, or the next frame would start it again.
    std::copy(pressure.begin(), pressure.end(), baseline_.begin());
    update_support();
    end_reason_ = "still on after " + std::to_string(static_cast<int>(options_.max_duration)) +
                  " s (something presses the skin all the time)";
    return EpisodeEvent::kAborted;
  }
  if (any_pressed) {
    released_since_ = -1.0;
  } else if (released_since_ < 0.0) {
    released_since_ = t;
  } else if (t - released_since_ >= options_.hold) {
    active_ = false;
    return EpisodeEvent::kEnded;
  }
  return just_started ? EpisodeEvent::kStarted : EpisodeEvent::kUpdated;
}

}  // namespace tbt::interp
