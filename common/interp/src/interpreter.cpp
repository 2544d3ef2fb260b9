#include "tbt/interp/interpreter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace tbt::interp {

std::string Options::describe() const {
  std::ostringstream s;
  s << "kernel=" << kernel_name(kernel);
  if (kernel == Kernel::kKnn) s << " k=" << knn_k;
  s << " residual=" << residual << " gamma=" << projection_gamma << " symmetry=" << symmetry
    << " max_change=" << max_change << " clamp=" << clamp_limits << " balance=" << balance
    << " context_floor=" << context_floor << " cog_velocity=" << cog_velocity;
  if (cog_velocity) s << " cog_floor=" << cog_floor;
  s << " decompose=" << decompose;
  // Only when on, so that the line stored with earlier examples still reads the same.
  if (pattern_scales) s << " pattern_scales=1";
  if (derive_parts) s << " derive_parts=1";
  if (refresh_parts) s << " refresh_parts=1";
  if (split_parts) s << " split_parts=1";
  if (share_parts) s << " share_parts=1";
  if (near_patches) s << " near_patches=1";
  if (near_patches && complete_patterns) s << " complete_patterns=1";
  if (kernel == Kernel::kTbtAverage && !damp_unexplained) s << " undamped=1";
  if (kernel == Kernel::kTbtAverage && majority_meaning) s << " majority=1";
  if (push_prior) s << " push_prior=1";
  if (accept_inferred) s << " accept_inferred=1";
  return s.str();
}

bool inferred(const Prediction& p) {
  if (!p.guessed.empty()) return false;
  return std::ranges::any_of(p.contributions,
                             [](const Contribution& c) { return c.role != Role::kTaught; });
}

Result<Kernel> parse_kernel(const std::string& name) {
  for (Kernel k :
       {Kernel::kTbt, Kernel::kTbtNormalised, Kernel::kTbtAverage, Kernel::kNaive, Kernel::kKnn}) {
    if (name == kernel_name(k)) return k;
  }
  return make_error("unknown kernel '" + name + "' (tbt-avg, tbt-norm, tbt, naive, knn)");
}

const char* kernel_name(Kernel kernel) {
  switch (kernel) {
    case Kernel::kTbt:
      return "tbt";
    case Kernel::kTbtNormalised:
      return "tbt-norm";
    case Kernel::kTbtAverage:
      return "tbt-avg";
    case Kernel::kNaive:
      return "naive";
    case Kernel::kKnn:
      return "knn";
  }
  return "?";
}

Eigen::Vector2d orientation_from_accelerometer(const Eigen::Vector3d& a) {
  const double norm = a.norm();
  if (norm < 1e-6) return Eigen::Vector2d::Zero();
  // At rest the specific force points up in the sensor frame: its angle to the sensor's z axis is
  // the trunk's inclination, and the direction it leans is the azimuth.
  const double inclination = std::acos(std::clamp(a.z() / norm, -1.0, 1.0));
  const double azimuth = std::atan2(a.y(), a.x());
  return {inclination * std::cos(azimuth), inclination * std::sin(azimuth)};
}

namespace {
std::vector<std::vector<double>> body_affinity(const robot::Description& robot);

// Keeps the pressed sensors of `touch` that no pattern of `set` covers (zeroes the others);
// whether any is left.
Result<bool> keep_uncovered(const ExampleSet& set, std::vector<float>& touch) {
  auto cover = set.cover(touch);
  if (!cover) return std::unexpected(cover.error());
  bool left = false;
  for (std::size_t s = 0; s < touch.size(); ++s) {
    if (cover->covered[s] != 0 || !(touch[s] > 0.0f)) touch[s] = 0.0f;
    left = left || touch[s] > 0.0f;
  }
  return left;
}

// push_prior: per sensor the motor a push on its patch turns and which way, at the zero posture.
// The push is the patch's inward normal at its centre; a joint turns with it by the torque about
// its axis over the lever's length (1: the push is square to the lever and the axis).
void push_joints(const robot::Description& robot, std::vector<int>& motor,
                 std::vector<double>& sign) {
  constexpr double kSquare = 0.5;  // of the lever: a joint turned at least this much is the one
  constexpr int kFirst = 3;        // moving joints up from the patch considered
  const auto poses = robot.forward_kinematics();
  motor.assign(robot.sensor_count(), -1);
  sign.assign(robot.sensor_count(), 0.0);
  for (const robot::Sensor& sensor : robot.sensors()) {
    const Eigen::Vector3d at = poses[static_cast<std::size_t>(sensor.link)] * sensor.centre;
    const Eigen::Vector3d push =
        -(poses[static_cast<std::size_t>(sensor.link)].linear() * sensor.normal);
    int best = -1;
    double best_turn = 0.0, best_torque = 0.0;
    int seen = 0;
    for (int link = sensor.link; link >= 0 && seen < kFirst;) {
      const int j = robot.links()[static_cast<std::size_t>(link)].parent_joint;
      if (j < 0) break;
      const robot::Joint& joint = robot.joints()[static_cast<std::size_t>(j)];
      link = joint.parent_link;
      if (joint.motor < 0 || joint.type == robot::JointType::kPrismatic) continue;
      ++seen;
      const Eigen::Isometry3d frame =
          poses[static_cast<std::size_t>(joint.parent_link)] * joint.origin;
      const Eigen::Vector3d lever = at - frame.translation();
      const double torque = (frame.linear() * joint.axis).dot(lever.cross(push));
      const double turn = std::abs(torque) / std::max(lever.norm(), 1e-9);
      if (turn >= kSquare) {
        best = joint.motor;
        best_torque = torque;
        break;
      }
      if (turn > best_turn) {
        best = joint.motor;
        best_turn = turn;
        best_torque = torque;
      }
    }
    if (best >= 0 && best_torque != 0.0) {
      motor[static_cast<std::size_t>(sensor.id)] = best;
      sign[static_cast<std::size_t>(sensor.id)] = best_torque > 0.0 ? 1.0 : -1.0;
    }
  }
}
}  // namespace

Interpreter::Interpreter(const robot::Description& robot, Options options)
    : touches_with_(robot.sensor_count()),
      derived_(robot.sensor_count(), robot.motor_count() + 2 + (options.cog_velocity ? 3 : 0),
               robot.motor_count()),
      split_(robot.sensor_count(), robot.motor_count() + 2 + (options.cog_velocity ? 3 : 0),
             robot.motor_count()),
      robot_(robot),
      options_(options),
      examples_(robot.sensor_count(), robot.motor_count() + 2 + (options.cog_velocity ? 3 : 0),
                robot.motor_count()),
      mirror_(mirror_pairs(robot)) {
  const std::size_t cog = options.cog_velocity ? 3 : 0;
  derived_.set_context_floor(options.context_floor, options.cog_floor, cog);
  split_.set_context_floor(options.context_floor, options.cog_floor, cog);
  if (options.split_parts || options.share_parts) affinity_ = body_affinity(robot);
  examples_.set_context_floor(options.context_floor, options.cog_floor, cog);
  examples_.set_pattern_scales(options.pattern_scales && options.kernel == Kernel::kTbtAverage);
  examples_.set_unexplained_damping(options.damp_unexplained);
  derived_.set_unexplained_damping(options.damp_unexplained);
  split_.set_unexplained_damping(options.damp_unexplained);
  const bool majority = options.majority_meaning && options.kernel == Kernel::kTbtAverage;
  examples_.set_majority_meaning(majority);
  derived_.set_majority_meaning(majority);
  split_.set_majority_meaning(majority);
  scratch_.change.reserve(robot.motor_count());
  if (options.near_patches) {
    near_ = robot::sensors_within(robot, kNearReach);
    known_.assign(robot.sensor_count(), 0);
    near_touch_.assign(robot.sensor_count(), 0.0f);
  }
  if (options.push_prior) {
    push_joints(robot, push_motor_, push_sign_);
    push_pending_.assign(robot.sensor_count(), 0);
    push_kept_.assign(robot.sensor_count(), 0);
  }
}

void Interpreter::note_step(std::span<const float> touch, std::span<const double> change) {
  if (!options_.push_prior) return;
  float pressure = 0.0f;
  for (float v : touch) pressure = std::max(pressure, v);
  double size = 0.0;
  for (double v : change) size = std::max(size, std::abs(v));
  if (!(pressure > 0.0f) || !(size > 0.0)) return;
  push_log_sum_ += std::log(size / static_cast<double>(pressure));
  ++push_count_;
}

void Interpreter::settle_pushes(bool keep) const {
  if (!push_pending_any_) return;
  for (std::size_t s = 0; s < push_pending_.size(); ++s) {
    if (keep && push_pending_[s] != 0) push_kept_[s] = 1;
    push_pending_[s] = 0;
  }
  push_pending_any_ = false;
}

void Interpreter::add_push(std::span<const float> rest, std::span<double> change,
                           std::vector<std::uint16_t>& guessed) const {
  const double step =
      push_count_ > 0 ? std::exp(push_log_sum_ / static_cast<double>(push_count_)) : kPushStep;
  for (std::size_t s = 0; s < rest.size(); ++s) {
    const int m = push_motor_[s];
    if (rest[s] > 0.0f && m >= 0) {
      change[static_cast<std::size_t>(m)] += push_sign_[s] * step * static_cast<double>(rest[s]);
      guessed.push_back(static_cast<std::uint16_t>(s));
      push_pending_[s] = 1;
      push_pending_any_ = true;
    }
  }
}

void Interpreter::mark_known(std::span<const float> touch) {
  if (!options_.near_patches) return;
  for (std::size_t s = 0; s < touch.size() && s < known_.size(); ++s) {
    if (touch[s] > 0.0f) known_[s] = 1;
  }
}

std::span<const float> Interpreter::read_near(std::span<const float> touch,
                                              std::vector<float>& out) const {
  if (!options_.near_patches || touch.size() != known_.size()) return touch;
  if (options_.complete_patterns && complete_pattern(touch, out)) return out;
  bool moved = false;
  for (std::size_t s = 0; s < touch.size(); ++s) {
    if (!(touch[s] > 0.0f) || !movable(s)) continue;
    for (const int n : near_[s]) {
      const auto k = static_cast<std::size_t>(n);
      if (known_[k] == 0) continue;
      // The nearest known patch only: a farther one is not what the finger missed.
      if (!moved) out.assign(touch.begin(), touch.end());
      moved = true;
      if (touch[k] == 0.0f && out[k] == 0.0f) {
        out[k] = touch[s];
        out[s] = 0.0f;
      }
      break;
    }
  }
  return moved ? std::span<const float>(out) : touch;
}

bool Interpreter::complete_pattern(std::span<const float> touch, std::vector<float>& out) const {
  // Only a finger on a patch no taught touch has pressed moves (a known one means what it was
  // taught). Such a patch lies in no taught pattern, so no taught pattern explains the touch.
  // A kept push (push_prior) moves too: a taught combination the move completes is the better
  // reading (on the population's train split: 0.14 points of corrections per touch, the
  // combinations teachers 0.4).
  std::size_t pressed = 0;
  bool unknown = false;
  for (std::size_t s = 0; s < touch.size(); ++s) {
    if (!(touch[s] > 0.0f)) continue;
    ++pressed;
    unknown = unknown || known_[s] == 0;
  }
  // A lone press: the nearest known patch (read_near) answered better.
  if (pressed < 2 || !unknown) return false;
  // The nearest move first, by rank among each sensor's neighbours.
  out.assign(touch.begin(), touch.end());
  std::size_t best_rank = SIZE_MAX;
  std::size_t best_from = 0;
  std::size_t best_to = 0;
  for (std::size_t s = 0; s < touch.size(); ++s) {
    if (!(touch[s] > 0.0f) || known_[s] != 0) continue;
    const auto& near = near_[s];
    for (std::size_t r = 0; r < near.size() && r < best_rank; ++r) {
      const auto n = static_cast<std::size_t>(near[r]);
      if (touch[n] > 0.0f || known_[n] == 0) continue;
      out[n] = touch[s];
      out[s] = 0.0f;
      const bool taught = examples_.is_pattern(out);
      out[s] = touch[s];
      out[n] = 0.0f;
      if (taught) {
        best_rank = r;
        best_from = s;
        best_to = n;
        break;
      }
    }
  }
  if (best_rank == SIZE_MAX) return false;
  out[best_to] = touch[best_from];
  out[best_from] = 0.0f;
  return true;
}

std::size_t Interpreter::context_size() const {
  return examples_.context_size();
}

namespace {

bool derives(const Options& o) {
  return o.derive_parts && (o.kernel == Kernel::kTbtNormalised || o.kernel == Kernel::kTbtAverage);
}

std::vector<std::uint16_t> pressed_sensors(std::span<const float> touch) {
  std::vector<std::uint16_t> out;
  for (std::size_t s = 0; s < touch.size(); ++s) {
    if (touch[s] > 0.0f) out.push_back(static_cast<std::uint16_t>(s));
  }
  return out;
}

// A taught touch's pressed sensors split by what smaller taught patterns cover: the covered
// (known) part, the rest, the rest's sensors.
struct CoverSplit {
  std::vector<float> known, rest;
  std::vector<std::uint16_t> rest_sensors;
  std::size_t known_count = 0;
};
Result<CoverSplit> split_by_cover(const ExampleSet& examples, std::span<const float> touch) {
  auto cover = examples.cover(touch, true);
  if (!cover) return std::unexpected(cover.error());
  CoverSplit out{
      std::vector<float>(touch.size(), 0.0f), std::vector<float>(touch.size(), 0.0f), {}, 0};
  for (std::size_t s = 0; s < touch.size(); ++s) {
    if (!(touch[s] > 0.0f)) continue;
    if (cover->covered[s] != 0) {
      out.known[s] = touch[s];
      ++out.known_count;
    } else {
      out.rest[s] = touch[s];
      out.rest_sensors.push_back(static_cast<std::uint16_t>(s));
    }
  }
  return out;
}

bool lives(const Options& o) {
  return derives(o) && (o.refresh_parts || o.split_parts || o.share_parts);
}

// Per sensor, per motor: 16^-d, d the moving joints on the path between the sensor's link and the
// motor joint's child link in the link tree (fixed joints count 0).
std::vector<std::vector<double>> body_affinity(const robot::Description& robot) {
  const auto& links = robot.links();
  const auto& joints = robot.joints();
  const std::size_t n = links.size();
  std::vector<std::vector<double>> out(robot.sensor_count(),
                                       std::vector<double>(robot.motor_count(), 0.0));
  std::vector<int> dist(n);
  std::vector<int> queue;
  for (std::size_t s = 0; s < robot.sensor_count(); ++s) {
    // 0-1 breadth-first search: a fixed joint is an edge of length 0.
    std::ranges::fill(dist, std::numeric_limits<int>::max());
    const int start = robot.sensors()[s].link;
    if (start < 0 || static_cast<std::size_t>(start) >= n) continue;
    dist[static_cast<std::size_t>(start)] = 0;
    for (bool changed = true; changed;) {
      changed = false;
      for (const robot::Joint& j : joints) {
        if (j.parent_link < 0 || j.child_link < 0) continue;
        const int w = j.type == robot::JointType::kFixed ? 0 : 1;
        auto& a = dist[static_cast<std::size_t>(j.parent_link)];
        auto& b = dist[static_cast<std::size_t>(j.child_link)];
        if (a != std::numeric_limits<int>::max() && a + w < b) b = a + w, changed = true;
        if (b != std::numeric_limits<int>::max() && b + w < a) a = b + w, changed = true;
      }
    }
    for (std::size_t m = 0; m < robot.motor_count(); ++m) {
      const int child = robot.motor_joint(m).child_link;
      const int d = child >= 0 ? dist[static_cast<std::size_t>(child)] : 64;
      out[s][m] = std::pow(16.0, -static_cast<double>(std::min(d, 16)));
    }
  }
  return out;
}

}  // namespace

Result<void> Interpreter::add(const Example& example) {
  if (auto r = examples_.add(example); !r) return r;
  mark_known(example.touch);
  note_step(example.touch, example.change);
  // Loading a database derives what teaching its examples in that order derived.
  return derives(options_) ? derive_after(example.id, example.touch) : Result<void>{};
}

Result<void> Interpreter::derive_after(std::uint64_t id, std::span<const float> touch) {
  // This example's own parts, and those of every taught touch its pattern is part of.
  const std::vector<std::uint16_t> own = pressed_sensors(touch);
  const auto self = static_cast<std::uint32_t>(pressed_of_.size());
  pressed_of_.emplace_back(id, own);
  for (const std::uint16_t s : own) touches_with_[s].push_back(self);
  const auto visit = [&](std::size_t position) -> Result<void> {
    const auto& [other, sensors] = pressed_of_[position];
    if (other != id && (sensors.size() <= own.size() || !std::ranges::includes(sensors, own))) {
      return {};
    }
    return lives(options_) ? derive_live(other) : derive_from(other);
  };
  if (own.empty()) {
    for (std::size_t p = 0; p < pressed_of_.size(); ++p)
      if (auto r = visit(p); !r) return r;
  } else {
    // In pressed_of_'s order, as a scan of all would visit them.
    const std::uint16_t rarest = *std::ranges::min_element(
        own, {}, [&](std::uint16_t s) { return touches_with_[s].size(); });
    for (const std::uint32_t p : touches_with_[rarest])
      if (auto r = visit(p); !r) return r;
  }
  return lives(options_) ? rebuild_parts() : Result<void>{};
}

Result<void> Interpreter::derive_live(std::uint64_t id) {
  const auto x = examples_.get(id);
  if (!x) return {};
  auto split = split_by_cover(examples_, x->touch);
  if (!split) return std::unexpected(split.error());
  auto& [known, rest, rest_sensors, known_count] = *split;
  LiveParts parts;
  parts.source = id;
  if (!rest_sensors.empty() && (known_count > 0 || options_.split_parts)) {
    std::vector<double> residual = x->change;
    if (known_count > 0) {
      Prediction part;
      if (auto r = examples_.predict(options_.kernel, known, x->context, part, options_.knn_k);
          !r) {
        return r;
      }
      for (std::size_t j = 0; j < residual.size(); ++j) residual[j] -= part.change[j];
      if (options_.share_parts) {
        // What the covered part's prediction misses on the joints near its own sensors is its
        // error, not the rest's meaning: the rest keeps its sensors' share of each joint.
        for (std::size_t j = 0; j < residual.size(); ++j) {
          double all = 0.0, own = 0.0;
          for (std::size_t t = 0; t < x->touch.size(); ++t) {
            if (x->touch[t] > 0.0f) all += affinity_[t][j];
          }
          for (const std::uint16_t t : rest_sensors) own += affinity_[t][j];
          residual[j] = all > 0.0 ? residual[j] * own / all : 0.0;
        }
      }
      parts.derived.push_back(Example{0, rest, x->context, residual});
    }
    if (options_.split_parts && rest_sensors.size() > 1) {
      // Each joint's residual shared among the rest's sensors by their nearness to it.
      for (const std::uint16_t s : rest_sensors) {
        Example one{0, std::vector<float>(x->touch.size(), 0.0f), x->context,
                    std::vector<double>(residual.size(), 0.0)};
        one.touch[s] = x->touch[s];
        bool any = false;
        for (std::size_t j = 0; j < residual.size(); ++j) {
          double total = 0.0;
          for (const std::uint16_t t : rest_sensors) total += affinity_[t][j];
          one.change[j] = total > 0.0 ? residual[j] * affinity_[s][j] / total : 0.0;
          any = any || one.change[j] != 0.0;
        }
        if (any) parts.split.push_back(std::move(one));
      }
    }
  }
  // The same parts as before with other changes (the covered part's prediction moved): their
  // changes in place. New parts: added. Parts gone or of other sensors: the sets are rebuilt
  // (rebuild_parts), which is what keeps loading a large database from costing O(n^2) adds.
  const auto same_touches = [](const std::vector<Example>& a, const std::vector<Example>& b) {
    return std::ranges::equal(
        a, b, [](const Example& x, const Example& y) { return x.touch == y.touch; });
  };
  const auto indexed = live_index_.find(id);
  auto it = indexed == live_index_.end()
                ? live_.end()
                : live_.begin() + static_cast<std::ptrdiff_t>(indexed->second);
  if (it != live_.end() &&
      !(same_touches(it->derived, parts.derived) && same_touches(it->split, parts.split))) {
    *it = std::move(parts);
    parts_stale_ = true;
    return {};
  }
  const auto place = [&](std::vector<Example>& now, std::vector<Example>* before, ExampleSet& set) {
    for (std::size_t i = 0; i < now.size(); ++i) {
      if (before != nullptr) {
        now[i].id = (*before)[i].id;
        if (!parts_stale_) {
          if (auto r = set.set_change(now[i].id, now[i].change); !r) return r;
        }
      } else {
        now[i].id = new_part_id(id);
        if (!parts_stale_) {
          if (auto r = set.add(now[i]); !r) return r;
        }
      }
    }
    return Result<void>{};
  };
  const bool had = it != live_.end();
  if (auto r = place(parts.derived, had ? &it->derived : nullptr, derived_); !r) return r;
  if (auto r = place(parts.split, had ? &it->split : nullptr, split_); !r) return r;
  if (had) {
    *it = std::move(parts);
  } else {
    live_index_.emplace(id, live_.size());
    live_.push_back(std::move(parts));
  }
  return {};
}

std::uint64_t Interpreter::new_part_id(std::uint64_t source) {
  // The only place part ids are handed out: id == part_source_base_ + part_source_.size().
  part_source_.push_back(source);
  return next_derived_id_++;
}

std::uint64_t Interpreter::part_source(std::uint64_t part_id) const {
  const std::uint64_t i = part_id - part_source_base_;  // wraps above size() when below the base
  return part_id >= part_source_base_ && i < part_source_.size() ? part_source_[i] : 0;
}

Result<void> Interpreter::rebuild_parts() {
  if (!parts_stale_) return {};
  parts_stale_ = false;
  derived_.clear();
  split_.clear();
  part_source_.clear();
  part_source_base_ = next_derived_id_;
  for (LiveParts& parts : live_) {
    for (Example& e : parts.derived) {
      e.id = new_part_id(parts.source);
      if (auto r = derived_.add(e); !r) return r;
    }
    for (Example& e : parts.split) {
      e.id = new_part_id(parts.source);
      if (auto r = split_.add(e); !r) return r;
    }
  }
  return {};
}

Result<void> Interpreter::derive_from(std::uint64_t id) {
  const auto x = examples_.get(id);
  if (!x) return {};
  auto split = split_by_cover(examples_, x->touch);
  if (!split) return std::unexpected(split.error());
  auto& [known, rest, rest_sensors, known_count] = *split;
  if (rest_sensors.empty() || known_count == 0) return {};
  const std::pair<std::uint64_t, std::vector<std::uint16_t>> key{id, rest_sensors};
  if (std::ranges::find(derived_from_, key) != derived_from_.end()) return {};
  derived_from_.push_back(key);
  Prediction part;
  if (auto r = examples_.predict(options_.kernel, known, x->context, part, options_.knn_k); !r) {
    return r;
  }
  Example d{new_part_id(id), std::move(rest), x->context, x->change};
  for (std::size_t j = 0; j < d.change.size(); ++j) d.change[j] -= part.change[j];
  return derived_.add(d);
}

Result<void> Interpreter::interpret(std::span<const float> as_read, std::span<const double> context,
                                    Prediction& out) const {
  settle_pushes(true);
  const std::span<const float> touch = read_near(as_read, near_touch_);
  out.guessed.clear();
  auto r = examples_.predict(options_.kernel, touch, context, out, options_.knn_k);
  if (!r) return r;
  // Each source answers the pressed sensors the ones before it leave: taught patterns, then the
  // derived parts, the split guesses and the push prior; `rest` is what is left, once computed.
  const bool parts = derives(options_) && (derived_.size() > 0 || split_.size() > 0);
  const bool push = options_.push_prior && push_motor_.size() == touch.size();
  std::vector<float> rest;
  bool left = false;
  const auto narrow = [&](const ExampleSet& set) -> Result<void> {
    auto any = keep_uncovered(set, rest);
    if (!any) return std::unexpected(any.error());
    left = *any;
    return {};
  };
  const auto answer = [&](const ExampleSet& set, Role role) -> Result<void> {
    Prediction part;
    if (auto d = set.predict(options_.kernel, rest, context, part, options_.knn_k); !d) return d;
    for (std::size_t j = 0; j < out.change.size(); ++j) out.change[j] += part.change[j];
    for (const Contribution& c : part.contributions) {
      out.contributions.push_back({part_source(c.id), c.weight, role});
    }
    return {};
  };
  if (parts || push) {
    rest.assign(touch.begin(), touch.end());
    if (auto n = narrow(examples_); !n) return n;
  }
  if (parts && left) {  // derived_ and split_ are only ever filled where derives(options_)
    if (auto a = answer(derived_, Role::kPart); !a) return a;
    if (split_.size() > 0 || push) {
      if (auto n = narrow(derived_); !n) return n;
    }
    if (left && split_.size() > 0) {
      if (auto a = answer(split_, Role::kSplit); !a) return a;
      if (push) {
        if (auto n = narrow(split_); !n) return n;
      }
    }
  }
  const std::size_t m = robot_.motor_count();
  std::span<const double> posture = context.subspan(0, m);
  std::span<double> change(out.change.data(), m);
  if (push && left) add_push(rest, change, out.guessed);
  if (options_.projection_gamma >= 0.0 && !keyframes_.empty()) {
    project_onto_keyframes(change, keyframes_, options_.projection_gamma);
  }
  if (options_.symmetry) symmetrize(posture, change, mirror_);
  if (options_.clamp_limits || options_.max_change > 0.0) {
    clamp_change(robot_, posture, change, options_.clamp_limits ? options_.max_change : 0.0);
  }
  if (options_.balance) keep_balance(robot_, posture, change);
  return {};
}

Result<Interpreter::Taught> Interpreter::teach(std::uint64_t id, std::span<const float> touch,
                                               std::span<const double> context,
                                               std::span<const double> shown) {
  if (shown.size() != robot_.motor_count()) {
    return make_error("shown change has " + std::to_string(shown.size()) + " values, the robot " +
                      std::to_string(robot_.motor_count()) + " motors");
  }
  for (double v : shown) {
    if (!std::isfinite(v)) return make_error("shown change has a non-finite value");
  }
  Taught taught;
  Prediction before;
  // This touch is taught: what its interpretation answered by a push was not kept.
  settle_pushes(false);
  if (auto r = interpret(touch, context, before); !r) return std::unexpected(r.error());
  settle_pushes(false);
  taught.prediction_before = before.change;
  Example e;
  e.id = id;
  e.touch.assign(touch.begin(), touch.end());
  e.context.assign(context.begin(), context.end());
  e.change.assign(shown.begin(), shown.end());
  if (options_.decompose &&
      (options_.kernel == Kernel::kTbtNormalised || options_.kernel == Kernel::kTbtAverage)) {
    auto cover = examples_.cover(touch);
    if (!cover) return std::unexpected(cover.error());
    std::vector<float> known(touch.begin(), touch.end());
    std::size_t covered = 0, rest = 0;
    for (std::size_t s = 0; s < touch.size(); ++s) {
      if (!(touch[s] > 0.0f)) continue;
      if (cover->covered[s] != 0) {
        e.touch[s] = 0.0f;
        ++covered;
      } else {
        known[s] = 0.0f;
        ++rest;
      }
    }
    if (!cover->whole && covered > 0 && rest > 0) {
      // The covered part superposes whole (tbt-norm, tbt-avg), so the rest means what it adds.
      Prediction part;
      if (auto r = examples_.predict(options_.kernel, known, context, part, options_.knn_k); !r) {
        return std::unexpected(r.error());
      }
      for (std::size_t j = 0; j < e.change.size(); ++j) e.change[j] = shown[j] - part.change[j];
    } else {
      e.touch.assign(touch.begin(), touch.end());
    }
  }
  if (auto r = examples_.add(e); !r) return std::unexpected(r.error());
  mark_known(touch);
  note_step(touch, shown);
  if (options_.residual &&
      (options_.kernel == Kernel::kTbtNormalised || options_.kernel == Kernel::kTbtAverage)) {
    // The prediction is linear in the stored changes, but this example's presence changes the
    // others' weights (its pattern's context weights sum to at least 1 with it), so "shown minus
    // the others without it" would not reproduce. Instead: with a zero change stored, the
    // prediction here is `base`, and this example's own weight is `a`; store (shown - base) / a.
    const std::vector<double> zero(e.change.size(), 0.0);
    if (auto r = examples_.set_change(id, zero); !r) return std::unexpected(r.error());
    Prediction base;
    if (auto r = examples_.predict(options_.kernel, touch, context, base, options_.knn_k); !r) {
      return std::unexpected(r.error());
    }
    const auto own = std::ranges::find(base.contributions, id, &Contribution::id);
    const double a = own != base.contributions.end() ? own->weight : 0.0;
    if (!(a > 0.0)) return make_error("residual: the new example has no weight at its own input");
    for (std::size_t j = 0; j < e.change.size(); ++j) {
      e.change[j] = (shown[j] - base.change[j]) / a;
    }
    if (auto r = examples_.set_change(id, e.change); !r) return std::unexpected(r.error());
  } else if (options_.residual) {
    // Predicted by the others, with the normalisation that now includes this example's input.
    Prediction others;
    if (auto r = examples_.predict(options_.kernel, touch, context, others, options_.knn_k, id);
        !r) {
      return std::unexpected(r.error());
    }
    for (std::size_t j = 0; j < e.change.size(); ++j) e.change[j] = shown[j] - others.change[j];
    if (auto r = examples_.set_change(id, e.change); !r) return std::unexpected(r.error());
  }
  if (derives(options_)) {
    if (auto r = derive_after(id, e.touch); !r) return std::unexpected(r.error());
  }
  taught.stored = e.change;
  taught.touch = e.touch;
  return taught;
}

}  // namespace tbt::interp
