#include "tbt/teach/teacher.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>

#include "tbt/teach/rng.hpp"

namespace tbt::teach {
namespace {

double dot(std::span<const double> a, std::span<const double> b) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

double max_abs(std::span<const double> v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

std::size_t arg_max_abs(std::span<const double> v) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < v.size(); ++i) {
    if (std::abs(v[i]) > std::abs(v[best])) best = i;
  }
  return best;
}

std::vector<double> difference(std::span<const double> a, std::span<const double> b) {
  std::vector<double> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  return d;
}

// One rule as the teacher would use it now: what it means (the intended change) and how hard.
struct Use {
  int rule = -1;
  double pressure = 0.0;
  std::vector<double> intended;
  double gain = 0.0;  // reduction of the squared posture error if the robot did exactly that
};

std::optional<Use> use_rule(const Profile& profile, const robot::Description& robot, int index,
                            std::span<const double> posture, std::span<const double> error) {
  const Rule& rule = profile.rules[static_cast<std::size_t>(index)];
  const std::size_t m = posture.size();
  const double dd = dot(rule.change, rule.change);
  // How many nominal steps along the rule's change remove the most error (least squares).
  const double steps = dot(error, rule.change) / dd;
  if (!(steps > 0.0)) return std::nullopt;
  Use u;
  u.rule = index;
  u.intended.assign(m, 0.0);
  switch (rule.magnitude) {
    case Magnitude::kProportional: {
      const double s = std::clamp(steps, rule.min / rule.nominal, rule.max / rule.nominal);
      u.pressure = rule.nominal * s;
      for (std::size_t j = 0; j < m; ++j) u.intended[j] = s * rule.change[j];
      break;
    }
    case Magnitude::kFixed: {
      const double s = std::min(steps, 1.0);
      u.pressure = rule.nominal;
      for (std::size_t j = 0; j < m; ++j) u.intended[j] = s * rule.change[j];
      break;
    }
    case Magnitude::kToTarget: {
      u.pressure = rule.nominal;
      const double cap = rule.max / rule.nominal;
      for (std::size_t j = 0; j < m; ++j) {
        if (rule.change[j] * error[j] > 0.0) {
          u.intended[j] =
              std::copysign(std::min(std::abs(error[j]), cap * std::abs(rule.change[j])), error[j]);
        }
      }
      break;
    }
  }
  // The sliders stop at the joint limits, and so does what the teacher can mean.
  for (std::size_t j = 0; j < m; ++j) {
    const robot::Joint& joint = robot.motor_joint(j);
    u.intended[j] = std::clamp(posture[j] + u.intended[j], joint.lower, joint.upper) - posture[j];
  }
  const double before = dot(error, error);
  double after = 0.0;
  for (std::size_t j = 0; j < m; ++j)
    after += (error[j] - u.intended[j]) * (error[j] - u.intended[j]);
  u.gain = before - after;
  if (!(u.gain > 1e-12)) return std::nullopt;
  return u;
}

bool shares_sensor(const Rule& a, const std::vector<int>& sensors) {
  return std::ranges::any_of(a.sensors,
                             [&](int s) { return std::ranges::find(sensors, s) != sensors.end(); });
}

// The best rule for `error`: among those that move its worst joint the right way, the one that
// removes the most error. None when no rule helps that joint (the teacher then takes a slider).
std::optional<Use> best_use(const Profile& profile, const robot::Description& robot,
                            std::span<const double> posture, std::span<const double> error,
                            int keyframe, std::span<const double> velocity,
                            const std::vector<int>& excluded_sensors) {
  const std::size_t worst = arg_max_abs(error);
  const std::vector<double> q(posture.begin(), posture.end());
  std::optional<Use> best;
  for (std::size_t i = 0; i < profile.rules.size(); ++i) {
    const Rule& rule = profile.rules[i];
    if (!rule.when.holds(q, keyframe, velocity)) continue;
    if (shares_sensor(rule, excluded_sensors)) continue;
    auto u = use_rule(profile, robot, static_cast<int>(i), posture, error);
    if (!u || !(rule.change[worst] * error[worst] > 0.0)) continue;
    // It must do a fair part of what it can for the worst joint: a symmetric rule pressed to
    // mend a one-sided error would move that joint a hair and the others as much.
    const double reach = std::abs(rule.change[worst]) *
                         (rule.magnitude == Magnitude::kFixed ? 1.0 : rule.max / rule.nominal);
    const double need = std::min(std::abs(error[worst]), reach);
    if (u->intended[worst] * error[worst] < 0.25 * need * std::abs(error[worst])) continue;
    if (!best || u->gain > best->gain) best = u;
  }
  return best;
}

struct Plan {
  std::vector<int> rules;
  std::vector<Press> presses;
  std::vector<double> intended;
};

// The touch for this error: the best rule, plus (superpose > 1) rules pressed with it for the
// worst joints it leaves, on other sensors, unless their sensors together make a combination
// the protocol gives a meaning of its own (the teacher knows that would mean something else).
// `known` (the adapting teacher, once cautious): an instruction the robot does not know yet is
// pressed alone, and only known ones are pressed together. `velocity`: how the robot moves at
// the touch (per motor, rad/s; empty at rest), for the rules' velocity conditions.
std::optional<Plan> plan_touch(const Profile& profile, const robot::Description& robot,
                               std::span<const double> posture, std::span<const double> error,
                               int keyframe, const std::vector<bool>* known,
                               std::span<const double> velocity) {
  auto first = best_use(profile, robot, posture, error, keyframe, velocity, {});
  if (!first) return std::nullopt;
  const auto is_known = [&](int rule) {
    return known == nullptr || (*known)[static_cast<std::size_t>(rule)];
  };
  Plan plan;
  std::vector<int> sensors;
  const auto add = [&](const Use& u) {
    const Rule& rule = profile.rules[static_cast<std::size_t>(u.rule)];
    plan.rules.push_back(u.rule);
    for (int s : rule.sensors) {
      sensors.push_back(s);
      plan.presses.push_back({s, u.pressure, rule.duration});
    }
    if (plan.intended.empty()) plan.intended.assign(u.intended.size(), 0.0);
    for (std::size_t j = 0; j < u.intended.size(); ++j) plan.intended[j] += u.intended[j];
  };
  add(*first);
  for (int extra = 1; extra < profile.superpose && is_known(first->rule); ++extra) {
    const std::vector<double> left = difference(error, plan.intended);
    if (max_abs(left) <= profile.tolerance) break;
    std::vector<double> at(posture.begin(), posture.end());
    for (std::size_t j = 0; j < at.size(); ++j) at[j] += plan.intended[j];
    auto next = best_use(profile, robot, at, left, keyframe, velocity, sensors);
    if (!next || !is_known(next->rule)) break;
    std::vector<int> together = sensors;
    for (int s : profile.rules[static_cast<std::size_t>(next->rule)].sensors) together.push_back(s);
    const bool makes_combination = std::ranges::any_of(profile.rules, [&](const Rule& r) {
      if (r.sensors.size() < 2) return false;
      if (std::ranges::find(plan.rules, &r - profile.rules.data()) != plan.rules.end())
        return false;
      return std::ranges::all_of(
          r.sensors, [&](int s) { return std::ranges::find(together, s) != together.end(); });
    });
    if (makes_combination) break;
    add(*next);
  }
  return plan;
}

// What the page shows: the touch as the skin read it. A wrong response whose read-out is not the
// patches the teacher meant to press (a finger on a neighbour, a press too light to read) looks
// like the hand's fault, not the robot's. Without a read-out, whether the finger really slipped.
bool looks_misplaced(const std::vector<int>& read, const std::vector<Press>& meant, bool slipped) {
  if (read.empty()) return slipped;
  std::vector<int> want;
  for (const Press& p : meant) want.push_back(p.sensor);
  std::ranges::sort(want);
  want.erase(std::ranges::unique(want).begin(), want.end());
  return read != want;
}

std::string join_rules(const Profile& profile, const std::vector<int>& rules) {
  std::string s;
  for (int r : rules) s += (s.empty() ? "" : "+") + profile.rules[static_cast<std::size_t>(r)].name;
  return s;
}

}  // namespace

Result<Studio::Passing> Studio::play_to(double /*time*/, double /*lead*/) {
  return make_error(ErrorCode::kUnsupported,
                    "this studio cannot touch while the motion plays (the editor applies a touch "
                    "only when paused)");
}

std::vector<double> read_protocol(const Profile& profile, const robot::Description& robot,
                                  std::span<const Press> presses, std::span<const double> posture,
                                  std::span<const double> velocity) {
  const std::size_t m = robot.motor_count();
  std::vector<double> pressure(robot.sensor_count(), 0.0);
  for (const Press& p : presses) {
    if (p.sensor >= 0 && static_cast<std::size_t>(p.sensor) < pressure.size()) {
      pressure[static_cast<std::size_t>(p.sensor)] += p.pressure;
    }
  }
  std::vector<const Rule*> order;
  for (const Rule& r : profile.rules) order.push_back(&r);
  std::ranges::stable_sort(order, std::greater{}, [](const Rule* r) { return r->sensors.size(); });
  std::vector<double> change(m, 0.0);
  std::vector<bool> used(pressure.size(), false);
  const std::vector<double> q(posture.begin(), posture.end());
  for (const Rule* r : order) {
    const bool pressed = std::ranges::all_of(r->sensors, [&](int s) {
      return pressure[static_cast<std::size_t>(s)] > 0.0 && !used[static_cast<std::size_t>(s)];
    });
    if (!pressed) continue;
    Condition joints_only = r->when;
    joints_only.keyframes.clear();
    if (!joints_only.holds(q, -1, velocity)) continue;
    double mean = 0.0;
    for (int s : r->sensors) {
      used[static_cast<std::size_t>(s)] = true;
      mean += pressure[static_cast<std::size_t>(s)] / static_cast<double>(r->sensors.size());
    }
    const double scale = r->magnitude == Magnitude::kProportional ? mean / r->nominal : 1.0;
    for (std::size_t j = 0; j < m; ++j) change[j] += scale * r->change[j];
  }
  for (std::size_t j = 0; j < m; ++j) {
    const robot::Joint& joint = robot.motor_joint(j);
    change[j] = std::clamp(posture[j] + change[j], joint.lower, joint.upper) - posture[j];
  }
  return change;
}

// Where the hand may land instead: one of the 3 nearest patches within 6 cm.
std::vector<std::vector<int>> sensor_neighbours(const robot::Description& robot) {
  constexpr double kReach = 0.06;  // m
  constexpr std::size_t kMost = 3;
  auto out = robot::sensors_within(robot, kReach);
  for (auto& near : out) near.resize(std::min(near.size(), kMost));
  return out;
}

double taught_ratio(const std::vector<TouchRecord>& log, std::size_t begin, std::size_t end) {
  end = std::min(end, log.size());
  if (begin >= end) return 0.0;
  std::size_t taught = 0;
  for (std::size_t i = begin; i < end; ++i) taught += log[i].taught ? 1 : 0;
  return static_cast<double>(taught) / static_cast<double>(end - begin);
}

Result<RunMetrics> run_teacher(const Profile& profile, const robot::Description& robot,
                               Studio& studio, std::uint64_t seed) {
  const auto started = std::chrono::steady_clock::now();
  const std::size_t m = robot.motor_count();
  if (profile.start.size() != m) return make_error("profile was parsed for another robot");
  // Independent streams: a different choice in one never shifts the draws of another.
  Rng placement(seed, 1);
  Rng pressure(seed, 2);
  Rng show(seed, 3);
  Rng notice(seed, 4);
  Rng perceive(seed, 5);
  const auto neighbours = sensor_neighbours(robot);
  const double tol = profile.tolerance;

  RunMetrics out;
  out.keyframes = profile.keyframes.size();
  std::vector<std::vector<int>> patterns_taught;  // sorted sensor sets of the teachings so far
  std::vector<bool> rules_pressed(profile.rules.size(), false);
  // adapt: rules the robot has shown it knows on their own (a touch of that rule alone kept or
  // taught), and whether a superposition with one it did not know has failed yet.
  std::vector<bool> known_alone(profile.rules.size(), false);
  bool cautious = false;
  double shown_joints = 0.0;
  const bool playing = profile.playback.playing;
  std::vector<double> velocity;  // how the robot moves at the touch; empty: at rest (paused)
  for (std::size_t k = 0; k < profile.keyframes.size(); ++k) {
    const TargetKeyframe& target = profile.keyframes[k];
    auto posture = studio.seek(target.time);
    if (!posture) return std::unexpected(posture.error());
    std::vector<double> p = std::move(*posture);
    int presses_here = 0;
    while (true) {
      const std::vector<double> truth = difference(target.posture, p);
      // What the teacher sees: every decision below is made on it, never on the truth.
      std::vector<double> e = truth;
      if (profile.noise.perception > 0.0) {
        // Log-normal: never the wrong way, never nothing where there is something.
        for (double& x : e) x *= std::exp(perceive.normal(0.0, profile.noise.perception));
      }
      if (max_abs(e) <= tol) break;
      if (presses_here >= profile.touches_per_keyframe) break;  // the teacher moves on
      if (playing) {
        // Every press at this instant is made as the motion plays past it: the motion as it is
        // now (the previous press may have changed it), played up to the instant, the same
        // posture p, now with the way the robot moves there.
        auto passing = studio.play_to(target.time, profile.playback.lead);
        if (!passing) return std::unexpected(passing.error());
        p = std::move(passing->posture);
        velocity = std::move(passing->velocity);
      }
      auto plan = plan_touch(profile, robot, p, e, static_cast<int>(k),
                             profile.adapt && cautious ? &known_alone : nullptr, velocity);
      if (!plan) {
        // No touch of the protocol helps the worst joint: its slider, set by eye.
        std::vector<double> q = p;
        const std::size_t worst = arg_max_abs(e);
        const robot::Joint& joint = robot.motor_joint(worst);
        q[worst] = profile.noise.perception > 0.0
                       ? std::clamp(p[worst] + e[worst], joint.lower, joint.upper)
                       : target.posture[worst];
        ++out.slider_joints;
        if (auto ok = studio.set_posture(q); !ok) return std::unexpected(ok.error());
        p = q;
        ++out.edits;
        continue;
      }
      // The hand is not exact: a neighbouring patch now and then, and never quite the pressure.
      std::vector<Press> presses = plan->presses;
      bool misplaced = false;
      std::string sensors;
      std::vector<int> pattern;
      for (Press& press : presses) {
        const auto& near = neighbours[static_cast<std::size_t>(press.sensor)];
        if (!near.empty() && placement.chance(profile.noise.placement)) {
          press.sensor = near[placement.index(near.size())];
          misplaced = true;
        }
        press.pressure =
            std::clamp(press.pressure + pressure.normal(0.0, profile.noise.pressure), 0.0, 1.0);
        pattern.push_back(press.sensor);
        sensors += (sensors.empty() ? "" : "+") +
                   robot.sensors()[static_cast<std::size_t>(press.sensor)].name;
      }
      ++presses_here;
      auto response = studio.touch(presses);
      if (!response) return std::unexpected(response.error());
      if (!response->seen) {
        ++out.missed;
        continue;
      }
      TouchRecord record;
      record.index = out.touches++;
      record.keyframe = static_cast<int>(k);
      record.playing = playing;
      record.rules = join_rules(profile, plan->rules);
      bool first_use = false;
      for (int r : plan->rules) {
        first_use = first_use || !rules_pressed[static_cast<std::size_t>(r)];
        rules_pressed[static_cast<std::size_t>(r)] = true;
      }
      out.first_uses += first_use ? 1 : 0;
      record.sensors = sensors;
      record.misplaced = misplaced;
      record.error_before = max_abs(truth);
      record.answered = response->answered;
      out.misplaced += misplaced ? 1 : 0;

      const std::vector<double>& got = response->change;
      const std::vector<double>& want = plan->intended;
      record.intended = max_abs(want);
      record.along = dot(got, want) / std::max(dot(want, want), 1e-300);
      for (std::size_t j = 0; j < m; ++j) {
        record.across = std::max(record.across, std::abs(got[j] - record.along * want[j]));
      }
      bool right = false;
      if (profile.judge == Judge::kIntent) {
        // Within the tolerance of what was meant — and a response the wrong way, or one that
        // leaves the posture as far from the target as before, is wrong however small the step.
        const std::vector<double> after = difference(e, got);
        right = max_abs(difference(got, want)) <= tol + profile.slack * max_abs(want) &&
                dot(got, want) > 0.0 && dot(after, after) < dot(e, e);
      } else {
        // Progress in the error's length: the response must get at least min_progress of
        // the way the intended change would have gone, without spoiling another joint.
        double after_got = 0.0, after_want = 0.0;
        bool none_worse = true;
        for (std::size_t j = 0; j < m; ++j) {
          after_got += (e[j] - got[j]) * (e[j] - got[j]);
          after_want += (e[j] - want[j]) * (e[j] - want[j]);
          // Spoilt: noticeably farther from its target (by half the tolerance) and out of it.
          const double now = std::abs(e[j] - got[j]);
          if (now > tol && now > std::abs(e[j]) + 0.5 * tol) none_worse = false;
        }
        const double before = std::sqrt(dot(e, e));
        const double progress = before - std::sqrt(after_got);
        right = none_worse && progress > 0.0 &&
                progress >= profile.min_progress * (before - std::sqrt(after_want));
      }
      if (right) {
        p = response->posture;
        ++out.accepted;
        // It did what was meant: each instruction pressed is one the robot knows.
        if (!misplaced) {
          for (int r : plan->rules) known_alone[static_cast<std::size_t>(r)] = true;
        }
        if (max_abs(got) > 0.0) ++out.edits;
      } else if (looks_misplaced(response->read, plan->presses, misplaced) &&
                 notice.chance(profile.notice_misplaced)) {
        // The page shows the touch as read: the finger was on the wrong patch. Undo, press again.
        if (max_abs(got) > 0.0) {
          if (auto ok = studio.set_posture(p); !ok) return std::unexpected(ok.error());
          ++out.edits;
        }
        ++out.noticed;
        record.why = "noticed";
      } else {
        // Pedal: show what was meant, as well as a hand on sliders does it.
        std::vector<double> shown(m, 0.0);
        const double scale = show.uniform(profile.noise.show_min, profile.noise.show_max);
        for (std::size_t j = 0; j < m; ++j) {
          if (want[j] == 0.0) continue;
          shown[j] = scale * want[j] + show.normal(0.0, profile.noise.show);
          shown_joints += 1.0;
        }
        auto after = studio.teach(shown);
        if (!after) return std::unexpected(after.error());
        p = std::move(*after);
        ++out.taught;
        ++out.edits;
        record.taught = true;
        if (!misplaced) {
          if (plan->rules.size() == 1) {
            known_alone[static_cast<std::size_t>(plan->rules.front())] = true;
          } else if (std::ranges::any_of(plan->rules, [&](int r) {
                       return !known_alone[static_cast<std::size_t>(r)];
                     })) {
            cautious = true;
          }
        }
        std::ranges::sort(pattern);
        if (std::ranges::find(patterns_taught, pattern) == patterns_taught.end()) {
          record.why = "new";
          ++out.taught_new;
          patterns_taught.push_back(pattern);
        } else if (misplaced) {
          record.why = "misplaced";
          ++out.taught_misplaced;
        } else if (record.across > tol || record.along <= 0.0) {
          record.why = "wrong";
          ++out.taught_wrong;
        } else if (record.along < 1.0) {
          record.why = "small";
          ++out.taught_small;
        } else {
          record.why = "large";
          ++out.taught_large;
        }
      }
      record.error_after = max_abs(difference(target.posture, p));
      out.log.push_back(std::move(record));
    }
    if (auto ok = studio.keep_keyframe(); !ok) return std::unexpected(ok.error());
  }

  // What the motion is now, keyframe by keyframe.
  double sum2 = 0.0;
  for (const TargetKeyframe& target : profile.keyframes) {
    auto q = studio.seek(target.time);
    if (!q) return std::unexpected(q.error());
    const std::vector<double> e = difference(target.posture, *q);
    out.final_error = std::max(out.final_error, max_abs(e));
    sum2 += dot(e, e);
    out.keyframes_within += max_abs(e) <= tol + 1e-12 ? 1 : 0;
  }
  out.final_rms = profile.keyframes.empty()
                      ? 0.0
                      : std::sqrt(sum2 / static_cast<double>(profile.keyframes.size() * m));
  out.ratio =
      out.touches ? static_cast<double>(out.taught) / static_cast<double>(out.touches) : 0.0;
  out.corrections_per_touch =
      out.touches ? static_cast<double>(out.taught + out.slider_joints + out.noticed) /
                        static_cast<double>(out.touches)
                  : 0.0;
  const std::size_t quarter = out.touches / 4;
  if (quarter > 0) {
    out.ratio_first_quarter = taught_ratio(out.log, 0, quarter);
    out.ratio_last_quarter = taught_ratio(out.log, out.touches - quarter, out.touches);
  }

  const TimeModel& t = profile.time;
  const double keyframe_time = t.per_keyframe * static_cast<double>(profile.keyframes.size());
  out.modelled_minutes =
      (keyframe_time + t.touch * static_cast<double>(out.touches + out.missed) +
       t.teach * static_cast<double>(out.taught) + t.teach_per_joint * shown_joints +
       t.slider_per_joint * static_cast<double>(out.slider_joints) +
       t.undo * static_cast<double>(out.noticed)) /
      60.0;
  std::size_t slider_joints = 0;
  std::vector<double> previous = profile.start;
  for (const TargetKeyframe& target : profile.keyframes) {
    for (std::size_t j = 0; j < m; ++j) {
      slider_joints += std::abs(target.posture[j] - previous[j]) > tol ? 1 : 0;
    }
    previous = target.posture;
  }
  out.editor_minutes =
      (keyframe_time + t.slider_per_joint * static_cast<double>(slider_joints)) / 60.0;
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return out;
}

}  // namespace tbt::teach
