// libFuzzer target: any byte string as a skin.csv (detail::parse_skin), read against the links of
// each shipped robot (their geometry generated into skin_fuzz_links.hpp by links_header.cpp: the
// fuzzer cannot link urdfdom). Beyond "no crash, no sanitizer report" it checks, for every input:
//   - a refusal is a message that starts with the file, is valid UTF-8 and short;
//   - an accepted map keeps every rule of the format (README.md here): ids 0, 1, 2, … in order,
//     names unique, UTF-8, without blanks or control characters, each link one of the robot's with
//     a collision box, every number finite, normal and u axis unit and perpendicular, the centre on
//     a face of one of the link's boxes (within 2 mm), size > 0, full scale in (0, 1e4] N, noise
//     in [0, 1];
//   - written back as CSV (shortest round-trip numbers) it reads again as the same sensors.
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "loader.hpp"
#include "skin_fuzz_links.hpp"
#include "tbt/core/text.hpp"

namespace tbt::robot::detail {

// urdf_scan.cpp's two helpers, which skin.cpp uses and which come with tinyxml2 there: the same
// prefix, and no file reading (parse_skin is given the text).
std::string where(const std::filesystem::path& file, int line) {
  std::string text = file.string();
  if (line > 0) text += ":" + std::to_string(line);
  return text + ": ";
}

Result<std::string> read_text(const std::filesystem::path& file) {
  return make_error(where(file) + "not read by the fuzzer");
}

}  // namespace tbt::robot::detail

namespace {

using namespace tbt::robot;

constexpr std::string_view kFile = "fuzz/skin.csv";

void check(bool ok, const char* what, std::string_view detail = {}) {
  if (!ok) {
    std::fprintf(stderr, "skin_fuzz: check failed: %s [%.*s]\n", what,
                 static_cast<int>(std::min<std::size_t>(detail.size(), 2000)), detail.data());
    std::abort();
  }
}

struct Robot {
  std::string name;
  std::vector<Link> links;
};

std::vector<Robot> make_robots() {
  std::vector<Robot> out;
  for (const FuzzRobot& r : fuzz_robots()) {
    Robot robot{r.name, {}};
    for (const FuzzLink& l : r.links) {
      Link link;
      link.name = l.name;
      for (const FuzzBox& b : l.boxes) {
        Box box;
        box.origin.translation() = Eigen::Vector3d(b.t[0], b.t[1], b.t[2]);
        for (int i = 0; i < 9; ++i) box.origin.linear()(i / 3, i % 3) = b.r[i];
        box.size = Eigen::Vector3d(b.size[0], b.size[1], b.size[2]);
        link.collision.push_back(box);
      }
      robot.links.push_back(std::move(link));
    }
    out.push_back(std::move(robot));
  }
  return out;
}

std::string shortest(double v) {
  char buffer[64];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, end);
}

bool finite(const Eigen::Vector3d& v) {
  return v.allFinite();
}

// The centre on a face of one of the link's boxes, within the format's 2 mm (plus rounding).
bool on_a_face(const Sensor& s, const Link& link) {
  constexpr double kTolerance = 0.002 + 1e-9;
  for (const Box& box : link.collision) {
    const Eigen::Vector3d p = box.origin.inverse() * s.centre;
    const Eigen::Vector3d half = box.size / 2.0;
    for (int axis = 0; axis < 3; ++axis) {
      const int a = (axis + 1) % 3, c = (axis + 2) % 3;
      if (std::abs(std::abs(p[axis]) - half[axis]) <= kTolerance &&
          std::abs(p[a]) <= half[a] + kTolerance && std::abs(p[c]) <= half[c] + kTolerance) {
        return true;
      }
    }
  }
  return false;
}

void check_sensors(const std::vector<Sensor>& sensors, const Robot& robot) {
  check(!sensors.empty(), "a skin has a sensor");
  std::set<std::string> names;
  for (std::size_t i = 0; i < sensors.size(); ++i) {
    const Sensor& s = sensors[i];
    check(s.id == static_cast<int>(i), "ids run 0, 1, 2, ... in order");
    check(names.insert(s.name).second, "names are unique", s.name);
    check(!s.name.empty() && tbt::is_valid_utf8(s.name), "a name is non-empty UTF-8", s.name);
    for (char c : s.name) {
      check(c != ' ' && c != '\t' && static_cast<unsigned char>(c) >= 0x20 && c != 0x7f,
            "a name has no blanks or control characters", s.name);
    }
    check(s.link >= 0 && s.link < static_cast<int>(robot.links.size()), "the link exists");
    const Link& link = robot.links[static_cast<std::size_t>(s.link)];
    check(!link.collision.empty(), "the link has a box to lie on", link.name);
    check(finite(s.centre) && finite(s.normal) && finite(s.u_axis) && s.size.allFinite(),
          "every number is finite");
    check(std::abs(s.normal.norm() - 1.0) < 1e-12, "the normal is a unit vector");
    check(std::abs(s.u_axis.norm() - 1.0) < 1e-12, "the u axis is a unit vector");
    check(std::abs(s.u_axis.dot(s.normal)) < 1e-12, "the u axis is in the patch plane");
    check(on_a_face(s, link), "the centre is on a face of the link", s.name);
    check(s.size.x() > 0.0 && s.size.y() > 0.0, "the patch has a size");
    check(s.full_scale > 0.0 && s.full_scale <= 1e4, "full scale in (0, 1e4] N");
    check(s.noise >= 0.0 && s.noise <= 1.0, "noise in [0, 1]");
  }
}

std::string write_csv(const std::vector<Sensor>& sensors, const Robot& robot) {
  std::string out = "format,tbt-skin,1\nid,name,link,cx,cy,cz,nx,ny,nz,ux,uy,uz,su,sv,full_scale,noise\n";
  for (const Sensor& s : sensors) {
    out += std::to_string(s.id) + "," + s.name + "," +
           robot.links[static_cast<std::size_t>(s.link)].name;
    for (const Eigen::Vector3d* v : {&s.centre, &s.normal, &s.u_axis}) {
      for (int i = 0; i < 3; ++i) out += "," + shortest((*v)[i]);
    }
    out += "," + shortest(s.size.x()) + "," + shortest(s.size.y()) + "," + shortest(s.full_scale) +
           "," + shortest(s.noise) + "\n";
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::vector<Robot> robots = make_robots();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (const Robot& robot : robots) {
    auto sensors = detail::parse_skin(text, std::string(kFile), robot.links, "robot.urdf");
    if (!sensors) {
      const std::string& why = sensors.error().message;
      check(why.starts_with(kFile) && why.size() > kFile.size() + 2, "a refusal says where", why);
      check(tbt::is_valid_utf8(why), "a refusal is valid UTF-8", why);
      check(why.size() <= 800, "a refusal is short", why);
      continue;
    }
    check_sensors(*sensors, robot);
    const std::string written = write_csv(*sensors, robot);
    auto again = detail::parse_skin(written, "written.csv", robot.links, "robot.urdf");
    check(again.has_value(), "what is written reads back", again ? "" : again.error().message);
    check(again->size() == sensors->size(), "the same number of sensors");
    for (std::size_t i = 0; i < sensors->size(); ++i) {
      const Sensor& a = (*sensors)[i];
      const Sensor& b = (*again)[i];
      check(a.id == b.id && a.name == b.name && a.link == b.link, "the same sensor");
      check(a.centre == b.centre && a.size == b.size && a.full_scale == b.full_scale &&
                a.noise == b.noise,
            "the same values");
      // The axes are normalized again: the same to rounding.
      check((a.normal - b.normal).norm() < 1e-12 && (a.u_axis - b.u_axis).norm() < 1e-12,
            "the same axes");
    }
  }
  return 0;
}
