#pragma once
// The ratio of taught instructions to touches over time, paper 000 (Teaching by Touching:
// Interpretation of Tactile Instructions..., section IV, Fig. 5): its x axis is the cumulative
// percentage of touches, its solid line the ratio of meanings taught to touches, its dashed line
// the meanings taught so far over all meanings the user taught.
//
// Each teaching is attributed to the latest touch at or before it (the pedal is pressed during or
// after the touch it corrects). A teaching before the first touch has no touch of its own: a
// recording that starts mid-session holds the interpreter's whole history, republished at start,
// which would all go to the first touch. It is left out and counted (EarlyTeaching::kLeaveOut,
// the default), or, for a caller who knows every touch is there, given to the first touch
// (kFirstTouch). At the j-th touch (time t_j, 1-based j, N touches, T teachings attributed):
//   touch_percent    = 100 j / N
//   windowed_ratio   = (teachings of the touches in (t_j - window, t_j]) / (those touches)
//   cumulative_ratio = (teachings of touches 1 ... j) / j
//   taught_fraction  = (teachings of touches 1 ... j) / T        (0 when T = 0)
// The papers' "ratio decreases over time": users teach less as the taught meanings get reused.
#include <limits>
#include <span>
#include <vector>

#include "tbt/analysis/table.hpp"
#include "tbt/core/error.hpp"

namespace tbt::analysis {

struct CurvePoint {
  double time = 0.0;  // t_j, s
  double touch_percent = 0.0;
  std::size_t touches = 0;  // j
  std::size_t taught = 0;   // teachings of touches 1 ... j
  double windowed_ratio = 0.0;
  double cumulative_ratio = 0.0;
  double taught_fraction = 0.0;
};

enum class EarlyTeaching {
  kLeaveOut,    // a teaching before the first touch is left out (counted)
  kFirstTouch,  // it goes to the first touch
};

struct LearningCurveOptions {
  double window = 300.0;  // s, > 0; infinity gives the cumulative ratio
  EarlyTeaching early = EarlyTeaching::kLeaveOut;
};

struct LearningCurve {
  std::vector<CurvePoint> points;  // one per touch, in time order
  std::size_t teachings = 0;       // T: attributed to a touch
  std::size_t left_out = 0;        // before the first touch, left out
};

// Times in s, in any order (sorted here). Errors: no touches, a non-finite time, a window that is
// not > 0.
Result<LearningCurve> learning_curve(std::span<const double> touch_times,
                                     std::span<const double> teach_times,
                                     const LearningCurveOptions& options = {});

// Columns "time", "touch_percent", "touches", "taught", "windowed_ratio", "cumulative_ratio",
// "taught_fraction".
Table to_table(std::span<const CurvePoint> points, int precision = 4);

}  // namespace tbt::analysis
