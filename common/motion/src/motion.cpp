// Motion edits, undo/redo and interpolation.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <utility>

#include "tbt/json/fields.hpp"
#include "tbt/motion/motion.hpp"

namespace tbt::motion {

std::string_view to_string(Interpolation interpolation) {
  return interpolation == Interpolation::kSmooth ? "smooth" : "linear";
}

Result<Interpolation> interpolation_from_string(std::string_view text) {
  if (text == "linear") return Interpolation::kLinear;
  if (text == "smooth") return Interpolation::kSmooth;
  // Quoted and cut: the text comes from a request or a file.
  return make_error("unknown interpolation " + json::quoted(text) +
                    " (expected \"linear\" or \"smooth\")");
}

Motion::Motion(std::string name, std::vector<std::string> joint_names)
    : joint_names_(std::move(joint_names)) {
  state_.name = std::move(name);
  std::unordered_set<std::string> seen;
  for (const auto& joint : joint_names_) {
    if (joint.empty()) throw std::invalid_argument("tbt::motion::Motion: empty joint name");
    if (!seen.insert(joint).second) {
      throw std::invalid_argument("tbt::motion::Motion: duplicate joint name " + joint);
    }
  }
}

double Motion::duration() const {
  return state_.keyframes.empty() ? 0.0 : state_.keyframes.back().time;
}

std::optional<std::size_t> Motion::find_keyframe(double time) const {
  for (std::size_t i = 0; i < state_.keyframes.size(); ++i) {
    if (std::abs(state_.keyframes[i].time - time) < kMinKeyframeSpacing) return i;
  }
  return std::nullopt;
}

bool Motion::time_taken(double time, std::optional<std::size_t> except) const {
  for (std::size_t i = 0; i < state_.keyframes.size(); ++i) {
    if (except && *except == i) continue;
    if (std::abs(state_.keyframes[i].time - time) < kMinKeyframeSpacing) return true;
  }
  return false;
}

static Result<void> check_time(double time) {
  if (!std::isfinite(time)) return make_error("keyframe time is not a finite number");
  if (time < 0.0) return make_error("keyframe time " + std::to_string(time) + " is negative");
  if (time > kMaxKeyframeTime) {
    return make_error(ErrorCode::kOutOfRange, "keyframe time " + std::to_string(time) +
                                                  " s is past the latest allowed, " +
                                                  std::to_string(kMaxKeyframeTime) + " s");
  }
  return {};
}

Result<void> Motion::validate(const Keyframe& keyframe) const {
  const std::size_t n = joint_count();
  if (auto ok = check_time(keyframe.time); !ok) return ok;
  if (keyframe.position.size() != n) {
    return make_error("keyframe position has " + std::to_string(keyframe.position.size()) +
                      " values, expected " + std::to_string(n));
  }
  if (!keyframe.mask.empty() && keyframe.mask.size() != n) {
    return make_error("keyframe mask has " + std::to_string(keyframe.mask.size()) +
                      " flags, expected 0 or " + std::to_string(n));
  }
  for (std::size_t j = 0; j < n; ++j) {
    if (!std::isfinite(keyframe.position[j])) {
      return make_error("keyframe position of joint " + joint_names_[j] + " is not finite");
    }
  }
  // An all-false mask would be an invisible keyframe that only blocks its instant.
  if (!keyframe.mask.empty() && std::ranges::none_of(keyframe.mask, [](bool b) { return b; })) {
    return make_error("keyframe sets no joint (mask is all false)");
  }
  return {};
}

// What a snapshot holds, roughly: its values and flags.
static std::size_t snapshot_bytes(const std::vector<Keyframe>& keyframes) {
  std::size_t bytes = 64;
  for (const Keyframe& k : keyframes)
    bytes += sizeof(Keyframe) + k.position.size() * sizeof(double) + k.mask.size() / 8;
  return bytes;
}

Motion Motion::snapshot() const {
  Motion m(state_.name, joint_names_);
  m.state_ = state_;
  return m;
}

void Motion::commit(State next) {
  undo_bytes_ += snapshot_bytes(state_.keyframes);
  undo_.push_back(std::move(state_));
  while (undo_.size() > kMaxHistory || (undo_.size() > 1 && undo_bytes_ > kMaxHistoryBytes)) {
    undo_bytes_ -= snapshot_bytes(undo_.front().keyframes);
    undo_.pop_front();
  }
  redo_.clear();
  state_ = std::move(next);
}

static std::size_t sorted_insert(std::vector<Keyframe>& keyframes, Keyframe keyframe) {
  auto at = std::ranges::upper_bound(keyframes, keyframe.time, {}, &Keyframe::time);
  // Two statements: begin() must be read after insert() may have reallocated.
  const auto inserted = keyframes.insert(at, std::move(keyframe));
  return static_cast<std::size_t>(inserted - keyframes.begin());
}

static Result<void> check_index(std::size_t index, std::size_t count) {
  if (index >= count) {
    return make_error("keyframe index " + std::to_string(index) + " out of range (" +
                      std::to_string(count) + " keyframes)");
  }
  return {};
}

Result<std::size_t> Motion::insert_keyframe(Keyframe keyframe) {
  if (auto ok = validate(keyframe); !ok) return std::unexpected(ok.error());
  if (time_taken(keyframe.time, std::nullopt)) {
    return make_error("a keyframe already exists at time " + std::to_string(keyframe.time));
  }
  State next = state_;
  const std::size_t index = sorted_insert(next.keyframes, std::move(keyframe));
  commit(std::move(next));
  return index;
}

Result<std::size_t> Motion::move_keyframe(std::size_t index, double new_time) {
  if (auto ok = check_index(index, state_.keyframes.size()); !ok) {
    return std::unexpected(ok.error());
  }
  if (auto ok = check_time(new_time); !ok) return std::unexpected(ok.error());
  if (time_taken(new_time, index)) {
    return make_error("a keyframe already exists at time " + std::to_string(new_time));
  }
  State next = state_;
  Keyframe moved = std::move(next.keyframes[index]);
  next.keyframes.erase(next.keyframes.begin() + static_cast<std::ptrdiff_t>(index));
  moved.time = new_time;
  const std::size_t new_index = sorted_insert(next.keyframes, std::move(moved));
  commit(std::move(next));
  return new_index;
}

Result<void> Motion::delete_keyframe(std::size_t index) {
  if (auto ok = check_index(index, state_.keyframes.size()); !ok) return ok;
  State next = state_;
  next.keyframes.erase(next.keyframes.begin() + static_cast<std::ptrdiff_t>(index));
  commit(std::move(next));
  return {};
}

Result<void> Motion::set_joints(std::size_t index, std::span<const JointValue> values) {
  if (auto ok = check_index(index, state_.keyframes.size()); !ok) return ok;
  if (values.empty()) return make_error("set_joints: no joint given");
  for (const auto& v : values) {
    if (v.joint >= joint_count()) {
      return make_error("set_joints: joint index " + std::to_string(v.joint) + " out of range");
    }
    if (!std::isfinite(v.value)) {
      return make_error("set_joints: value of joint " + joint_names_[v.joint] + " is not finite");
    }
  }
  State next = state_;
  Keyframe& keyframe = next.keyframes[index];
  for (const auto& v : values) {
    keyframe.position[v.joint] = v.value;
    if (!keyframe.mask.empty()) keyframe.mask[v.joint] = true;
  }
  commit(std::move(next));
  return {};
}

namespace {

std::string seconds(double time) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g s", time);
  return buf;
}

// "keyframes[2] at 1.5 s: " — which keyframe of a batch a refusal is about.
std::string batch_place(std::size_t i, double time) {
  return "keyframes[" + std::to_string(i) + "] at " + seconds(time) + ": ";
}

// The index of the keyframe at `time` (within kMinKeyframeSpacing; the first such), if any.
std::optional<std::size_t> find_sorted(const std::vector<Keyframe>& keyframes, double time) {
  auto at = std::ranges::lower_bound(keyframes, time - kMinKeyframeSpacing, {}, &Keyframe::time);
  for (; at != keyframes.end() && at->time < time + kMinKeyframeSpacing; ++at) {
    if (std::abs(at->time - time) < kMinKeyframeSpacing)
      return static_cast<std::size_t>(at - keyframes.begin());
  }
  return std::nullopt;
}

}  // namespace

Result<std::vector<std::size_t>> Motion::write_keyframes(std::span<const Keyframe> writes) {
  if (writes.empty()) return make_error("write_keyframes: no keyframe given");
  for (std::size_t i = 0; i < writes.size(); ++i) {
    if (auto ok = validate(writes[i]); !ok) {
      return make_error(ok.error().code, batch_place(i, writes[i].time) + ok.error().message);
    }
  }
  // No two at one instant (the second would silently overwrite the first): sorted by time, each
  // against the next.
  std::vector<std::size_t> order(writes.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::ranges::sort(order, {}, [&](std::size_t i) { return writes[i].time; });
  for (std::size_t k = 1; k < order.size(); ++k) {
    const std::size_t a = std::min(order[k - 1], order[k]), b = std::max(order[k - 1], order[k]);
    if (writes[b].time - writes[a].time < kMinKeyframeSpacing &&
        writes[a].time - writes[b].time < kMinKeyframeSpacing) {
      return make_error(batch_place(b, writes[b].time) + "at the same instant as keyframes[" +
                        std::to_string(a) + "]");
    }
  }
  // Into the keyframes there are (their indices hold until the new ones go in), then the new
  // ones sorted in: a write never lands on another write, they are 1 us apart.
  State next = state_;
  std::vector<double> at_time(writes.size());
  std::vector<Keyframe> added;
  std::vector<std::size_t> written_by(state_.keyframes.size(), writes.size());
  for (std::size_t i = 0; i < writes.size(); ++i) {
    const Keyframe& w = writes[i];
    if (auto k = find_sorted(state_.keyframes, w.time)) {
      // Two writes 1 us apart may straddle one keyframe, within 1 us of both.
      if (written_by[*k] != writes.size()) {
        return make_error(batch_place(i, w.time) + "lands on the keyframe at " +
                          seconds(state_.keyframes[*k].time) + ", as keyframes[" +
                          std::to_string(written_by[*k]) + "] does");
      }
      written_by[*k] = i;
      Keyframe& into = next.keyframes[*k];
      if (w.mask.empty()) {
        into.position = w.position;
        into.mask.clear();
      } else {
        for (std::size_t j = 0; j < joint_count(); ++j) {
          if (!w.mask[j]) continue;
          into.position[j] = w.position[j];
          if (!into.mask.empty()) into.mask[j] = true;
        }
      }
      at_time[i] = into.time;
    } else {
      added.push_back(w);
      at_time[i] = w.time;
    }
  }
  if (!added.empty()) {
    const auto old_end = static_cast<std::ptrdiff_t>(next.keyframes.size());
    std::ranges::sort(added, {}, &Keyframe::time);
    next.keyframes.insert(next.keyframes.end(), std::make_move_iterator(added.begin()),
                          std::make_move_iterator(added.end()));
    std::ranges::inplace_merge(next.keyframes, next.keyframes.begin() + old_end, {},
                               &Keyframe::time);
  }
  std::vector<std::size_t> indices;
  for (double t : at_time) {
    auto at = std::ranges::lower_bound(next.keyframes, t, {}, &Keyframe::time);
    indices.push_back(static_cast<std::size_t>(at - next.keyframes.begin()));
  }
  commit(std::move(next));
  return indices;
}

// The indices of a batch: each in range, none twice; a refusal names it ("indices[1]: ...").
static Result<void> check_indices(std::span<const std::size_t> indices, std::size_t count,
                                  const char* what) {
  if (indices.empty()) return make_error(std::string(what) + ": no keyframe given");
  std::vector<bool> seen(count, false);
  for (std::size_t i = 0; i < indices.size(); ++i) {
    const std::string place = "indices[" + std::to_string(i) + "]: ";
    if (auto ok = check_index(indices[i], count); !ok)
      return make_error(ok.error().code, place + ok.error().message);
    if (seen[indices[i]])
      return make_error(place + "keyframe " + std::to_string(indices[i]) + " given twice");
    seen[indices[i]] = true;
  }
  return {};
}

Result<void> Motion::delete_keyframes(std::span<const std::size_t> indices) {
  if (auto ok = check_indices(indices, state_.keyframes.size(), "delete_keyframes"); !ok)
    return ok;
  std::vector<bool> gone(state_.keyframes.size(), false);
  for (std::size_t i : indices) gone[i] = true;
  State next = state_;
  next.keyframes.clear();
  for (std::size_t k = 0; k < state_.keyframes.size(); ++k)
    if (!gone[k]) next.keyframes.push_back(state_.keyframes[k]);
  commit(std::move(next));
  return {};
}

Result<std::vector<std::size_t>> Motion::move_keyframes(std::span<const std::size_t> indices,
                                                        double shift) {
  if (auto ok = check_indices(indices, state_.keyframes.size(), "move_keyframes"); !ok)
    return std::unexpected(ok.error());
  if (!std::isfinite(shift)) return make_error("move_keyframes: the shift is not finite");
  std::vector<bool> moving(state_.keyframes.size(), false);
  for (std::size_t i : indices) moving[i] = true;
  // They move together, so they keep their spacing among themselves; each must land on a valid
  // time where no keyframe that stays is.
  for (std::size_t i = 0; i < indices.size(); ++i) {
    const double t = state_.keyframes[indices[i]].time + shift;
    const std::string place = "indices[" + std::to_string(i) + "] (the keyframe at " +
                              seconds(state_.keyframes[indices[i]].time) + "): ";
    if (auto ok = check_time(t); !ok) return make_error(ok.error().code, place + ok.error().message);
    for (std::size_t k = 0; k < state_.keyframes.size(); ++k) {
      if (!moving[k] && std::abs(state_.keyframes[k].time - t) < kMinKeyframeSpacing)
        return make_error(place + "would land on the keyframe at " +
                          seconds(state_.keyframes[k].time));
    }
  }
  State next = state_;
  for (std::size_t i : indices) next.keyframes[i].time += shift;
  // Keyframes keep their identity through the sort: their old index rides along.
  std::vector<std::size_t> order(next.keyframes.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::ranges::stable_sort(order, {}, [&](std::size_t k) { return next.keyframes[k].time; });
  std::vector<Keyframe> sorted;
  std::vector<std::size_t> new_index(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    new_index[order[k]] = k;
    sorted.push_back(std::move(next.keyframes[order[k]]));
  }
  next.keyframes = std::move(sorted);
  std::vector<std::size_t> result;
  for (std::size_t i : indices) result.push_back(new_index[i]);
  commit(std::move(next));
  return result;
}

Result<void> Motion::mirror_keyframe(std::size_t index, std::span<const MirrorPair> pairs) {
  if (auto ok = check_index(index, state_.keyframes.size()); !ok) return ok;
  const std::size_t n = joint_count();
  std::vector<bool> used(n, false);
  for (const auto& p : pairs) {
    if (p.a >= n || p.b >= n) return make_error("mirror: joint index out of range");
    if (!std::isfinite(p.sign)) return make_error("mirror: sign is not finite");
    // A joint in two pairs would make the result depend on the order of the pairs.
    if (used[p.a] || used[p.b]) {
      return make_error("mirror: joint " + joint_names_[used[p.a] ? p.a : p.b] +
                        " appears in more than one pair");
    }
    used[p.a] = true;
    used[p.b] = true;
  }
  State next = state_;
  const Keyframe& old = state_.keyframes[index];
  Keyframe& out = next.keyframes[index];
  for (const auto& p : pairs) {
    out.position[p.a] = p.sign * old.position[p.b];
    out.position[p.b] = p.sign * old.position[p.a];
    if (!out.mask.empty()) {
      out.mask[p.a] = old.mask[p.b];
      out.mask[p.b] = old.mask[p.a];
    }
  }
  commit(std::move(next));
  return {};
}

Result<void> Motion::set_name(std::string name) {
  State next = state_;
  next.name = std::move(name);
  commit(std::move(next));
  return {};
}

void Motion::set_interpolation(Interpolation interpolation) {
  State next = state_;
  next.interpolation = interpolation;
  commit(std::move(next));
}

bool Motion::undo() {
  if (undo_.empty()) return false;
  redo_.push_back(std::move(state_));
  state_ = std::move(undo_.back());
  undo_bytes_ -= snapshot_bytes(state_.keyframes);
  undo_.pop_back();
  return true;
}

bool Motion::redo() {
  if (redo_.empty()) return false;
  undo_bytes_ += snapshot_bytes(state_.keyframes);
  undo_.push_back(std::move(state_));
  state_ = std::move(redo_.back());
  redo_.pop_back();
  return true;
}

namespace {

// Fritsch–Butland tangent at knot k of (t, v): zero at the ends (clamped, so holding outside
// the keyframes stays C1) and at local extrema (no overshoot).
double hermite_tangent(const std::vector<double>& t, const std::vector<double>& v, std::size_t k) {
  if (k == 0 || k + 1 == t.size()) return 0.0;
  const double h0 = t[k] - t[k - 1];
  const double h1 = t[k + 1] - t[k];
  const double d0 = (v[k] - v[k - 1]) / h0;
  const double d1 = (v[k + 1] - v[k]) / h1;
  if (d0 * d1 <= 0.0) return 0.0;
  return 3.0 * (h0 + h1) / ((2.0 * h1 + h0) / d0 + (h1 + 2.0 * h0) / d1);
}

}  // namespace

Result<std::vector<double>> Motion::posture_at(double t, Interpolation interpolation) const {
  if (state_.keyframes.empty()) return make_error("posture_at: the motion has no keyframe");
  if (!std::isfinite(t)) return make_error("posture_at: time is not finite");
  const std::size_t n = joint_count();
  std::vector<double> posture(n, 0.0);
  std::vector<double> times;
  std::vector<double> values;
  for (std::size_t j = 0; j < n; ++j) {
    times.clear();
    values.clear();
    for (const auto& keyframe : state_.keyframes) {
      if (!keyframe.sets(j)) continue;
      times.push_back(keyframe.time);
      values.push_back(keyframe.position[j]);
    }
    if (times.empty()) continue;  // no keyframe sets this joint: 0
    if (t <= times.front()) {
      posture[j] = values.front();
      continue;
    }
    if (t >= times.back()) {
      posture[j] = values.back();
      continue;
    }
    const auto k = static_cast<std::size_t>(std::ranges::upper_bound(times, t) - times.begin()) - 1;
    const double h = times[k + 1] - times[k];
    const double s = (t - times[k]) / h;
    if (interpolation == Interpolation::kLinear) {
      posture[j] = values[k] + s * (values[k + 1] - values[k]);
      continue;
    }
    const double m0 = hermite_tangent(times, values, k);
    const double m1 = hermite_tangent(times, values, k + 1);
    const double s2 = s * s;
    const double s3 = s2 * s;
    posture[j] = (2 * s3 - 3 * s2 + 1) * values[k] + (s3 - 2 * s2 + s) * h * m0 +
                 (-2 * s3 + 3 * s2) * values[k + 1] + (s3 - s2) * h * m1;
  }
  return posture;
}

}  // namespace tbt::motion
