// skin.csv: the tactile patches of a robot (format: common/robot/README.md).
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cmath>
#include <map>
#include <optional>
#include <sstream>

#include "loader.hpp"
#include "tbt/core/text.hpp"

namespace tbt::robot::detail {
namespace {

// clang-format off
constexpr const char* kColumns[] = {"id", "name", "link", "cx", "cy", "cz", "nx", "ny",
                                    "nz", "ux", "uy", "uz", "su", "sv", "full_scale", "noise"};
// clang-format on
constexpr std::size_t kColumnCount = std::size(kColumns);
constexpr double kSurfaceTolerance = 0.002;  // m: how far a patch centre may sit off its face
constexpr double kUnitTolerance = 1e-3;      // |n|, |u| may differ from 1 by this (rounding)
constexpr double kSizeTolerance = 1e-6;      // m: a patch exactly as large as its face fits

constexpr double kMaxFullScale = 1e4;  // N: a skin patch, not a load cell under a car
constexpr std::size_t kMaxQuoted = 64;  // bytes of a field quoted in a message

// A field as a message quotes it: at most kMaxQuoted bytes ("..." when cut).
std::string cut(std::string_view text) {
  if (text.size() <= kMaxQuoted) return std::string(text);
  std::size_t end = kMaxQuoted;
  while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80) --end;
  return std::string(text.substr(0, end)) + "...";
}

// A sensor name goes on the bus and the page: non-empty UTF-8, no blanks, no control characters.
bool plain_name(std::string_view name) {
  if (name.empty() || !is_valid_utf8(name)) return false;
  for (char c : name) {
    if (c == ' ' || c == '\t' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return false;
  }
  return true;
}

std::string trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t\r");
  return std::string(text.substr(first, last - first + 1));
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    fields.push_back(trim(std::string_view(line).substr(start, comma - start)));
    if (comma == std::string::npos) return fields;
    start = comma + 1;
  }
}

std::string mm(double metres) {
  std::ostringstream out;
  out.precision(3);
  out << metres * 1000.0 << " mm";
  return out.str();
}

std::string num(double value) {
  std::ostringstream out;
  out.precision(6);
  out << value;
  return out.str();
}

std::string vec(const Eigen::Vector3d& v) {
  return "(" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + ")";
}

// A decimal number as written in the file: -?(d+(.d*)?|.d+)([eE][+-]?d+)?, nothing else (no
// '+', no hex, no inf or nan, no blanks), finite. Checked by hand, then read by strtod (the "C"
// locale: no process sets another): one parser under libstdc++ and under libc++ (the fuzzer's),
// whose std::from_chars has no floating point.
std::optional<double> parse_double(const std::string& text) {
  std::size_t i = 0;
  const auto digits = [&] {
    const std::size_t from = i;
    while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) ++i;
    return i - from;
  };
  if (i < text.size() && text[i] == '-') ++i;
  std::size_t mantissa = digits();
  if (i < text.size() && text[i] == '.') {
    ++i;
    mantissa += digits();
  }
  if (mantissa == 0) return std::nullopt;
  if (i < text.size() && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < text.size() && (text[i] == '+' || text[i] == '-')) ++i;
    if (digits() == 0) return std::nullopt;
  }
  if (i != text.size()) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (errno == ERANGE || end != text.c_str() + text.size() || !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

std::optional<int> parse_int(const std::string& text) {
  int value = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end) return std::nullopt;
  return value;
}

const char* face_name(int axis, int sign) {
  static constexpr const char* kNames[3][2] = {{"-x", "+x"}, {"-y", "+y"}, {"-z", "+z"}};
  return kNames[axis][sign > 0 ? 1 : 0];
}

// Why a patch does not lie on `link` (empty when it does): its centre must be within
// kSurfaceTolerance of a face of one of the link's boxes, its normal that face's outward normal,
// and its rectangle must fit inside that face.
std::string patch_problem(const Sensor& s, const Link& link) {
  if (link.collision.empty()) return "link '" + link.name + "' has no collision box to lie on";
  double nearest = INFINITY;
  std::string normal_problem;
  for (std::size_t b = 0; b < link.collision.size(); ++b) {
    const Box& box = link.collision[b];
    const Eigen::Vector3d half = box.size / 2.0;
    const Eigen::Vector3d p = box.origin.inverse() * s.centre;  // box frame
    const Eigen::Matrix3d to_box = box.origin.linear().transpose();
    const Eigen::Vector3d n = to_box * s.normal;
    const Eigen::Vector3d u = to_box * s.u_axis;
    const Eigen::Vector3d v = n.cross(u);
    // Distance from the centre to the box surface, for the message when no face is close.
    const Eigen::Vector3d outside = (p.cwiseAbs() - half).cwiseMax(0.0);
    const double inside = (half - p.cwiseAbs()).minCoeff();
    nearest = std::min(nearest, outside.norm() > 0.0 ? outside.norm() : inside);
    for (int axis = 0; axis < 3; ++axis) {
      for (int sign : {-1, 1}) {
        if (std::abs(p[axis] - sign * half[axis]) > kSurfaceTolerance) continue;
        const int a = (axis + 1) % 3;
        const int c = (axis + 2) % 3;
        if (std::abs(p[a]) > half[a] + kSurfaceTolerance ||
            std::abs(p[c]) > half[c] + kSurfaceTolerance) {
          continue;
        }
        const std::string face = std::string("face ") + face_name(axis, sign) + " of box " +
                                 std::to_string(b) + " of link '" + link.name + "'";
        if (sign * n[axis] < 1.0 - kUnitTolerance) {
          Eigen::Vector3d expected = Eigen::Vector3d::Zero();
          expected[axis] = sign;
          normal_problem = "normal " + vec(s.normal) + " is not the outward normal " +
                           vec(box.origin.linear() * expected) + " of " + face +
                           ", on which the centre lies";
          continue;  // an edge: the centre may also be on a neighbouring face
        }
        // The patch rectangle's extent along the face's two in-plane axes.
        const double extent_a = std::abs(u[a]) * s.size.x() / 2 + std::abs(v[a]) * s.size.y() / 2;
        const double extent_c = std::abs(u[c]) * s.size.x() / 2 + std::abs(v[c]) * s.size.y() / 2;
        if (extent_a > half[a] + kSizeTolerance || extent_c > half[c] + kSizeTolerance) {
          return "patch " + num(s.size.x()) + " x " + num(s.size.y()) + " m is larger than " +
                 face + " (" + num(box.size[a]) + " x " + num(box.size[c]) + " m)";
        }
        const double over =
            std::max(std::abs(p[a]) + extent_a - half[a], std::abs(p[c]) + extent_c - half[c]);
        if (over > kSurfaceTolerance) {
          return "patch reaches " + mm(over) + " past the edge of " + face;
        }
        return {};
      }
    }
  }
  if (!normal_problem.empty()) return normal_problem;
  return "centre " + vec(s.centre) + " is not on a face of link '" + link.name + "' (" +
         mm(nearest) + " from its nearest box surface; at most " + mm(kSurfaceTolerance) + ")";
}

}  // namespace

Result<std::vector<Sensor>> read_skin(const std::filesystem::path& file,
                                      const std::vector<Link>& links,
                                      const std::string& urdf_name) {
  auto text = read_text(file);
  if (!text) return std::unexpected(text.error());
  return parse_skin(*text, file, links, urdf_name);
}

Result<std::vector<Sensor>> parse_skin(std::string_view text, const std::filesystem::path& file,
                                       const std::vector<Link>& links,
                                       const std::string& urdf_name) {
  // Every message is valid UTF-8 (the file may hold any bytes; the message reaches logs, the
  // diagnostics topic and the page), and what it quotes of the file is cut to kMaxQuoted bytes.
  const auto make_error = [](const std::string& message) {
    return tbt::make_error(to_valid_utf8(message));
  };
  std::map<std::string, int> link_index;
  for (std::size_t i = 0; i < links.size(); ++i) link_index.emplace(links[i].name, int(i));

  std::istringstream in{std::string(text)};
  std::string raw;
  int line_no = 0;
  bool have_format = false;
  bool have_header = false;
  std::vector<Sensor> sensors;
  std::map<int, int> id_line;
  std::map<std::string, int> name_line;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string line = trim(raw);
    if (line.empty() || line.front() == '#') continue;
    const std::string at = where(file, line_no);
    const std::vector<std::string> fields = split(line);
    if (!have_format) {
      if (fields.size() != 3 || fields[0] != "format" || fields[1] != "tbt-skin") {
        return make_error(at + "expected the format line 'format,tbt-skin," +
                          std::to_string(Description::kSkinFormatVersion) + "' first, got '" +
                          cut(line) + "'");
      }
      const auto version = parse_int(fields[2]);
      if (!version) {
        return make_error(at + "field 'version': '" + cut(fields[2]) + "' is not a whole number");
      }
      if (*version != Description::kSkinFormatVersion) {
        return make_error(at + "field 'version': skin format version " + cut(fields[2]) +
                          " is not supported (this build reads version " +
                          std::to_string(Description::kSkinFormatVersion) + ")");
      }
      have_format = true;
      continue;
    }
    if (!have_header) {
      for (std::size_t i = 0; i < std::max(fields.size(), kColumnCount); ++i) {
        const std::string got = i < fields.size() ? fields[i] : "(nothing)";
        const std::string want = i < kColumnCount ? kColumns[i] : "(nothing)";
        if (got != want) {
          return make_error(at + "header column " + std::to_string(i + 1) + " is '" + cut(got) +
                            "', expected '" + want + "'");
        }
      }
      have_header = true;
      continue;
    }
    if (fields.size() != kColumnCount) {
      return make_error(at + "expected " + std::to_string(kColumnCount) + " fields, got " +
                        std::to_string(fields.size()));
    }
    double number[kColumnCount] = {};
    for (std::size_t i = 3; i < kColumnCount; ++i) {
      const auto value = parse_double(fields[i]);
      if (!value) {
        return make_error(at + "field '" + kColumns[i] + "': '" + cut(fields[i]) + "' is not a number");
      }
      number[i] = *value;
    }
    const auto id = parse_int(fields[0]);
    if (!id) {
      return make_error(at + "field 'id': '" + cut(fields[0]) + "' is not a whole number");
    }
    Sensor s;
    s.id = *id;
    s.name = fields[1];
    if (auto [it, added] = id_line.emplace(s.id, line_no); !added) {
      return make_error(at + "field 'id': duplicate sensor id " + cut(fields[0]) + " (also on line " +
                        std::to_string(it->second) + ")");
    }
    if (s.id != int(sensors.size())) {
      return make_error(at + "field 'id': id " + cut(fields[0]) + " is not its row's index " +
                        std::to_string(sensors.size()) + " (ids run 0, 1, 2, ... in file order)");
    }
    if (!plain_name(s.name)) {
      return make_error(at + "field 'name': '" + cut(s.name) +
                        "' is empty, has blanks or control characters, or is not UTF-8");
    }
    if (auto [it, added] = name_line.emplace(s.name, line_no); !added) {
      return make_error(at + "field 'name': duplicate sensor name '" + cut(s.name) + "' (also on line " +
                        std::to_string(it->second) + ")");
    }
    const auto link = link_index.find(fields[2]);
    if (link == link_index.end()) {
      return make_error(at + "field 'link': link '" + cut(fields[2]) + "' is not in " + urdf_name);
    }
    s.link = link->second;
    const std::string what = at + "sensor '" + cut(s.name) + "': ";
    s.centre = {number[3], number[4], number[5]};
    const Eigen::Vector3d normal(number[6], number[7], number[8]);
    const Eigen::Vector3d u(number[9], number[10], number[11]);
    if (std::abs(normal.norm() - 1.0) > kUnitTolerance) {
      return make_error(what + "fields 'nx,ny,nz': normal " + vec(normal) +
                        " is not a unit vector");
    }
    if (std::abs(u.norm() - 1.0) > kUnitTolerance) {
      return make_error(what + "fields 'ux,uy,uz': u axis " + vec(u) + " is not a unit vector");
    }
    if (std::abs(u.dot(normal)) > kUnitTolerance) {
      return make_error(what + "fields 'ux,uy,uz': u axis " + vec(u) +
                        " is not in the patch plane (perpendicular to the normal)");
    }
    s.normal = normal.normalized();
    s.u_axis = (u - u.dot(s.normal) * s.normal).normalized();
    s.size = {number[12], number[13]};
    if (!(s.size.x() > 0.0) || !(s.size.y() > 0.0)) {
      return make_error(what + "fields 'su,sv': patch size must be > 0, got " + num(s.size.x()) +
                        " x " + num(s.size.y()));
    }
    s.full_scale = number[14];
    if (!(s.full_scale > 0.0 && s.full_scale <= kMaxFullScale)) {
      return make_error(what + "field 'full_scale': must be in (0, " + num(kMaxFullScale) +
                        "] N, got " + cut(fields[14]));
    }
    s.noise = number[15];
    if (!(s.noise >= 0.0 && s.noise <= 1.0)) {
      return make_error(what + "field 'noise': must be in [0, 1] (of full scale), got " +
                        cut(fields[15]));
    }
    if (const std::string problem = patch_problem(s, links[s.link]); !problem.empty()) {
      return make_error(what + "patch off its link: " + problem);
    }
    sensors.push_back(std::move(s));
  }
  if (!have_format) {
    return make_error(where(file) + "no format line 'format,tbt-skin," +
                      std::to_string(Description::kSkinFormatVersion) + "' (empty file?)");
  }
  if (!have_header) return make_error(where(file) + "no header line after the format line");
  if (sensors.empty()) return make_error(where(file) + "no sensors (a robot needs at least one)");
  return sensors;
}

}  // namespace tbt::robot::detail
