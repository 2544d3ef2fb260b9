#include "tbt/robot_io/cog_state.hpp"

#include <cmath>

#include "tbt/dds/time.hpp"

namespace tbt::robot_io {

namespace tmsg = tbt_msgs::msg::dds_;

void to_message(const state::CogEstimate& e, double stamp, const char* frame,
                tmsg::CogState_& out) {
  out.header().stamp(dds::to_stamp(stamp));
  out.header().frame_id(frame);
  out.position().x(e.position.x());
  out.position().y(e.position.y());
  out.position().z(e.position.z());
  out.velocity().x(e.velocity.x());
  out.velocity().y(e.velocity.y());
  out.velocity().z(e.velocity.z());
  out.capture_point().x(e.capture_point.x());
  out.capture_point().y(e.capture_point.y());
  out.capture_point().z(0.0);
  const std::size_t n = std::min(e.support.size(), kMaxSupportPoints);
  out.support().resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    out.support()[i].x(e.support[i].x());
    out.support()[i].y(e.support[i].y());
    out.support()[i].z(0.0);
  }
  out.support_margin(e.support_margin);
  out.capture_margin(e.capture_margin);
  out.state(static_cast<std::uint8_t>(e.status));
}

namespace {

std::optional<std::string> check_point(const char* field, double x, double y, double z,
                                       double bound_z) {
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
    return std::string(field) + ": a value that is not a number";
  }
  if (std::abs(x) > kMaxCogDistance || std::abs(y) > kMaxCogDistance || std::abs(z) > bound_z) {
    return std::string(field) + ": (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
           std::to_string(z) + ") m, beyond " + std::to_string(kMaxCogDistance) + " m across or " +
           std::to_string(bound_z) + " m up";
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> check_cog_state(const tmsg::CogState_& m) {
  const std::string& frame = m.header().frame_id();
  if (frame != kOdomFrame && frame != kWorldFrame) {
    return "header.frame_id: '" + frame.substr(0, 32) + "', not '" + kOdomFrame + "' or '" +
           kWorldFrame + "'";
  }
  if (auto why = check_point("position", m.position().x(), m.position().y(), m.position().z(),
                             kMaxCogHeight)) {
    return why;
  }
  const auto& v = m.velocity();
  if (!std::isfinite(v.x()) || !std::isfinite(v.y()) || !std::isfinite(v.z()) ||
      std::sqrt(v.x() * v.x() + v.y() * v.y() + v.z() * v.z()) > kMaxCogSpeedMessage) {
    return "velocity: not finite or faster than " + std::to_string(kMaxCogSpeedMessage) + " m/s";
  }
  if (auto why = check_point("capture_point", m.capture_point().x(), m.capture_point().y(),
                             m.capture_point().z(), 0.0)) {
    return why;
  }
  if (m.support().size() > kMaxSupportPoints) {
    return "support: " + std::to_string(m.support().size()) + " points, more than " +
           std::to_string(kMaxSupportPoints);
  }
  for (const auto& p : m.support()) {
    if (auto why = check_point("support[]", p.x(), p.y(), p.z(), 0.0)) return why;
  }
  for (double margin : {m.support_margin(), m.capture_margin()}) {
    if (!std::isfinite(margin) || std::abs(margin) > kMaxCogDistance) {
      return "support_margin/capture_margin: " + std::to_string(margin) + " m";
    }
  }
  if (m.state() > tbt_msgs::msg::COG_FALLING) {
    return "state: " + std::to_string(m.state()) + ", not a COG_* code";
  }
  return std::nullopt;
}

}  // namespace tbt::robot_io
