#pragma once
// Private pieces of Description::load, one per input: the raw-XML scan of the URDF (tinyxml2),
// and the skin.csv reader. Kept apart so that the old TinyXML that urdfdom's header pulls in and
// tinyxml2 never meet in one translation unit.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/robot/description.hpp"

namespace tbt::robot::detail {

// "<path>:<line>: " (or "<path>: " for line <= 0): the prefix of every message about a file.
std::string where(const std::filesystem::path& file, int line = 0);

// The whole file as text, or "<path>: cannot open file ...".
Result<std::string> read_text(const std::filesystem::path& file);

struct XmlLink {
  std::string name;
  int line = 0;
  bool has_inertial = false;
};

struct XmlJoint {
  std::string name;
  std::string type;    // as written: revolute, continuous, prismatic, fixed
  std::string parent;  // link names
  std::string child;
  int line = 0;
};

// What the URDF says, in file order, checked for what urdfdom would only log: XML syntax,
// names missing or duplicated, joints naming links that do not exist, a link with two parents,
// no single root, cycles, joint types TbT does not model, actuated joints without <limit>.
struct XmlIndex {
  std::string robot_name;
  std::string root;  // the one link that is no joint's child
  std::vector<XmlLink> links;
  std::vector<XmlJoint> joints;
};

Result<XmlIndex> scan_urdf(const std::filesystem::path& file, const std::string& text);

// Reads and validates skin.csv against `links` (their names and collision boxes): format line,
// header, one row per sensor with id == row index, unique names, each patch on a face of its
// link's boxes. Row errors name the line and the field.
// `urdf_name` is only for messages ("link 'x' is not in robot.urdf").
Result<std::vector<Sensor>> read_skin(const std::filesystem::path& file,
                                      const std::vector<Link>& links, const std::string& urdf_name);
// The same from the file's text (`file` only names it in messages): pure, for the fuzzer
// (fuzz/skin_fuzz.cpp). Every message is valid UTF-8 and quotes at most 64 bytes of a field.
Result<std::vector<Sensor>> parse_skin(std::string_view text, const std::filesystem::path& file,
                                       const std::vector<Link>& links,
                                       const std::string& urdf_name);

}  // namespace tbt::robot::detail
