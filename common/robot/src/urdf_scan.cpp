// The raw-XML pass over the URDF, before urdfdom: urdfdom sorts links and joints by name (we need
// the file order: it is the motor order) and reports structural errors only through
// console_bridge, without line numbers. Here every such error becomes a precise message.
#include <tinyxml2.h>

#include <fstream>
#include <map>
#include <sstream>

#include "loader.hpp"

namespace tbt::robot::detail {

std::string where(const std::filesystem::path& file, int line) {
  std::string text = file.string();
  if (line > 0) text += ":" + std::to_string(line);
  return text + ": ";
}

Result<std::string> read_text(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    return make_error(where(file) + "cannot open file: " +
                      (std::filesystem::exists(file, ec) ? "not a regular file" : "no such file"));
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) return make_error(where(file) + "cannot open file for reading");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

namespace {

std::string attribute(const tinyxml2::XMLElement* element, const char* name) {
  const char* value = element->Attribute(name);
  return value == nullptr ? std::string() : std::string(value);
}

bool actuated(const std::string& type) {
  return type == "revolute" || type == "continuous" || type == "prismatic";
}

}  // namespace

Result<XmlIndex> scan_urdf(const std::filesystem::path& file, const std::string& text) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(text.data(), text.size()) != tinyxml2::XML_SUCCESS) {
    // ErrorStr() repeats the id and line; the id's name is the useful part, plus any detail.
    std::string detail = doc.ErrorStr() == nullptr ? "" : doc.ErrorStr();
    const auto colon = detail.find(": ");
    detail = colon == std::string::npos ? std::string() : " (" + detail.substr(colon + 2) + ")";
    return make_error(where(file, doc.ErrorLineNum()) + "XML syntax error: " +
                      tinyxml2::XMLDocument::ErrorIDToName(doc.ErrorID()) + detail);
  }
  const tinyxml2::XMLElement* robot = doc.RootElement();
  if (robot == nullptr || std::string(robot->Name()) != "robot") {
    return make_error(where(file, robot ? robot->GetLineNum() : 0) +
                      "the root element must be <robot>");
  }
  XmlIndex index;
  index.robot_name = attribute(robot, "name");
  if (index.robot_name.empty()) {
    return make_error(where(file, robot->GetLineNum()) + "<robot> has no name attribute");
  }

  std::map<std::string, int> link_line;
  for (auto* e = robot->FirstChildElement("link"); e; e = e->NextSiblingElement("link")) {
    XmlLink link{attribute(e, "name"), e->GetLineNum(),
                 e->FirstChildElement("inertial") != nullptr};
    if (link.name.empty()) return make_error(where(file, link.line) + "<link> has no name");
    if (auto [it, added] = link_line.emplace(link.name, link.line); !added) {
      return make_error(where(file, link.line) + "link '" + link.name +
                        "': duplicate link name (first on line " + std::to_string(it->second) +
                        ")");
    }
    index.links.push_back(std::move(link));
  }
  if (index.links.empty()) return make_error(where(file) + "<robot> has no <link>");

  std::map<std::string, int> joint_line;
  std::map<std::string, std::string> parent_joint_of;  // child link -> joint
  for (auto* e = robot->FirstChildElement("joint"); e; e = e->NextSiblingElement("joint")) {
    XmlJoint joint{attribute(e, "name"), attribute(e, "type"), "", "", e->GetLineNum()};
    const std::string at = where(file, joint.line);
    if (joint.name.empty()) return make_error(at + "<joint> has no name");
    const std::string what = at + "joint '" + joint.name + "': ";
    if (auto [it, added] = joint_line.emplace(joint.name, joint.line); !added) {
      return make_error(what + "duplicate joint name (first on line " + std::to_string(it->second) +
                        ")");
    }
    if (joint.type == "floating" || joint.type == "planar") {
      return make_error(what + "type '" + joint.type +
                        "' is not supported (revolute, continuous, prismatic or fixed)");
    }
    if (!actuated(joint.type) && joint.type != "fixed") {
      return make_error(what + "unknown type '" + joint.type + "'");
    }
    for (const char* role : {"parent", "child"}) {
      const tinyxml2::XMLElement* element = e->FirstChildElement(role);
      const std::string name = element ? attribute(element, "link") : std::string();
      if (name.empty()) {
        return make_error(what + "no <" + role + " link=\"...\"/> element");
      }
      if (!link_line.contains(name)) {
        return make_error(what + role + " link '" + name + "' is not defined");
      }
      (std::string(role) == "parent" ? joint.parent : joint.child) = name;
    }
    if (joint.parent == joint.child) {
      return make_error(what + "parent and child are the same link '" + joint.child + "'");
    }
    if (auto [it, added] = parent_joint_of.emplace(joint.child, joint.name); !added) {
      return make_error(what + "link '" + joint.child + "' is already the child of joint '" +
                        it->second + "' (a link has one parent)");
    }
    if (actuated(joint.type)) {
      // urdfdom refuses these too, but only says so on the console.
      const tinyxml2::XMLElement* limit = e->FirstChildElement("limit");
      if (limit == nullptr || limit->Attribute("effort") == nullptr ||
          limit->Attribute("velocity") == nullptr) {
        return make_error(what +
                          "an actuated joint needs <limit effort=\"...\" velocity=\"...\"/>");
      }
    }
    index.joints.push_back(std::move(joint));
  }

  std::vector<std::string> roots;
  for (const XmlLink& link : index.links) {
    if (!parent_joint_of.contains(link.name)) roots.push_back(link.name);
  }
  if (roots.size() != 1) {
    std::string names;
    for (const std::string& name : roots) names += (names.empty() ? "'" : ", '") + name + "'";
    return make_error(where(file) + (roots.empty()
                                         ? "no root link: the joints form a cycle"
                                         : "several root links (" + names +
                                               "): every link but one must be a joint's child"));
  }
  index.root = roots.front();

  // One root and one parent per link: a link unreachable from the root sits on a cycle.
  std::map<std::string, std::vector<std::string>> children;
  for (const XmlJoint& joint : index.joints) children[joint.parent].push_back(joint.child);
  std::map<std::string, bool> seen{{index.root, true}};
  std::vector<std::string> stack{index.root};
  while (!stack.empty()) {
    const std::string name = stack.back();
    stack.pop_back();
    for (const std::string& child : children[name]) {
      if (!seen[child]) {
        seen[child] = true;
        stack.push_back(child);
      }
    }
  }
  for (const XmlLink& link : index.links) {
    if (!seen[link.name]) {
      return make_error(where(file, link.line) + "link '" + link.name +
                        "' is not connected to the root '" + index.root +
                        "' (its joints form a cycle)");
    }
  }
  return index;
}

}  // namespace tbt::robot::detail
