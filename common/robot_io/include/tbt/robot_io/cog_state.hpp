#pragma once
// The centre-of-mass topics (rt/tbt/cog_state: the estimate; rt/tbt/sim/cog_truth: the
// simulator's truth) filled from a state::CogEstimate, and the check a reader makes of a sample
// before it draws or uses one. Pure (no writers here): unit-tested and fuzzed without DDS.
#include <optional>
#include <string>

#include "tbt/state/cog_estimator.hpp"
#include "tbt_msgs.h"

namespace tbt::robot_io {

inline constexpr std::size_t kMaxSupportPoints = 64;  // CogState_.support at most
inline constexpr const char* kOdomFrame = "odom";     // the estimate's frame
inline constexpr const char* kWorldFrame = "world";   // the simulator's truth's frame
// |x|, |y| of a position, capture point or support point, m: 10 km of odometry at most.
inline constexpr double kMaxCogDistance = 1e4;
inline constexpr double kMaxCogHeight = 100.0;        // m
inline constexpr double kMaxCogSpeedMessage = 100.0;  // m/s

// `out` from `e` at `stamp` (UNIX s) in `frame`; more than kMaxSupportPoints support points keep
// the first ones (a hull of boxes' corners has far fewer).
void to_message(const state::CogEstimate& e, double stamp, const char* frame,
                tbt_msgs::msg::dds_::CogState_& out);

// Why `m` is not a CoG state to draw or use (a value not finite or beyond the bounds above, more
// than kMaxSupportPoints support points, a state code that is not COG_*, a frame that is neither),
// naming the field; else nothing.
std::optional<std::string> check_cog_state(const tbt_msgs::msg::dds_::CogState_& m);

}  // namespace tbt::robot_io
