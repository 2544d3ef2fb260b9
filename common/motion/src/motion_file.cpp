// The motion file (JSON, see README.md), atomic save, load with precise errors, CSV export.
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <system_error>
#include <unordered_set>

#include <nlohmann/json.hpp>

#include "tbt/core/files.hpp"
#include "tbt/motion/motion.hpp"

namespace tbt::motion {

namespace {

constexpr std::string_view kFormat = "tbt-motion";
constexpr int kVersion = 1;

using nlohmann::json;

// Shortest text that reads back to the same double.
std::string format_double(double value) {
  char buffer[64];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, end);
}

Result<double> read_number(const json& value, const std::string& where) {
  if (!value.is_number()) return make_error(where + ": expected a number");
  const double number = value.get<double>();
  if (!std::isfinite(number)) return make_error(where + ": not a finite number");
  return number;
}

}  // namespace

std::string Motion::to_json_text() const {
  json keyframes = json::array();
  for (const auto& keyframe : state_.keyframes) {
    json k = {{"time", keyframe.time}, {"position", keyframe.position}};
    if (!keyframe.mask.empty()) k["mask"] = keyframe.mask;
    keyframes.push_back(std::move(k));
  }
  json doc = {{"format", kFormat},
              {"version", kVersion},
              {"name", state_.name},
              {"joints", joint_names_},
              {"interpolation", to_string(state_.interpolation)},
              {"keyframes", std::move(keyframes)}};
  return doc.dump(2) + "\n";
}

Result<Motion> Motion::from_json_text(std::string_view text, std::string_view source_view) {
  const std::string source(source_view);
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {
    // A parse_error's message carries "at line L, column C"; out_of_range is a number overflow.
    return make_error(source + ": malformed JSON: " + e.what());
  }
  if (!doc.is_object()) return make_error(source + ": top level: expected a JSON object");
  auto field = [&](const char* key) -> const json* {
    auto it = doc.find(key);
    return it == doc.end() ? nullptr : &*it;
  };

  const json* format = field("format");
  if (!format || !format->is_string()) {
    return make_error(source + ": format: missing or not a string");
  }
  if (format->get<std::string>() != kFormat) {
    return make_error(source + ": format: unknown format \"" + format->get<std::string>() +
                      "\" (expected \"" + std::string(kFormat) + "\")");
  }
  const json* version = field("version");
  if (!version || !version->is_number_integer()) {
    return make_error(source + ": version: missing or not an integer");
  }
  const auto version_number = version->get<long long>();
  if (version_number > kVersion) {
    return make_error(source + ": version: file is version " + std::to_string(version_number) +
                      ", this build reads up to version " + std::to_string(kVersion));
  }
  if (version_number < 1) {
    return make_error(source + ": version: invalid version " + std::to_string(version_number));
  }
  const json* name = field("name");
  if (!name || !name->is_string()) return make_error(source + ": name: missing or not a string");

  const json* joints = field("joints");
  if (!joints || !joints->is_array()) {
    return make_error(source + ": joints: missing or not an array");
  }
  std::vector<std::string> joint_names;
  std::unordered_set<std::string> seen;
  for (std::size_t j = 0; j < joints->size(); ++j) {
    const std::string where = source + ": joints[" + std::to_string(j) + "]";
    const json& joint = (*joints)[j];
    if (!joint.is_string() || joint.get<std::string>().empty()) {
      return make_error(where + ": expected a non-empty string");
    }
    if (!seen.insert(joint.get<std::string>()).second) {
      return make_error(where + ": duplicate joint name \"" + joint.get<std::string>() + "\"");
    }
    joint_names.push_back(joint.get<std::string>());
  }
  const std::size_t n = joint_names.size();

  Interpolation interpolation = Interpolation::kLinear;
  if (const json* interp = field("interpolation")) {
    if (!interp->is_string()) return make_error(source + ": interpolation: not a string");
    auto parsed = interpolation_from_string(interp->get<std::string>());
    if (!parsed) return make_error(source + ": interpolation: " + parsed.error().message);
    interpolation = *parsed;
  }

  const json* keyframes = field("keyframes");
  if (!keyframes || !keyframes->is_array()) {
    return make_error(source + ": keyframes: missing or not an array");
  }
  Motion motion(name->get<std::string>(), std::move(joint_names));
  motion.state_.interpolation = interpolation;
  for (std::size_t i = 0; i < keyframes->size(); ++i) {
    const std::string where = source + ": keyframes[" + std::to_string(i) + "]";
    const json& k = (*keyframes)[i];
    if (!k.is_object()) return make_error(where + ": expected an object");
    Keyframe keyframe;
    if (!k.contains("time")) return make_error(where + ".time: missing");
    auto time = read_number(k["time"], where + ".time");
    if (!time) return std::unexpected(time.error());
    if (*time < 0.0) return make_error(where + ".time: negative time");
    if (!motion.state_.keyframes.empty() &&
        *time < motion.state_.keyframes.back().time + kMinKeyframeSpacing) {
      return make_error(where + ".time: not after the previous keyframe's time " +
                        "(keyframes must be sorted, with unique times)");
    }
    keyframe.time = *time;
    if (!k.contains("position") || !k["position"].is_array()) {
      return make_error(where + ".position: missing or not an array");
    }
    const json& position = k["position"];
    if (position.size() != n) {
      return make_error(where + ".position: has " + std::to_string(position.size()) +
                        " values, expected " + std::to_string(n));
    }
    for (std::size_t j = 0; j < n; ++j) {
      auto value = read_number(position[j], where + ".position[" + std::to_string(j) + "]");
      if (!value) return std::unexpected(value.error());
      keyframe.position.push_back(*value);
    }
    if (k.contains("mask")) {
      const json& mask = k["mask"];
      if (!mask.is_array() || mask.size() != n) {
        return make_error(where + ".mask: expected an array of " + std::to_string(n) + " booleans");
      }
      for (std::size_t j = 0; j < n; ++j) {
        if (!mask[j].is_boolean()) {
          return make_error(where + ".mask[" + std::to_string(j) + "]: expected a boolean");
        }
        keyframe.mask.push_back(mask[j].get<bool>());
      }
    }
    if (auto ok = motion.validate(keyframe); !ok) {
      return make_error(where + ": " + ok.error().message);
    }
    motion.state_.keyframes.push_back(std::move(keyframe));
  }
  return motion;  // fresh history: loading is not an edit
}

Result<void> Motion::save(const std::filesystem::path& path) const {
  return write_file_atomically(path, to_json_text());
}

Result<Motion> Motion::load(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(path.string() + ": cannot open for reading");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return make_error(path.string() + ": read failed");
  return from_json_text(text.str(), path.string());
}

Result<void> Motion::export_csv(const std::filesystem::path& path, double rate_hz,
                                Interpolation interpolation) const {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    return make_error("export_csv: rate must be a positive finite number");
  }
  if (state_.keyframes.empty()) return make_error("export_csv: the motion has no keyframe");
  const double end = duration();
  // The tiny slack keeps a duration that is a whole number of periods from getting an extra row.
  const auto last = static_cast<std::size_t>(std::ceil(end * rate_hz - 1e-9));
  std::string text = "time";
  for (const auto& joint : joint_names_) {
    text += ',';
    text += joint;
  }
  text += "\n";
  for (std::size_t i = 0; i <= last; ++i) {
    const double t = i == last ? end : static_cast<double>(i) / rate_hz;
    auto posture = posture_at(t, interpolation);
    if (!posture) return std::unexpected(posture.error());
    text += format_double(t);
    for (double value : *posture) {
      // Appended piecewise: `"," + string` trips GCC 12's false -Wrestrict (PR 105329) at -O3.
      text += ',';
      text += format_double(value);
    }
    text += "\n";
  }
  return write_file_atomically(path, text);
}

}  // namespace tbt::motion
