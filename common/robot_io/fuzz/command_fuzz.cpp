// libFuzzer target: any byte string becomes a joint table and a JointCommand_'s arrays. Beyond
// "no crash, no sanitizer report" it checks, for every input, check_command against a plain
// reference written from the rules in command.hpp:
//   - the verdict (accepted, or the first refused entry and why) is the reference's;
//   - an accepted command names each of its joints once, with finite positions, finite speeds
//     >= 0 and known modes, and `slot` indexes it exactly; a refused one leaves `out` empty;
//   - motion_time finite; playback_rate 0, or in (0, kMaxPlaybackRate] with a time >= 0;
//   - describe() names the refusal.
//
// Input: byte 0 table size - 1 (mod 8); byte 1 flags (bit 0 max_velocity, bit 1 modes, bits 2-4:
// position / max_velocity / mode one entry short); then entries of 18 bytes: name selector (< 0xf0:
// table name selector % size; else an unknown name), position (8 bytes), max_velocity (8), mode.
// Bit 5 of the flags: the last 16 bytes are also motion_time and playback_rate (else both 0).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "tbt/robot_io/command.hpp"

namespace {

using namespace tbt::robot_io;

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "command_fuzz: check failed: %s\n", what);
    std::abort();
  }
}

// The rules, written plainly (quadratic, no table): the oracle.
Verdict reference(const CommandView& c, const std::vector<std::string>& table) {
  const std::size_t n = c.names.size();
  if (c.positions.size() != n || (!c.max_velocities.empty() && c.max_velocities.size() != n) ||
      (!c.modes.empty() && c.modes.size() != n)) {
    return {Refusal::kLengthMismatch, 0, 0};
  }
  const double rate = c.playback_rate;
  const double max = std::numeric_limits<double>::max();  // NaN fails every comparison
  const bool time_finite = c.motion_time >= -max && c.motion_time <= max;
  const bool immediate = rate == 0.0 && time_finite;
  const bool timeline =
      rate > 0.0 && rate <= kMaxPlaybackRate && c.motion_time >= 0.0 && time_finite;
  if (!immediate && !timeline) return {Refusal::kTimelineInvalid, n, 0};
  for (std::size_t i = 0; i < n; ++i) {
    bool known = false;
    for (const auto& t : table) known = known || t == c.names[i];
    if (!known) return {Refusal::kUnknownJoint, i, 0};
    for (std::size_t j = 0; j < i; ++j) {
      if (c.names[j] == c.names[i]) return {Refusal::kNamedTwice, i, j};
    }
    if (!std::isfinite(c.positions[i])) return {Refusal::kPositionNotFinite, i, 0};
    const double s = c.max_velocities.empty() ? 0.0 : c.max_velocities[i];
    if (!(s >= 0.0) || !std::isfinite(s)) return {Refusal::kMaxVelocityInvalid, i, 0};
    if (!c.modes.empty() && c.modes[i] > 2) return {Refusal::kUnknownMode, i, 0};
  }
  return {};
}

double take_double(const std::uint8_t* p) {
  double d;
  std::memcpy(&d, p, sizeof d);
  return d;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  std::vector<std::string> table;
  const std::size_t motors = 1 + data[0] % 8;
  for (std::size_t m = 0; m < motors; ++m) table.push_back("m" + std::to_string(m) + ".joint");
  const JointTable joints(table);
  const std::uint8_t flags = data[1];

  std::vector<std::string> names;
  std::vector<double> positions, speeds;
  std::vector<std::uint8_t> modes;
  constexpr std::size_t kEntry = 18;
  for (std::size_t at = 2; at + kEntry <= size && names.size() < 64; at += kEntry) {
    const std::uint8_t sel = data[at];
    names.push_back(sel < 0xf0 ? table[sel % motors] : "x" + std::to_string(sel));
    positions.push_back(take_double(data + at + 1));
    speeds.push_back(take_double(data + at + 9));
    modes.push_back(data[at + 17]);
  }
  if (!(flags & 1)) speeds.clear();
  if (!(flags & 2)) modes.clear();
  if ((flags & 4) && !positions.empty()) positions.pop_back();
  if ((flags & 8) && !speeds.empty()) speeds.pop_back();
  if ((flags & 16) && !modes.empty()) modes.pop_back();

  double motion_time = 0.0, rate = 0.0;
  if ((flags & 32) && size >= 18) {
    motion_time = take_double(data + size - 16);
    rate = take_double(data + size - 8);
  }
  const CommandView view{names, positions, speeds, modes, motion_time, rate};
  ParsedCommand out;
  out.joints.push_back({});  // stale content must go
  const Verdict got = check_command(view, joints, out);
  const Verdict want = reference(view, table);
  check(got.refusal == want.refusal, "refusal differs from the reference");
  check(got.ok() || got.entry == want.entry, "refused entry differs from the reference");
  check(got.refusal != Refusal::kNamedTwice || got.first == want.first, "first naming differs");
  check(out.slot.size() == motors, "slot has one entry per motor");
  if (!got.ok()) {
    check(out.joints.empty(), "a refused command leaves nothing");
    for (int s : out.slot) check(s == -1, "a refused command leaves no slot");
    const std::string text = describe(got, view);
    check(text.rfind("joint_command: ", 0) == 0 && text.size() > 15, "describe names it");
    return 0;
  }
  check(out.joints.size() == names.size(), "every entry accepted");
  std::size_t named = 0;
  for (std::size_t m = 0; m < motors; ++m) {
    if (out.slot[m] < 0) continue;
    ++named;
    const JointTarget& t = out.joints[static_cast<std::size_t>(out.slot[m])];
    check(t.motor == m, "slot points at its motor");
    check(out.find(m) == &t, "find agrees with slot");
    check(table[m] == names[static_cast<std::size_t>(out.slot[m])], "the name is the motor's");
    check(std::isfinite(t.position), "finite position");
    check(std::isfinite(t.max_velocity) && t.max_velocity >= 0.0, "valid speed");
    check(static_cast<std::uint8_t>(t.mode) <= 2, "known mode");
  }
  check(named == names.size(), "each joint named once");
  check(out.playback_rate == rate, "the rate is the command's");
  check(out.on_timeline() ? out.motion_time == motion_time : out.motion_time == 0.0,
        "the motion time is the command's on a timeline, else 0");
  return 0;
}
