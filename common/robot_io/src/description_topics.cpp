#include "tbt/robot_io/description_topics.hpp"

#include <fstream>
#include <sstream>

#include "tbt/dds/time.hpp"

namespace tbt::robot_io {

namespace {

geometry_msgs::msg::dds_::Vector3_ vector3(const Eigen::Vector3d& v) {
  geometry_msgs::msg::dds_::Vector3_ out;
  out.x(v.x());
  out.y(v.y());
  out.z(v.z());
  return out;
}

}  // namespace

tbt_msgs::msg::dds_::SkinDescription_ skin_description(const robot::Description& robot,
                                                       double stamp) {
  tbt_msgs::msg::dds_::SkinDescription_ d;
  d.header().stamp(dds::to_stamp(stamp));
  d.robot(robot.name());
  d.fingerprint(robot.fingerprint());
  for (const auto& s : robot.sensors()) {
    tbt_msgs::msg::dds_::SkinPatch_ p;
    p.id(s.id);
    p.name(s.name);
    p.link(robot.links()[static_cast<std::size_t>(s.link)].name);
    p.centre(vector3(s.centre));
    p.normal(vector3(s.normal));
    p.u_axis(vector3(s.u_axis));
    p.size_u(s.size.x());
    p.size_v(s.size.y());
    p.full_scale(s.full_scale);
    d.patches().push_back(std::move(p));
  }
  return d;
}

Result<std::unique_ptr<DescriptionWriters>> DescriptionWriters::create(
    dds::Participant& participant, const robot::Description& robot, double stamp) {
  std::ifstream in(robot.urdf_path());
  std::stringstream text;
  text << in.rdbuf();
  if (!in) return make_error("cannot read " + robot.urdf_path().string() + " to publish it");
  std::unique_ptr<DescriptionWriters> w(new DescriptionWriters());
  auto urdf = participant.make_writer(topics::kRobotDescription);
  if (!urdf) return std::unexpected(urdf.error());
  auto skin = participant.make_writer(topics::kSkinDescription);
  if (!skin) return std::unexpected(skin.error());
  w->urdf_ = std::move(*urdf);
  w->skin_ = std::move(*skin);
  std_msgs::msg::dds_::String_ s;
  s.data(text.str());
  if (!w->urdf_->write(s)) return make_error("rt/robot_description: the write failed");
  if (!w->skin_->write(skin_description(robot, stamp)))
    return make_error("rt/tbt/skin_description: the write failed");
  return w;
}

}  // namespace tbt::robot_io
