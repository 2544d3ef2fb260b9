#include "tbt/analysis/learning_curve.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace tbt::analysis {

Result<LearningCurve> learning_curve(std::span<const double> touch_times,
                                     std::span<const double> teach_times,
                                     const LearningCurveOptions& options) {
  const double window = options.window;
  if (touch_times.empty()) return make_error("learning curve: no touches");
  if (std::isnan(window) || !(window > 0.0))
    return make_error("learning curve: window must be > 0");
  std::vector<double> touches(touch_times.begin(), touch_times.end());
  std::vector<double> teaches(teach_times.begin(), teach_times.end());
  const auto finite = [](double t) { return std::isfinite(t); };
  if (!std::ranges::all_of(touches, finite) || !std::ranges::all_of(teaches, finite)) {
    return make_error("learning curve: a non-finite time");
  }
  std::ranges::sort(touches);
  std::ranges::sort(teaches);

  // Teachings per touch: the latest touch at or before the teaching; one earlier than every
  // touch as the options say.
  LearningCurve curve;
  std::vector<std::size_t> taught(touches.size(), 0);
  for (double t : teaches) {
    const auto after = std::ranges::upper_bound(touches, t);
    if (after == touches.begin() && options.early == EarlyTeaching::kLeaveOut) {
      ++curve.left_out;
      continue;
    }
    const auto index = after == touches.begin() ? 0 : (after - touches.begin()) - 1;
    ++taught[static_cast<std::size_t>(index)];
    ++curve.teachings;
  }
  std::vector<std::size_t> prefix(touches.size() + 1, 0);  // teachings of touches [0, j)
  for (std::size_t j = 0; j < touches.size(); ++j) prefix[j + 1] = prefix[j] + taught[j];

  const auto n = static_cast<double>(touches.size());
  const auto total = static_cast<double>(curve.teachings);
  std::vector<CurvePoint>& out = curve.points;
  out.reserve(touches.size());
  std::size_t first = 0;  // first touch inside (t_j - window, t_j]
  for (std::size_t j = 0; j < touches.size(); ++j) {
    while (!(touches[first] > touches[j] - window)) ++first;
    const auto in_window = static_cast<double>(j + 1 - first);
    const auto taught_so_far = prefix[j + 1];
    out.push_back({touches[j], 100.0 * static_cast<double>(j + 1) / n, j + 1, taught_so_far,
                   static_cast<double>(prefix[j + 1] - prefix[first]) / in_window,
                   static_cast<double>(taught_so_far) / static_cast<double>(j + 1),
                   total > 0.0 ? static_cast<double>(taught_so_far) / total : 0.0});
  }
  return curve;
}

Table to_table(std::span<const CurvePoint> points, int precision) {
  Table out({"time", "touch_percent", "touches", "taught", "windowed_ratio", "cumulative_ratio",
             "taught_fraction"});
  for (const CurvePoint& p : points) {
    // Times to the millisecond and percentages to 2 decimals when rounded; every digit in full.
    const bool full = precision < 0;
    (void)out.add_row({format_number(p.time, full ? precision : 3),
                       format_number(p.touch_percent, full ? precision : 2),
                       std::to_string(p.touches), std::to_string(p.taught),
                       format_number(p.windowed_ratio, precision),
                       format_number(p.cumulative_ratio, precision),
                       format_number(p.taught_fraction, precision)});
  }
  return out;
}

}  // namespace tbt::analysis
