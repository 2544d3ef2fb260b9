// libFuzzer target: any byte string as an examples export (JSON lines) for a small robot with
// joint limits (one continuous joint) and sensor ranges. Beyond "no crash, no sanitizer report"
// it checks, for every input:
//   - a refusal has a message that is valid UTF-8, names the file and a line ("x.jsonl:N: ...");
//   - an accepted file's every record passes check_record (lengths, finite, plausible for the
//     robot: touch in the sensor's range, posture within the limits, shown change within the
//     joint's span), with a line each, strictly increasing, and ids unique;
//   - its context has one of the two layouts (5 values: 3 joints and the tilt; 8: and the CoG
//     velocity, each at most kMaxCogSpeed), and fit_context makes it either layout, keeping the
//     joints and the tilt bit for bit (the CoG velocity too where it is kept, zeros where absent);
//   - writing the accepted records back (interchange::write) and parsing that gives the same
//     records, bit for bit.
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <set>
#include <string>
#include <string_view>

#include "../src/interchange.hpp"
#include "tbt/core/text.hpp"

namespace {

using namespace tbt::examples;

void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "import_fuzz: check failed: %s\n", what);
    std::abort();
  }
}

const RobotInfo& robot() {
  static const RobotInfo r = [] {
    RobotInfo info{"fuzzbot", 0x0123456789abcdefULL, 3, 4, 5, std::nullopt};
    const double inf = std::numeric_limits<double>::infinity();
    info.limits = Limits{
        {"j0", "j1", "j2"}, {-1.0, -0.5, -inf}, {1.0, 2.0, inf}, {"s0", "s1", "s2", "s3"}, 1.0};
    return info;
  }();
  return r;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::bit_cast<std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>(a[i]) !=
        std::bit_cast<std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>(b[i]))
      return false;
  }
  return true;
}

bool same(const Record& a, const Record& b) {
  return a.original_id == b.original_id && a.episode == b.episode && a.user == b.user &&
         std::bit_cast<std::uint64_t>(a.time) == std::bit_cast<std::uint64_t>(b.time) &&
         same_bits(a.touch, b.touch) && same_bits(a.context, b.context) &&
         same_bits(a.shown, b.shown) && same_bits(a.stored, b.stored) &&
         same_bits(a.prediction_before, b.prediction_before) && a.motion == b.motion &&
         a.keyframe == b.keyframe && a.config == b.config && a.state == b.state;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view content(reinterpret_cast<const char*>(data), size);
  auto parsed = interchange::parse("x.jsonl", content, robot());
  if (!parsed) {
    const std::string& m = parsed.error().message;
    check(!m.empty(), "a refusal has a message");
    check(tbt::is_valid_utf8(m), "a refusal's message is valid UTF-8");
    check(m.rfind("x.jsonl:", 0) == 0, "a refusal names the file and line");
    return 0;
  }
  check(parsed->records.size() == parsed->lines.size(), "one line per record");
  std::set<std::uint64_t> ids;
  for (std::size_t i = 0; i < parsed->records.size(); ++i) {
    const Record& r = parsed->records[i];
    check(!check_record(r, robot()), "an accepted record passes check_record");
    check(r.original_id >= 1 && ids.insert(r.original_id).second, "ids are >= 1 and unique");
    check(i == 0 || parsed->lines[i] > parsed->lines[i - 1], "lines increase");
    // Plausible, written out plainly (the oracle for check_record's bounds).
    for (float t : r.touch) check(t >= 0.0f && t <= 1.0f, "touch within the sensor's range");
    for (std::size_t m = 0; m < 3; ++m) {
      const double lo = robot().limits->lower[m], hi = robot().limits->upper[m];
      const double span = std::isfinite(hi - lo) ? hi - lo : kContinuousSpan;
      check(std::abs(r.shown[m]) <= span, "shown change within the joint's span");
      check(std::abs(r.stored[m]) <= kDerivedSpans * span, "stored change bounded");
      check(std::isfinite(r.context[m]) && r.context[m] >= lo - kJointSlack &&
                r.context[m] <= hi + kJointSlack,
            "posture within the joint's limits");
    }
    check(std::hypot(r.context[3], r.context[4]) <= kMaxTilt + 1e-9, "tilt at most pi");
    check(r.context.size() == 5 || r.context.size() == 8, "the context has one of the layouts");
    for (std::size_t c = 5; c < r.context.size(); ++c) {
      check(std::abs(r.context[c]) <= kMaxCogSpeed, "CoG velocity at most kMaxCogSpeed");
    }
    const std::vector<double> base(r.context.begin(), r.context.begin() + 5);
    const auto to_base = fit_context(r.context, 3, false);
    const auto to_cog = fit_context(r.context, 3, true);
    check(same_bits(to_base, base), "fit_context to the base layout keeps joints and tilt");
    check(to_cog.size() == 8 &&
              same_bits(std::vector<double>(to_cog.begin(), to_cog.begin() + 5), base),
          "fit_context to the CoG layout keeps joints and tilt");
    for (std::size_t c = 5; c < 8; ++c) {
      check(std::bit_cast<std::uint64_t>(to_cog[c]) ==
                std::bit_cast<std::uint64_t>(r.context.size() == 8 ? r.context[c] : 0.0),
            "fit_context keeps the CoG velocity, or puts the CoG at rest");
    }
  }
  // Export -> import round trip.
  std::vector<Record> out = parsed->records;
  for (Record& r : out) r.id = r.original_id;
  auto text = interchange::write(robot(), out, 0);
  check(text.has_value(), "accepted records can be written");
  auto again = interchange::parse("y.jsonl", *text, robot());
  if (!again) std::fprintf(stderr, "%s\n", again.error().message.c_str());
  check(again.has_value(), "what was written reads back");
  check(again->records.size() == parsed->records.size(), "the same number of records");
  for (std::size_t i = 0; i < out.size(); ++i) {
    check(same(again->records[i], parsed->records[i]), "the same records, bit for bit");
  }
  return 0;
}
