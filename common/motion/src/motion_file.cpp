// The motion file (JSON, see README.md), atomic save, load with precise errors, CSV export.
#include <charconv>
#include <cmath>
#include <fstream>
#include <string>
#include <system_error>
#include <unordered_set>

#include <nlohmann/json.hpp>

#include "tbt/core/files.hpp"
#include "tbt/json/fields.hpp"
#include "tbt/motion/motion.hpp"

namespace tbt::motion {

namespace {

constexpr std::string_view kFormat = "tbt-motion";
constexpr int kVersion = 1;

using Json = nlohmann::json;

// Shortest text that reads back to the same double.
std::string format_double(double value) {
  char buffer[64];
  auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, end);
}

}  // namespace

std::string Motion::to_json_text() const {
  Json keyframes = Json::array();
  for (const auto& keyframe : state_.keyframes) {
    Json k = {{"time", keyframe.time}, {"position", keyframe.position}};
    if (!keyframe.mask.empty()) k["mask"] = keyframe.mask;
    keyframes.push_back(std::move(k));
  }
  Json doc = {{"format", kFormat},
              {"version", kVersion},
              {"name", state_.name},
              {"joints", joint_names_},
              {"interpolation", to_string(state_.interpolation)},
              {"keyframes", std::move(keyframes)}};
  return doc.dump(2) + "\n";
}

Result<Motion> Motion::from_json_text(std::string_view text, std::string_view source) {
  const json::Document doc{std::string(source), text};
  TBT_TRY(parsed, doc.parse(text));
  TBT_TRY(root, json::Node(doc, parsed).object());

  TBT_TRY(format, root.string("format"));
  if (format != kFormat) {
    return root.fail_at("format", "unknown format " + json::quoted(format) + " (expected \"" +
                                      std::string(kFormat) + "\")");
  }
  TBT_TRY(version, root.integer<std::int64_t>("version", 1));
  if (version > kVersion) {
    return root.fail_at("version", "file is version " + std::to_string(version) +
                                       ", this build reads up to version " +
                                       std::to_string(kVersion));
  }
  TBT_TRY(name, root.string("name"));

  TBT_TRY(joints, root.array("joints"));
  std::vector<std::string> joint_names;
  std::unordered_set<std::string> seen;
  for (std::size_t j = 0; j < joints.size(); ++j) {
    const json::Node joint = joints.element(j);
    TBT_TRY(joint_name, joint.string());
    if (joint_name.empty()) return joint.fail("must be a non-empty string");
    if (!seen.insert(joint_name).second) {
      return joint.fail("duplicate joint name " + json::quoted(joint_name));
    }
    joint_names.push_back(std::move(joint_name));
  }
  const std::size_t n = joint_names.size();

  TBT_TRY(interpolation_name,
          root.string_or("interpolation", std::string(to_string(Interpolation::kLinear))));
  auto interpolation = interpolation_from_string(interpolation_name);
  if (!interpolation) return root.fail_at("interpolation", interpolation.error().message);

  TBT_TRY(keyframes, root.array("keyframes"));
  Motion motion(std::move(name), std::move(joint_names));
  motion.state_.interpolation = *interpolation;
  for (std::size_t i = 0; i < keyframes.size(); ++i) {
    TBT_TRY(k, keyframes.element(i).object());
    Keyframe keyframe;
    TBT_TRY(time, k.number("time", json::Bounds::at_least(0.0)));
    // The same test as the edits' (time_taken): 1 and 1.000001 are one instant to the editor,
    // though 1.000001 >= 1 + 1e-6 in doubles.
    if (!motion.state_.keyframes.empty() &&
        time - motion.state_.keyframes.back().time < kMinKeyframeSpacing) {
      return k.fail_at("time",
                       "not after the previous keyframe's time (keyframes must be sorted, with "
                       "unique times)");
    }
    keyframe.time = time;
    TBT_TRY(position, k.required("position"));
    TBT_TRY(values, position.numbers<double>(n, "joint"));
    keyframe.position = std::move(values);
    if (auto mask = k.optional("mask")) {
      TBT_TRY(flags, mask->array(n, "joint"));
      for (std::size_t j = 0; j < n; ++j) {
        TBT_TRY(flag, flags.element(j).boolean());
        keyframe.mask.push_back(flag);
      }
    }
    if (auto ok = motion.validate(keyframe); !ok) return k.fail(ok.error().message);
    motion.state_.keyframes.push_back(std::move(keyframe));
  }
  return motion;  // fresh history: loading is not an edit
}

Result<void> Motion::save(const std::filesystem::path& path) const {
  return write_file_atomically(path, to_json_text());
}

Result<Motion> Motion::load(const std::filesystem::path& path) {
  // A path from a profile or a command line may name a device or a FIFO (/dev/zero would be read
  // until memory ran out, a FIFO would block): only a regular file, and at most kMaxFileBytes of it
  // (a /proc file says it is empty whatever it holds, so the read itself is bounded).
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec)) {
    return make_error(path.string() + ": not a regular file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(path.string() + ": cannot open for reading");
  std::string text;
  char chunk[1 << 16];
  while (text.size() <= kMaxFileBytes && in.read(chunk, sizeof chunk).gcount() > 0) {
    text.append(chunk, static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) return make_error(path.string() + ": read failed");
  if (text.size() > kMaxFileBytes) {
    return make_error(ErrorCode::kOutOfRange, path.string() + ": larger than " +
                                                  std::to_string(kMaxFileBytes >> 20) +
                                                  " MiB, the most a motion file may be");
  }
  return from_json_text(text, path.string());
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
