#include "robot_channels.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

namespace tbt::foxglove {
namespace {

using Json = nlohmann::json;

Json vec3(const Eigen::Vector3d& v) {
  return Json{{"x", v.x()}, {"y", v.y()}, {"z", v.z()}};
}
Json quat(const Eigen::Quaterniond& q) {
  return Json{{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}};
}
Json stamp(std::uint64_t ns) {
  return Json{{"sec", ns / 1000000000ULL}, {"nsec", ns % 1000000000ULL}};
}
std::string dump(const Json& j) {
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

// A JSON schema object with the given properties, all required.
Json object_schema(Json properties) {
  Json required = Json::array();
  for (const auto& [k, v] : properties.items()) required.push_back(k);
  return Json{{"type", "object"}, {"properties", std::move(properties)}, {"required", required}};
}
Json number() {
  return Json{{"type", "number"}};
}
Json xyz() {
  return object_schema({{"x", number()}, {"y", number()}, {"z", number()}});
}
Json xyzw() {
  return object_schema({{"x", number()}, {"y", number()}, {"z", number()}, {"w", number()}});
}
Json time_schema() {
  return object_schema({{"sec", Json{{"type", "integer"}}}, {"nsec", Json{{"type", "integer"}}}});
}
Json array_of(Json items) {
  return Json{{"type", "array"}, {"items", std::move(items)}};
}

}  // namespace

std::string string_cdr(const std::string& text) {
  // Encapsulation CDR_LE, then the string: uint32 length counting the terminating NUL.
  const auto n = static_cast<std::uint32_t>(text.size() + 1);
  std::string out = {0, 1, 0, 0};
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>(n >> (8 * i)));
  out += text;
  out.push_back('\0');
  return out;
}

std::string skin_map_json(const robot::Description& robot) {
  Json sensors = Json::array();
  auto arr = [](const auto& v) {
    Json a = Json::array();
    for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
    return a;
  };
  for (const auto& s : robot.sensors()) {
    sensors.push_back({{"id", s.id},
                       {"name", s.name},
                       {"link", robot.links()[s.link].name},
                       {"centre", arr(s.centre)},
                       {"normal", arr(s.normal)},
                       {"u_axis", arr(s.u_axis)},
                       {"size", arr(s.size)},
                       {"full_scale", s.full_scale}});
  }
  return dump(Json{{"robot", robot.name()}, {"sensors", std::move(sensors)}});
}

std::string skin_map_schema() {
  const Json v3 = Json{{"type", "array"}, {"items", number()}, {"minItems", 3}, {"maxItems", 3}};
  const Json v2 = Json{{"type", "array"}, {"items", number()}, {"minItems", 2}, {"maxItems", 2}};
  const Json sensor = object_schema({{"id", Json{{"type", "integer"}}},
                                     {"name", Json{{"type", "string"}}},
                                     {"link", Json{{"type", "string"}}},
                                     {"centre", v3},
                                     {"normal", v3},
                                     {"u_axis", v3},
                                     {"size", v2},
                                     {"full_scale", number()}});
  Json s = object_schema({{"robot", Json{{"type", "string"}}}, {"sensors", array_of(sensor)}});
  s["title"] = "tbt.SkinMap";
  s["description"] =
      "The robot's tactile sensors in the link frames (m, N), indexed like the "
      "pressures of rt/tbt/tactile";
  return dump(s);
}

std::string frame_transforms_json(const robot::Description& robot,
                                  std::span<const std::string> names,
                                  std::span<const double> positions, std::uint64_t stamp_ns) {
  std::vector<double> by_joint(robot.joints().size(), 0.0);
  const std::size_t n = std::min(names.size(), positions.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (const auto j = robot.joint_index(names[i]); j && std::isfinite(positions[i])) {
      by_joint[static_cast<std::size_t>(*j)] = positions[i];
    }
  }
  const Json t = stamp(stamp_ns);
  Json transforms = Json::array();
  Eigen::Isometry3d root = Eigen::Isometry3d::Identity();
  root.translation().z() = robot.standing_height();
  auto add = [&](const std::string& parent, const std::string& child, const Eigen::Isometry3d& x) {
    transforms.push_back({{"timestamp", t},
                          {"parent_frame_id", parent},
                          {"child_frame_id", child},
                          {"translation", vec3(x.translation())},
                          {"rotation", quat(Eigen::Quaterniond(x.rotation()))}});
  };
  add(kWorldFrame, robot.links()[0].name, root);
  for (std::size_t j = 0; j < robot.joints().size(); ++j) {
    const auto& joint = robot.joints()[j];
    add(robot.links()[joint.parent_link].name, robot.links()[joint.child_link].name,
        robot::joint_transform(joint, by_joint[j]));
  }
  return dump(Json{{"transforms", std::move(transforms)}});
}

std::string frame_transforms_schema() {
  const Json tf = object_schema({{"timestamp", time_schema()},
                                 {"parent_frame_id", Json{{"type", "string"}}},
                                 {"child_frame_id", Json{{"type", "string"}}},
                                 {"translation", xyz()},
                                 {"rotation", xyzw()}});
  Json s = object_schema({{"transforms", array_of(tf)}});
  s["title"] = "foxglove.FrameTransforms";
  return dump(s);
}

std::string skin_scene_json(const robot::Description& robot, std::span<const float> pressures,
                            std::uint64_t stamp_ns) {
  const Json t = stamp(stamp_ns);
  Json entities = Json::array();
  for (std::size_t l = 0; l < robot.links().size(); ++l) {
    const auto& ids = robot.link_sensors(static_cast<int>(l));
    if (ids.empty()) continue;
    Json cubes = Json::array();
    for (const int id : ids) {
      const auto& s = robot.sensors()[static_cast<std::size_t>(id)];
      const double p = static_cast<std::size_t>(id) < pressures.size() &&
                               std::isfinite(pressures[static_cast<std::size_t>(id)])
                           ? std::clamp<double>(pressures[static_cast<std::size_t>(id)], 0.0, 1.0)
                           : 0.0;
      Eigen::Matrix3d axes;
      axes.col(0) = s.u_axis;
      axes.col(1) = s.normal.cross(s.u_axis);
      axes.col(2) = s.normal;
      const double thickness = 0.003;
      // Half its thickness outside the surface, so the box shows over the link's own.
      const Eigen::Vector3d centre = s.centre + s.normal * (thickness / 2);
      cubes.push_back(
          {{"pose", {{"position", vec3(centre)}, {"orientation", quat(Eigen::Quaterniond(axes))}}},
           {"size", {{"x", s.size.x()}, {"y", s.size.y()}, {"z", thickness}}},
           {"color",
            {{"r", 0.3 + 0.7 * p},
             {"g", 0.5 - 0.4 * p},
             {"b", 0.9 - 0.8 * p},
             {"a", 0.6 + 0.35 * p}}}});
    }
    entities.push_back({{"timestamp", t},
                        {"frame_id", robot.links()[l].name},
                        {"id", "skin/" + robot.links()[l].name},
                        {"lifetime", {{"sec", 0}, {"nsec", 0}}},
                        {"frame_locked", true},
                        {"metadata", Json::array()},
                        {"arrows", Json::array()},
                        {"cubes", std::move(cubes)},
                        {"spheres", Json::array()},
                        {"cylinders", Json::array()},
                        {"lines", Json::array()},
                        {"triangles", Json::array()},
                        {"texts", Json::array()},
                        {"models", Json::array()}});
  }
  return dump(Json{{"deletions", Json::array()}, {"entities", std::move(entities)}});
}

std::string skin_scene_schema() {
  const Json pose = object_schema({{"position", xyz()}, {"orientation", xyzw()}});
  const Json color =
      object_schema({{"r", number()}, {"g", number()}, {"b", number()}, {"a", number()}});
  const Json cube = object_schema({{"pose", pose}, {"size", xyz()}, {"color", color}});
  const Json entity = object_schema({{"timestamp", time_schema()},
                                     {"frame_id", Json{{"type", "string"}}},
                                     {"id", Json{{"type", "string"}}},
                                     {"lifetime", time_schema()},
                                     {"frame_locked", Json{{"type", "boolean"}}},
                                     {"cubes", array_of(cube)}});
  Json s = object_schema({{"deletions", Json{{"type", "array"}}}, {"entities", array_of(entity)}});
  s["title"] = "foxglove.SceneUpdate";
  return dump(s);
}

}  // namespace tbt::foxglove
