// The plausibility of a taught example (record.hpp): one function for the live path, insert(),
// import and the rows read back.
#include "tbt/examples/record.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "tbt/core/text.hpp"

namespace tbt::examples {
namespace {

template <class... A>
std::string cat(const A&... parts) {
  std::ostringstream out;
  (out << ... << parts);
  return out.str();
}

// Shortest text that reads back the same (1e+30, 0.1, 10 rather than 1e+01, NaN).
std::string number(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  std::string best = buf;
  for (int precision = 1; precision < 17; ++precision) {
    char shorter[40];
    std::snprintf(shorter, sizeof shorter, "%.*g", precision, v);
    if (std::strtod(shorter, nullptr) == v && std::strlen(shorter) < best.size()) best = shorter;
  }
  return best;
}

std::string length(const char* field, std::size_t got, std::size_t want, const char* per) {
  return cat("field '", field, "': ", got, " values, expected ", want, " (one per ", per, ")");
}

template <class T>
std::optional<std::string> finite(const char* field, std::span<const T> v) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      return cat("field '", field, "[", i, "]': ", number(v[i]), ", not finite (NaN or infinity)");
    }
  }
  return std::nullopt;
}

std::string name_of(const std::vector<std::string>& names, std::size_t i, const char* what) {
  if (i >= names.size() || names[i].empty()) return {};
  return cat(" (", what, " ", names[i], ")");
}

double span_of(const Limits& l, std::size_t m) {
  const double span = l.upper[m] - l.lower[m];
  return std::isfinite(span) ? span : kContinuousSpan;
}

// Each |v[m]| at most `spans` times motor m's span.
std::optional<std::string> within_spans(const char* field, std::span<const double> v,
                                        const Limits& l, double spans) {
  for (std::size_t m = 0; m < v.size() && m < l.lower.size(); ++m) {
    const double bound = spans * span_of(l, m);
    if (std::abs(v[m]) > bound) {
      return cat("field '", field, "[", m, "]'", name_of(l.motors, m, "joint"), ": ", number(v[m]),
                 ", more than ", spans == 1.0 ? "" : cat(number(spans), " times "),
                 "the joint's range (", number(span_of(l, m)), " between its limits)");
    }
  }
  return std::nullopt;
}

bool limits_fit(const Limits& l, const RobotInfo& robot) {
  return l.lower.size() == robot.motors && l.upper.size() == robot.motors;
}

}  // namespace

std::vector<double> fit_context(std::span<const double> stored, std::size_t motors,
                                bool cog_velocity) {
  const std::size_t base = base_context(motors), cog = cog_context(motors);
  if (stored.size() != base && stored.size() != cog) {
    throw std::invalid_argument(cat(
        "fit_context: a context of ", stored.size(), " values for ", motors, " motors is neither ",
        base, " (the joints and the tilt) nor ", cog, " (with the CoG velocity)"));
  }
  std::vector<double> out(
      stored.begin(),
      stored.begin() + static_cast<std::ptrdiff_t>(cog_velocity ? stored.size() : base));
  out.resize(cog_velocity ? cog : base, 0.0);  // the CoG at rest where it was not measured
  return out;
}

const char* to_string(ExampleState state) {
  return state == ExampleState::kDisabled ? "disabled" : "active";
}

std::optional<std::string> check_teaching(std::span<const float> touch,
                                          std::span<const double> context,
                                          std::span<const double> shown, const RobotInfo& robot) {
  if (touch.size() != robot.sensors) return length("touch", touch.size(), robot.sensors, "sensor");
  const std::size_t base = base_context(robot.motors), cog = cog_context(robot.motors);
  if (context.size() != base && context.size() != cog) {
    return cat("field 'context': ", context.size(), " values, expected ", base,
               " (the joints and the tilt) or ", cog,
               " (the joints, the tilt and the CoG velocity)");
  }
  if (shown.size() != robot.motors) return length("shown", shown.size(), robot.motors, "motor");
  if (auto bad = finite("touch", touch)) return bad;
  if (auto bad = finite("context", context)) return bad;
  if (auto bad = finite("shown", shown)) return bad;
  if (!robot.limits) return std::nullopt;
  const Limits& l = *robot.limits;
  if (!limits_fit(l, robot)) {
    return cat("the robot's limits name ", l.lower.size(), " motors, the robot has ", robot.motors);
  }
  for (std::size_t s = 0; s < touch.size(); ++s) {
    if (!(touch[s] >= 0.0f) || touch[s] > l.touch_max) {
      return cat("field 'touch[", s, "]'", name_of(l.sensors, s, "sensor"), ": ", number(touch[s]),
                 ", outside the sensor's range [0, ", number(l.touch_max), "]");
    }
  }
  // The context: the measured joints, then the tilt vector, then (optionally) CoG velocity.
  for (std::size_t m = 0; m < robot.motors && m < context.size(); ++m) {
    const double lo = l.lower[m] - kJointSlack, hi = l.upper[m] + kJointSlack;
    if (context[m] < lo || context[m] > hi) {
      return cat("field 'context[", m, "]'", name_of(l.motors, m, "joint"), ": ",
                 number(context[m]), ", outside the joint's limits [", number(l.lower[m]), ", ",
                 number(l.upper[m]), "] (", number(kJointSlack), " past them at most)");
    }
  }
  const double tilt = std::hypot(context[robot.motors], context[robot.motors + 1]);
  if (tilt > kMaxTilt + 1e-9) {
    return cat("field 'context[", robot.motors, "..", robot.motors + 1, "]': a tilt of ",
               number(tilt), " rad, more than pi");
  }
  for (std::size_t i = base; i < context.size(); ++i) {  // the CoG layout's velocity
    if (std::abs(context[i]) > kMaxCogSpeed) {
      return cat("field 'context[", i, "]' (CoG velocity): ", number(context[i]),
                 " m/s, more than ", number(kMaxCogSpeed));
    }
  }
  return within_spans("shown", shown, l, 1.0);
}

std::optional<std::string> check_record(const Record& r, const RobotInfo& robot) {
  if (auto bad = check_teaching(r.touch, r.context, r.shown, robot)) return bad;
  const std::pair<const char*, const std::vector<double>*> derived[] = {
      {"stored", &r.stored}, {"prediction_before", &r.prediction_before}};
  for (auto [name, v] : derived) {
    if (v->size() != robot.motors) return length(name, v->size(), robot.motors, "motor");
    if (auto bad = finite(name, std::span<const double>(*v))) return bad;
    if (robot.limits) {
      if (auto bad = within_spans(name, *v, *robot.limits, kDerivedSpans)) return bad;
    }
  }
  if (!std::isfinite(r.time)) return std::string("field 'time': not finite (NaN or infinity)");
  if (r.keyframe < -1) return cat("field 'keyframe': ", r.keyframe, " (an index, or -1 for none)");
  const std::pair<const char*, const std::string*> text_fields[] = {
      {"user", &r.user}, {"motion", &r.motion}, {"config", &r.config}};
  for (auto [name, s] : text_fields) {
    if (!is_valid_utf8(*s)) return cat("field '", name, "': not valid UTF-8");
  }
  const int state = static_cast<int>(r.state);
  if (state != static_cast<int>(ExampleState::kActive) &&
      state != static_cast<int>(ExampleState::kDisabled)) {
    return cat("field 'state': ", state, " (0 active or 1 disabled)");
  }
  return std::nullopt;
}

}  // namespace tbt::examples
