#include "message_check.hpp"

#include <cmath>
#include <initializer_list>

#include "tbt/core/text.hpp"
#include "tbt/robot_io/joint_command.hpp"

namespace tbt::recorder {

namespace msg = tbt_msgs::msg::dds_;
namespace smsg = sensor_msgs::msg::dds_;

Result<void> check_encapsulation(std::span<const std::uint8_t> cdr) {
  if (cdr.size() < 4) return make_error("it is shorter than a CDR encapsulation header");
  if (cdr[0] != 0x00 || cdr[1] > 0x01) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "%02x %02x", cdr[0], cdr[1]);
    return make_error(std::string("its encapsulation ") + hex +
                      " is not plain CDR (00 00 or 00 01, what the recorder writes)");
  }
  return {};
}

namespace {

// Collects the first implausible field, by name: the checks read as the type reads.
class Checker {
 public:
  Checker& finite(const char* field, double v) {
    if (why_.empty() && !std::isfinite(v)) why_ = std::string(field) + " is not finite";
    return *this;
  }
  template <class Range>
  Checker& all_finite(const char* field, const Range& values) {
    std::size_t i = 0;
    for (const auto v : values) {
      if (why_.empty() && !std::isfinite(v)) {
        why_ = std::string(field) + "[" + std::to_string(i) + "] is not finite";
        return *this;
      }
      ++i;
    }
    return *this;
  }
  Checker& text(const char* field, const std::string& s) {
    if (why_.empty() && !is_valid_utf8(s)) why_ = std::string(field) + " is not UTF-8";
    return *this;
  }
  Checker& all_text(const char* field, const std::vector<std::string>& values) {
    for (std::size_t i = 0; i < values.size() && why_.empty(); ++i) {
      if (!is_valid_utf8(values[i]))
        why_ = std::string(field) + "[" + std::to_string(i) + "] is not UTF-8";
    }
    return *this;
  }
  Checker& header(const std_msgs::msg::dds_::Header_& h) {
    return text("header.frame_id", h.frame_id());
  }
  Checker& vector3(const char* field, const geometry_msgs::msg::dds_::Vector3_& v) {
    return finite(field, v.x()).finite(field, v.y()).finite(field, v.z());
  }
  Checker& point(const char* field, const geometry_msgs::msg::dds_::Point_& p) {
    return finite(field, p.x()).finite(field, p.y()).finite(field, p.z());
  }
  Checker& quaternion(const char* field, const geometry_msgs::msg::dds_::Quaternion_& q) {
    return finite(field, q.x()).finite(field, q.y()).finite(field, q.z()).finite(field, q.w());
  }
  Result<void> result() const {
    if (why_.empty()) return {};
    return make_error(why_);
  }

 private:
  std::string why_;
};

}  // namespace

Result<void> check_values(const smsg::JointState_& m) {
  return Checker()
      .header(m.header())
      .all_text("name", m.name())
      .all_finite("position", m.position())
      .all_finite("velocity", m.velocity())
      .all_finite("effort", m.effort())
      .result();
}

Result<void> check_values(const smsg::Imu_& m) {
  return Checker()
      .header(m.header())
      .quaternion("orientation", m.orientation())
      .all_finite("orientation_covariance", m.orientation_covariance())
      .vector3("angular_velocity", m.angular_velocity())
      .all_finite("angular_velocity_covariance", m.angular_velocity_covariance())
      .vector3("linear_acceleration", m.linear_acceleration())
      .all_finite("linear_acceleration_covariance", m.linear_acceleration_covariance())
      .result();
}

Result<void> check_values(const msg::TactileFrame_& m) {
  return Checker().header(m.header()).all_finite("pressure", m.pressure()).result();
}

Result<void> check_values(const msg::Pedal_& m) {
  return Checker().header(m.header()).text("source", m.source()).result();
}

Result<void> check_values(const msg::JointCommand_& m) {
  if (auto r = Checker().header(m.header()).all_text("name", m.name()).result(); !r) return r;
  // The robot side's rule, against the joints the command names: a recording does not say which
  // robot it was made on, and a joint the robot lacks is refused there whole.
  const robot_io::JointTable joints(m.name());
  robot_io::ParsedCommand parsed;
  const auto view = robot_io::view(m);
  const auto verdict = robot_io::check_command(view, joints, parsed);
  if (!verdict.ok()) return make_error(robot_io::describe(verdict, view));
  return {};
}

Result<void> check_values(const msg::Interpretation_& m) {
  return Checker()
      .header(m.header())
      .all_finite("touch", m.touch())
      .all_finite("context_values", m.context_values())
      .all_finite("change", m.change())
      .all_finite("weights", m.weights())
      .text("end_reason", m.end_reason())
      .result();
}

Result<void> check_values(const msg::TeachRequest_& m) {
  return Checker()
      .header(m.header())
      .all_finite("touch", m.touch())
      .all_finite("context_values", m.context_values())
      .all_finite("shown_change", m.shown_change())
      .text("user", m.user())
      .text("motion", m.motion())
      .result();
}

Result<void> check_values(const msg::TeachingExample_& m) {
  return Checker()
      .header(m.header())
      .text("user", m.user())
      .all_finite("touch", m.touch())
      .all_finite("context_values", m.context_values())
      .all_finite("shown_change", m.shown_change())
      .all_finite("stored_change", m.stored_change())
      .all_finite("prediction_before", m.prediction_before())
      .text("motion", m.motion())
      .result();
}

Result<void> check_values(const msg::ExampleEdit_& m) {
  return Checker().header(m.header()).text("user", m.user()).result();
}

Result<void> check_values(const msg::Motion_& m) {
  Checker c;
  c.header(m.header()).text("name", m.name()).all_text("joint_names", m.joint_names());
  for (std::size_t k = 0; k < m.keyframes().size(); ++k) {
    const auto& kf = m.keyframes()[k];
    const std::string at = "keyframes[" + std::to_string(k) + "].";
    c.finite((at + "time").c_str(), kf.time()).all_finite((at + "position").c_str(), kf.position());
  }
  return c.result();
}

Result<void> check_values(const msg::EditorState_& m) {
  return Checker()
      .header(m.header())
      .finite("playhead", m.playhead())
      .text("motion", m.motion())
      .text("user", m.user())
      .result();
}

Result<void> check_values(const msg::TouchStimulus_& m) {
  return Checker()
      .header(m.header())
      .text("link", m.link())
      .vector3("point", m.point())
      .finite("force", m.force())
      .finite("duration", m.duration())
      .result();
}

Result<void> check_values(const msg::SimControl_& m) {
  return Checker()
      .header(m.header())
      .vector3("base_position", m.base_position())
      .quaternion("base_orientation", m.base_orientation())
      .result();
}

Result<void> check_values(const msg::Diagnostics_& m) {
  Checker c;
  c.header(m.header())
      .text("process", m.process())
      .text("host", m.host())
      .text("message", m.message())
      .all_text("roles", m.roles());
  for (const auto& kv : m.values())
    c.text("values[].key", kv.key()).text("values[].value", kv.value());
  return c.result();
}

Result<void> check_values(const std_msgs::msg::dds_::String_& m) {
  return Checker().text("data", m.data()).result();
}

Result<void> check_values(const msg::SkinDescription_& m) {
  Checker c;
  c.header(m.header()).text("robot", m.robot());
  for (const auto& p : m.patches()) {
    c.text("patches[].name", p.name())
        .text("patches[].link", p.link())
        .vector3("patches[].centre", p.centre())
        .vector3("patches[].normal", p.normal())
        .vector3("patches[].u_axis", p.u_axis())
        .finite("patches[].size_u", p.size_u())
        .finite("patches[].size_v", p.size_v())
        .finite("patches[].full_scale", p.full_scale());
  }
  return c.result();
}

Result<void> check_values(const msg::CogState_& m) {
  Checker c;
  c.header(m.header())
      .point("position", m.position())
      .vector3("velocity", m.velocity())
      .point("capture_point", m.capture_point())
      .finite("support_margin", m.support_margin())
      .finite("capture_margin", m.capture_margin());
  for (const auto& p : m.support()) c.point("support[]", p);
  return c.result();
}

}  // namespace tbt::recorder
