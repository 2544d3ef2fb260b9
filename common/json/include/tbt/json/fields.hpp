#pragma once
// The fields of a parsed JSON document, read with one set of checks and one way of saying what is
// wrong and where: a required or optional member of a given type, within bounds, and an error
// such as "walk.json:9: keyframes[3].time: must be a number >= 0, not -1". Every format TbT reads
// (motion files, the examples export, teacher profiles, the editor's API) checks its fields with
// it, so a wrong value reads the same in each (common/json/README.md).
#include <cmath>
#include <concepts>
#include <cstddef>
#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "tbt/core/error.hpp"

namespace tbt::json {

using Json = nlohmann::json;

// The deepest nesting of arrays and objects a document may have. TbT's formats need a handful of
// levels; the limit keeps a hostile document (100 000 `[`) from exhausting the stack or memory of
// whatever walks it (the line scanner, a dump, a copy).
inline constexpr std::size_t kMaxDepth = 64;

// Paths name a value from the document's root: members as `.name` (the first without the dot),
// or `["name"]` when the name is not a plain identifier (joint names have dots:
// `change["m16.lShP"]`; the name escaped as in JSON and cut to 64 bytes, as quoted() does);
// elements as `[i]`. The root is "".
std::string member_path(std::string_view parent, std::string_view name);
std::string element_path(std::string_view parent, std::size_t index);
// The same, appended in place to the parent's path.
void append_member_path(std::string& path, std::string_view name);
void append_element_path(std::string& path, std::size_t index);
// The enclosing value's path: "a.b[2]" -> "a.b" -> "a" -> "".
std::string parent_path(std::string_view path);

// The numbers a field admits: closed at both ends by default, either end open or absent.
struct Bounds {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false;
  bool max_open = false;

  static Bounds at_least(double min) { return {.min = min}; }
  static Bounds above(double min) { return {.min = min, .min_open = true}; }
  static Bounds within(double min, double max) { return {.min = min, .max = max}; }
  // (min, max]: a tolerance, a duration.
  static Bounds above_up_to(double min, double max) {
    return {.min = min, .max = max, .min_open = true};
  }

  bool contains(double x) const;
  // ">= 0", "> 0", "<= 3", "in [0.01, 1]", "in (0, 1]"; "" when unbounded.
  std::string describe() const;
};

// How an error names its place.
enum class Style {
  kPath,   // "<source>: <path>: <what>"; the root is "top level"
  kField,  // "<source>: field '<path>': <what>"; the root: "<source>: <what>"
};

// The document's name and how its errors read. Not copied into nodes: it must outlive them.
class Document {
 public:
  // `source`: the file (or "file:line" for one line of a JSON-lines file); empty: errors start
  // with the place.
  explicit Document(std::string source, Style style = Style::kPath);
  // With the text the document was parsed from (kept by reference: it must outlive this): errors
  // also name the line of the value at fault, "<source>:<line>: <path>: <what>" (for a missing
  // member, the line of the object that lacks it). The lines are found only when an error is.
  Document(std::string source, std::string_view text, Style style = Style::kPath);

  // Parses `text`; malformed JSON (or a number no double holds) is
  // "<source>: malformed JSON: <the parser's message, with its line and column>", and arrays and
  // objects nested deeper than kMaxDepth are "<source>:<line>: nested deeper than 64 arrays and
  // objects (column <c>)", refused before anything is built. Every message is valid UTF-8 and
  // at most a few hundred bytes besides the source (the parser's echo of the text is cut).
  Result<Json> parse(std::string_view text) const;

  // An error at the value `path` (valid UTF-8: the source, a file name, may not be).
  Error error(std::string_view path, std::string_view what) const;
  std::unexpected<Error> fail(std::string_view path, std::string_view what) const {
    return std::unexpected(error(path, what));
  }

 private:
  std::string source_;
  std::string_view text_;
  bool with_lines_ = false;
  Style style_;
};

// What a value is, for "must be X, not Y": a number as written, a short string quoted, else
// its kind ("an object", "null").
std::string describe_value(const Json& value);

// `text` as a JSON string literal for a message: quoted and escaped (no control character reaches
// a log or a terminal), valid UTF-8, at most `max` bytes of it ("..." when cut): a name from a
// hostile document is echoed, not a megabyte of it.
std::string quoted(std::string_view text, std::size_t max = 64);

template <class T>
concept Real = std::same_as<T, float> || std::same_as<T, double>;

// One value of a document and its path. Checks come back as values: a Node, or the error.
class Node {
 public:
  Node(const Document& document, const Json& value, std::string path = {})
      : document_(&document), value_(&value), path_(std::move(path)) {}

  const Json& value() const { return *value_; }
  const std::string& path() const { return path_; }
  const Document& document() const { return *document_; }

  // An error at this value, or at its member `key` (present or not).
  std::unexpected<Error> fail(std::string_view what) const { return document_->fail(path_, what); }
  std::unexpected<Error> fail_at(std::string_view key, std::string_view what) const {
    return document_->fail(member_path(path_, key), what);
  }

  // This value, checked.
  Result<Node> object() const;
  Result<Node> array() const;
  // An array of exactly `size` elements; `per` names what each stands for ("sensor").
  Result<Node> array(std::size_t size, std::string_view per = {}) const;
  Result<std::string> string() const;
  Result<bool> boolean() const;
  // A finite number within `bounds`.
  Result<double> number(const Bounds& bounds = {}) const;
  // An integer (not 2.5) in [min, max].
  template <std::integral T>
  Result<T> integer(T min = std::numeric_limits<T>::lowest(),
                    T max = std::numeric_limits<T>::max()) const;
  // An array of numbers (T: float or double), each within `bounds` and finite as a T (a float
  // cannot hold 1e300).
  template <Real T>
  Result<std::vector<T>> numbers(const Bounds& bounds = {}) const;
  template <Real T>
  Result<std::vector<T>> numbers(std::size_t size, std::string_view per = {},
                                 const Bounds& bounds = {}) const;

  // Members of an object (call on a checked object).
  bool has(std::string_view key) const;
  Result<Node> required(std::string_view key) const;  // "missing" when absent
  std::optional<Node> optional(std::string_view key) const;
  // Members other than `allowed` are refused, so a misspelt one is not silently ignored; names
  // starting with '_', and "comment", are free for notes.
  Result<void> only(std::initializer_list<std::string_view> allowed) const;
  // Every member, in the order nlohmann keeps them (sorted by name).
  std::vector<std::pair<std::string, Node>> members() const;

  // Elements of an array (call on a checked array).
  std::size_t size() const { return value_->size(); }
  bool empty() const { return value_->empty(); }
  Node element(std::size_t index) const {
    return Node(*document_, (*value_)[index], element_path(path_, index));
  }

  // A required member, checked: required(key), then the check on it.
  Result<Node> object(std::string_view key) const;
  Result<Node> array(std::string_view key) const;
  Result<std::string> string(std::string_view key) const;
  Result<bool> boolean(std::string_view key) const;
  Result<double> number(std::string_view key, const Bounds& bounds = {}) const;
  template <std::integral T>
  Result<T> integer(std::string_view key, T min = std::numeric_limits<T>::lowest(),
                    T max = std::numeric_limits<T>::max()) const;
  template <Real T>
  Result<std::vector<T>> numbers(std::string_view key, std::size_t size, std::string_view per = {},
                                 const Bounds& bounds = {}) const;

  // An optional member: `fallback` when absent, checked when present.
  Result<std::string> string_or(std::string_view key, std::string fallback) const;
  Result<bool> boolean_or(std::string_view key, bool fallback) const;
  Result<double> number_or(std::string_view key, double fallback, const Bounds& bounds = {}) const;
  template <std::integral T>
  Result<T> integer_or(std::string_view key, T fallback, T min = std::numeric_limits<T>::lowest(),
                       T max = std::numeric_limits<T>::max()) const;

 private:
  // "must be <expected>, not <what this value is>".
  std::unexpected<Error> mismatch(std::string_view expected) const {
    return fail("must be " + std::string(expected) + ", not " + describe_value(*value_));
  }

  const Document* document_;
  const Json* value_;
  std::string path_;
};

// "an integer", "a non-negative integer", "an integer >= 1", "an integer in [1, 4]".
template <std::integral T>
std::string describe_integer(T min, T max) {
  const bool low = min == std::numeric_limits<T>::lowest();
  const bool high = max == std::numeric_limits<T>::max();
  if (low && high) return std::is_unsigned_v<T> ? "a non-negative integer" : "an integer";
  if (high) return "an integer >= " + std::to_string(min);
  if (low) return "an integer <= " + std::to_string(max);
  return "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]";
}

template <std::integral T>
Result<T> Node::integer(T min, T max) const {
  const std::string expected = describe_integer(min, max);
  if (!value_->is_number_integer()) return mismatch(expected);
  if (value_->is_number_unsigned()) {
    const auto v = value_->get<std::uint64_t>();
    if (std::cmp_less(v, min) || std::cmp_greater(v, max)) return mismatch(expected);
    return static_cast<T>(v);
  }
  const auto v = value_->get<std::int64_t>();
  if (std::cmp_less(v, min) || std::cmp_greater(v, max)) return mismatch(expected);
  return static_cast<T>(v);
}

template <Real T>
Result<std::vector<T>> Node::numbers(const Bounds& bounds) const {
  auto a = array();
  if (!a) return std::unexpected(a.error());
  std::vector<T> out;
  out.reserve(size());
  for (std::size_t i = 0; i < size(); ++i) {
    const Node e = element(i);
    auto v = e.number(bounds);
    if (!v) return std::unexpected(v.error());
    const T t = static_cast<T>(*v);
    if (!std::isfinite(t)) {
      return e.fail("must be a number a float can hold, not " + describe_value(e.value()));
    }
    out.push_back(t);
  }
  return out;
}

template <Real T>
Result<std::vector<T>> Node::numbers(std::size_t size, std::string_view per,
                                     const Bounds& bounds) const {
  auto a = array(size, per);
  if (!a) return std::unexpected(a.error());
  return numbers<T>(bounds);
}

template <std::integral T>
Result<T> Node::integer(std::string_view key, T min, T max) const {
  auto m = required(key);
  if (!m) return std::unexpected(m.error());
  return m->integer<T>(min, max);
}

template <Real T>
Result<std::vector<T>> Node::numbers(std::string_view key, std::size_t size, std::string_view per,
                                     const Bounds& bounds) const {
  auto m = required(key);
  if (!m) return std::unexpected(m.error());
  return m->numbers<T>(size, per, bounds);
}

template <std::integral T>
Result<T> Node::integer_or(std::string_view key, T fallback, T min, T max) const {
  auto m = optional(key);
  if (!m) return fallback;
  return m->integer<T>(min, max);
}

}  // namespace tbt::json
