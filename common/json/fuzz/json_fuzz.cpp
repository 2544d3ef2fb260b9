// libFuzzer target: any byte string as a JSON document read with tbt::json. Beyond "no crash, no
// sanitizer report, no stack overflow" it checks, for every input:
//   - Document::parse accepts exactly what nlohmann's own (iterative, DOM-less) SAX parser accepts
//     with at most kMaxDepth levels of nesting; deeper text is refused as too deep, with its line;
//   - every refusal is a message that starts with the source, is valid UTF-8 and is short;
//   - an accepted document dumps and parses back to an equal value;
//   - the line scanner: in the document pretty-printed (one value per line, so the line of each
//     value is known from its place), value_lines, find_line and every error name the right line;
//   - the field readers on every value (up to a bound): each check succeeds exactly when the
//     value is of its kind and within its bounds (a reference written plainly from fields.hpp),
//     a number it returns is the value, finite and within bounds, an integer is in [min, max], a
//     float array holds only finite floats; each error reads "<source>:<line>: <path>: must be …";
//   - paths: parent_path undoes member_path and element_path.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "tbt/core/text.hpp"
#include "tbt/json/fields.hpp"
#include "tbt/json/lines.hpp"

namespace {

using namespace tbt::json;

constexpr std::string_view kSource = "fuzz.json";
constexpr std::size_t kMaxNodes = 2000;  // values whose readers are checked, per input
// Values whose errors are also checked for their line: each such error walks the text again.
constexpr std::size_t kMaxLinedNodes = 24;

void check(bool ok, const char* what, std::string_view detail = {}) {
  if (!ok) {
    std::fprintf(stderr, "json_fuzz: check failed: %s [%.*s]\n", what,
                 static_cast<int>(std::min<std::size_t>(detail.size(), 2000)), detail.data());
    std::abort();
  }
}

// A refusal: non-empty, from this source, valid UTF-8, short (a path may quote long names, so the
// bound is on what is not the path).
void check_refusal(const tbt::Error& e, std::size_t path_size = 0) {
  check(e.code == tbt::ErrorCode::kInvalidArgument, "a refusal is an invalid argument", e.message);
  check(e.message.starts_with(kSource), "a refusal starts with its source", e.message);
  check(e.message.size() > kSource.size() + 2, "a refusal says something", e.message);
  check(tbt::is_valid_utf8(e.message), "a refusal is valid UTF-8", e.message);
  check(e.message.size() <= 700 + 2 * path_size, "a refusal is short", e.message);
}

// nlohmann's SAX parser: no DOM, no recursion; records the deepest nesting.
struct DepthSax : nlohmann::json_sax<Json> {
  std::size_t depth = 0;
  std::size_t deepest = 0;
  bool open() {
    deepest = std::max(deepest, ++depth);
    return true;
  }
  bool close() {
    --depth;
    return true;
  }
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return open(); }
  bool key(string_t&) override { return true; }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    return false;
  }
};

// Whether a member name is written as itself by dump() and read so by the scanner.
bool plain_key(std::string_view key) {
  for (char c : key) {
    if (c == '"' || c == '\\' || static_cast<unsigned char>(c) < 0x20) return false;
  }
  return true;
}

// The line of every value in dump(1)'s layout: each value starts a line, a non-empty container
// closes on a line of its own. Only values reached through plain names are listed.
int layout(const Json& v, const std::string& path, int line, bool plain,
           std::map<std::string, int>& out) {
  if (plain) out.emplace(path, line);
  if (!(v.is_object() || v.is_array()) || v.empty()) return line;
  int at = line;
  if (v.is_object()) {
    for (auto it = v.begin(); it != v.end(); ++it) {
      at = layout(it.value(), member_path(path, it.key()), at + 1, plain && plain_key(it.key()),
                  out);
    }
  } else {
    for (std::size_t i = 0; i < v.size(); ++i) {
      at = layout(v[i], element_path(path, i), at + 1, plain, out);
    }
  }
  return at + 1;
}

// "<source>[:<line>]: <path>: " (Style::kPath), the start of every error at that value.
std::string place(int line, const std::string& path) {
  return std::string(kSource) + (line > 0 ? ":" + std::to_string(line) : std::string()) + ": " +
         (path.empty() ? std::string("top level") : path) + ": ";
}

// An error a check made at `node` (of a document without its text): its place.
void check_error_at(const tbt::Error& e, const Node& node, const char* what) {
  check_refusal(e, node.path().size());
  check(e.message.starts_with(place(0, node.path())), what, e.message);
}

const Bounds kBounds[] = {
    {},
    Bounds::at_least(0),
    Bounds::above(0),
    Bounds::within(0.01, 1),
    Bounds::above_up_to(0, 1),
    Bounds::within(-3, 3),
    {.min = -1, .max = 1, .min_open = true, .max_open = true},
    Bounds::within(-1e300, 1e300),
};

bool reference_within(double x, const Bounds& b) {
  if (!std::isfinite(x)) return false;
  const bool low = b.min_open ? x > b.min : x >= b.min;
  const bool high = b.max_open ? x < b.max : x <= b.max;
  return low && high;
}

template <class T>
void check_integer(const Node& n, T min, T max) {
  const Json& v = n.value();
  bool want = false;
  if (v.is_number_unsigned()) {
    const auto u = v.get<std::uint64_t>();
    want = !std::cmp_less(u, min) && !std::cmp_greater(u, max);
  } else if (v.is_number_integer()) {
    const auto s = v.get<std::int64_t>();
    want = !std::cmp_less(s, min) && !std::cmp_greater(s, max);
  }
  const auto got = n.integer<T>(min, max);
  check(got.has_value() == want, "integer() accepts exactly the integers in range", v.dump());
  if (got) {
    check(*got >= min && *got <= max, "an integer is within its range");
    if (v.is_number_unsigned()) {
      check(std::cmp_equal(*got, v.get<std::uint64_t>()), "an integer is the value");
    } else {
      check(std::cmp_equal(*got, v.get<std::int64_t>()), "an integer is the value");
    }
  } else {
    check_error_at(got.error(), n, "an integer's error names its place");
  }
}

// The same value read from the document with its text: errors carry the value's line.
void check_lines(const Node& n, int line) {
  const auto number = n.number(Bounds::within(2, 1));  // an empty range: always an error
  check(!number && number.error().message.starts_with(place(line, n.path())),
        "an error names the value's line", number ? "" : number.error().message);
  if (n.value().is_object()) {
    // A missing member is reported at the line of the object that lacks it.
    const auto missing = n.required("\x01missing");
    check(!missing && missing.error().message.starts_with(std::string(kSource) + ":" +
                                                          std::to_string(line) + ": "),
          "a missing member takes its object's line", missing ? "" : missing.error().message);
  }
}

void check_node(const Node& n, std::size_t salt) {
  const Json& v = n.value();
  check(describe_value(v).size() <= 300 && tbt::is_valid_utf8(describe_value(v)),
        "describe_value is short and valid UTF-8");

  const Bounds& b = kBounds[salt % std::size(kBounds)];
  const auto number = n.number(b);
  const bool want_number = v.is_number() && reference_within(v.get<double>(), b);
  check(number.has_value() == want_number, "number() accepts exactly finite numbers in bounds",
        v.dump() + " " + b.describe());
  if (number) {
    check(std::isfinite(*number) && b.contains(*number), "a number is finite, within bounds");
    check(*number == v.get<double>(), "a number is the value");
  } else {
    check_error_at(number.error(), n, "a number's error names its place");
    check(number.error().message.find("must be a number") != std::string::npos,
          "a number's error says what it must be", number.error().message);
  }

  switch (salt % 4) {
    case 0:
      check_integer<std::int8_t>(n, -100, 100);
      break;
    case 1:
      check_integer<std::uint64_t>(n, 1, std::numeric_limits<std::uint64_t>::max());
      break;
    case 2:
      check_integer<int>(n, std::numeric_limits<int>::lowest(), std::numeric_limits<int>::max());
      break;
    default:
      check_integer<std::size_t>(n, 0, 10);
      break;
  }

  const auto s = n.string();
  check(s.has_value() == v.is_string(), "string() accepts exactly strings");
  if (!s) check_error_at(s.error(), n, "a string's error names its place");
  const auto flag = n.boolean();
  check(flag.has_value() == v.is_boolean(), "boolean() accepts exactly booleans");
  if (!flag) check_error_at(flag.error(), n, "a boolean's error names its place");
  check(n.object().has_value() == v.is_object(), "object() accepts exactly objects");
  check(n.array().has_value() == v.is_array(), "array() accepts exactly arrays");

  if (v.is_array()) {
    const std::size_t want_size = salt % 3 == 0 ? v.size() : salt % 5;
    const auto sized = n.array(want_size, "thing");
    check(sized.has_value() == (v.size() == want_size), "array(size) checks the size");
    if (!sized) check_error_at(sized.error(), n, "a length error names its place");
    const auto floats = n.numbers<float>(b);
    bool want = true;
    for (const Json& e : v) {
      want = want && e.is_number() && reference_within(e.get<double>(), b) &&
             std::isfinite(static_cast<float>(e.get<double>()));
    }
    check(floats.has_value() == want, "numbers<float>() accepts exactly floats in bounds");
    if (floats) {
      check(floats->size() == v.size(), "numbers<float>() has every element");
      for (std::size_t i = 0; i < v.size(); ++i) {
        // The nearest float to a value in bounds (which may be half an ulp outside them).
        check((*floats)[i] == static_cast<float>(v[i].get<double>()), "a float is the value");
      }
    } else {
      check_refusal(floats.error(), n.path().size() + 30);
    }
  }

  if (v.is_object()) {
    const auto only = n.only({"time", "position", "mask", "name"});
    bool want = true;
    for (auto it = v.begin(); it != v.end(); ++it) {
      const std::string& k = it.key();
      want = want && (k.starts_with('_') || k == "comment" || k == "time" || k == "position" ||
                      k == "mask" || k == "name");
    }
    check(only.has_value() == want, "only() refuses exactly the unknown members");
    if (!only) {
      check_refusal(only.error(), 2 * n.path().size() + 2 * v.size() + 100);
      check(only.error().message.find("unknown field") != std::string::npos,
            "an unknown member is named as such", only.error().message);
    }
    const auto missing = n.required("\x01missing");
    check(!missing.has_value(), "a missing member is refused");
    check_error_at(missing.error(),
                   Node(n.document(), n.value(), member_path(n.path(), "\x01missing")),
                   "a missing member is named");
    check(n.members().size() == v.size(), "members() lists every member");
  }
}

// Pre-order walk of the DOM (depth <= kMaxDepth: the recursion is bounded). `n` is of the
// document without its text; `lined` the one with it.
void walk(const Node& n, const Document& lined, const std::map<std::string, int>& lines,
          std::size_t& count, std::size_t salt) {
  if (count++ >= kMaxNodes) return;
  check_node(n, salt + count);
  if (count <= kMaxLinedNodes) {
    if (const auto it = lines.find(n.path()); it != lines.end()) {
      check_lines(Node(lined, n.value(), n.path()), it->second);
    }
  }
  const Json& v = n.value();
  if (v.is_object()) {
    for (const auto& [key, child] : n.members()) {
      if (key.find_first_of("[]\"") == std::string::npos) {
        check(parent_path(child.path()) == n.path(), "parent_path undoes member_path",
              child.path());
      }
      walk(child, lined, lines, count, salt);
    }
  } else if (v.is_array()) {
    for (std::size_t i = 0; i < n.size(); ++i) {
      const Node child = n.element(i);
      check(parent_path(child.path()) == n.path(), "parent_path undoes element_path");
      walk(child, lined, lines, count, salt);
    }
  }
}

std::size_t depth_of(const Json& v) {
  std::size_t deepest = 0;
  if (v.is_object() || v.is_array()) {
    for (const Json& e : v) deepest = std::max(deepest, depth_of(e));
    return deepest + 1;
  }
  return 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const Document doc(std::string(kSource), text);
  const auto parsed = doc.parse(text);

  DepthSax sax;
  // nlohmann's own parser stops at a NUL byte (and accepts what came before): not the reference.
  const bool well_formed = text.find('\0') == std::string_view::npos && Json::sax_parse(text, &sax);
  if (!parsed) {
    check_refusal(parsed.error());
    const bool deep = parsed.error().message.find("nested deeper than") != std::string::npos;
    check(!well_formed || deep, "well-formed JSON is refused only for its depth",
          parsed.error().message);
    if (well_formed) check(sax.deepest > kMaxDepth, "a refusal for depth is deep");
    // The scanner walks any text, however deep or malformed, within bounded memory.
    (void)find_line(text, "a[0].b");
    return 0;
  }
  check(well_formed, "what parse accepts is well-formed");
  check(sax.deepest <= kMaxDepth && depth_of(*parsed) <= kMaxDepth, "accepted text is not deep");

  // Round trip.
  const std::string compact = parsed->dump(-1, ' ', false, Json::error_handler_t::strict);
  const auto again = doc.parse(compact);
  check(again.has_value() && *again == *parsed, "dump then parse gives the same value", compact);

  // Lines, in the pretty layout whose lines are known.
  const std::string pretty = parsed->dump(1);
  std::map<std::string, int> expected;
  layout(*parsed, "", 1, true, expected);
  const auto scanned = value_lines(pretty);
  std::size_t looked_up = 0;
  for (const auto& [path, line] : expected) {
    const auto it = scanned.find(path);
    check(it != scanned.end() && it->second == line, "value_lines names the value's line", path);
    if (looked_up++ < kMaxLinedNodes) {
      check(find_line(pretty, path) == line, "find_line names the value's line", path);
    }
  }

  const Document lined(std::string(kSource), pretty);
  const auto value = lined.parse(pretty);
  check(value.has_value() && *value == *parsed, "the pretty dump parses to the same value");
  const Document unlined{std::string(kSource)};
  std::size_t count = 0;
  walk(Node(unlined, *value), lined, expected, count, size);
  return 0;
}
