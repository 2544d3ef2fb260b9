// libFuzzer target: any byte string as a motion file (Motion::from_json_text). Beyond "no crash,
// no sanitizer report" it checks, for every input:
//   - a refusal is a message that starts with the source, is valid UTF-8 and short;
//   - an accepted motion keeps every promise of the format (README.md here): joint names
//     non-empty and unique, every keyframe time finite, in [0, kMaxKeyframeTime] and at least
//     kMinKeyframeSpacing after the one before, one finite position per joint, a mask empty or
//     one flag per joint and not all false; posture_at is finite everywhere on it;
//   - written (to_json_text) and read again, it is the same motion, and writing that gives the
//     same text;
//   - the reader agrees with the editor's own checks: each keyframe inserted into an empty motion
//     with the same joints is accepted.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <unordered_set>

#include "tbt/core/text.hpp"
#include "tbt/motion/motion.hpp"

namespace {

using namespace tbt::motion;

constexpr std::string_view kSource = "fuzz.motion.json";

void check(bool ok, const char* what, std::string_view detail = {}) {
  if (!ok) {
    std::fprintf(stderr, "motion_file_fuzz: check failed: %s [%.*s]\n", what,
                 static_cast<int>(std::min<std::size_t>(detail.size(), 2000)), detail.data());
    std::abort();
  }
}

bool same(const Motion& a, const Motion& b) {
  return a.name() == b.name() && a.joint_names() == b.joint_names() &&
         a.interpolation() == b.interpolation() && a.keyframes() == b.keyframes();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto m = Motion::from_json_text(text, kSource);
  if (!m) {
    const std::string& why = m.error().message;
    check(why.starts_with(kSource) && why.size() > kSource.size() + 2, "a refusal says where", why);
    check(tbt::is_valid_utf8(why), "a refusal is valid UTF-8", why);
    // Long names may be quoted in the path; nothing else is long.
    check(why.size() <= 1000 + size / 2, "a refusal is short", why);
    return 0;
  }

  const std::size_t n = m->joint_count();
  std::unordered_set<std::string> names;
  for (const std::string& j : m->joint_names()) {
    check(!j.empty(), "joint names are non-empty");
    check(names.insert(j).second, "joint names are unique", j);
    check(tbt::is_valid_utf8(j), "joint names are valid UTF-8");
  }
  check(tbt::is_valid_utf8(m->name()), "the name is valid UTF-8");
  check(!m->can_undo() && !m->can_redo(), "a loaded motion has no history");

  Motion editor(m->name(), m->joint_names());
  double previous = -1.0;
  for (const Keyframe& k : m->keyframes()) {
    check(std::isfinite(k.time) && k.time >= 0.0 && k.time <= kMaxKeyframeTime,
          "a keyframe time is finite and within [0, a day]");
    check(previous < 0.0 || k.time - previous >= kMinKeyframeSpacing,
          "keyframes are sorted and at least kMinKeyframeSpacing apart");
    previous = k.time;
    check(k.position.size() == n, "one position per joint");
    for (double p : k.position) check(std::isfinite(p), "positions are finite");
    check(k.mask.empty() || k.mask.size() == n, "a mask has one flag per joint");
    bool sets_one = k.mask.empty();
    for (bool b : k.mask) sets_one = sets_one || b;
    check(sets_one, "a keyframe sets a joint");
    auto inserted = editor.insert_keyframe(k);
    check(inserted.has_value(), "the editor's own checks accept the keyframe",
          inserted ? "" : inserted.error().message);
  }
  check(m->duration() == (m->keyframes().empty() ? 0.0 : m->keyframes().back().time),
        "duration is the last keyframe's time");

  // Interpolation is finite wherever it is asked (a few instants, both kinds).
  if (!m->keyframes().empty() && n > 0) {
    const double end = m->duration();
    for (double t : {-1.0, 0.0, end * 0.37, end * 0.5, end, end + 1.0}) {
      for (Interpolation kind : {Interpolation::kLinear, Interpolation::kSmooth}) {
        auto q = m->posture_at(t, kind);
        check(q.has_value() && q->size() == n, "posture_at answers on a loaded motion");
        for (double v : *q) check(std::isfinite(v), "posture_at is finite");
      }
    }
  }

  // Round trip.
  const std::string written = m->to_json_text();
  check(tbt::is_valid_utf8(written), "the file written is valid UTF-8");
  auto again = Motion::from_json_text(written, "written");
  check(again.has_value(), "what is written reads back", again ? "" : again.error().message);
  check(same(*m, *again), "written and read again, it is the same motion", written);
  check(again->to_json_text() == written, "writing it again gives the same text");
  return 0;
}
