#include "tbt/json/fields.hpp"

#include <algorithm>
#include <cctype>
#include <optional>
#include <sstream>

#include "tbt/core/text.hpp"

#include "tbt/json/lines.hpp"

namespace tbt::json {

namespace {

// Bounds as people write them: 0.01, 1, -3.1 (six significant digits, no trailing zeros).
std::string format_bound(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// The parser's message quotes what it last read, which may be megabytes of one string token.
constexpr std::size_t kMaxParserMessage = 300;

// `text` cut to at most `max` bytes, at a character boundary, with "..." when cut.
std::string cut(std::string_view text, std::size_t max) {
  if (text.size() <= max) return std::string(text);
  std::size_t end = max;
  while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80) --end;
  return std::string(text.substr(0, end)) + "...";
}

struct Place {
  int line = 1;
  int column = 1;
};

// Where the text first opens more than kMaxDepth arrays and objects, if it does: a scan of the
// brackets outside strings, before nlohmann builds anything. Malformed text is left to the parser.
std::optional<Place> too_deep(std::string_view text) {
  std::size_t depth = 0;
  bool in_string = false;
  Place at;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++at.line;
      at.column = 1;
      continue;
    }
    ++at.column;
    if (in_string) {
      if (c == '\\') {
        ++i;  // an escaped character (a quote, a backslash) does not end the string
        ++at.column;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxDepth) {
        --at.column;
        return at;
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
  return std::nullopt;
}

// Where the first NUL byte is, if there is one. JSON has none (in a string it must be escaped),
// and nlohmann's parser takes one for the end of the input: "{}\0<anything>" was read as {},
// the rest silently dropped (a file whose tail a crash filled with zeros, or a forged body).
std::optional<Place> first_nul(std::string_view text) {
  const std::size_t nul = text.find('\0');
  if (nul == std::string_view::npos) return std::nullopt;
  Place at;
  for (std::size_t i = 0; i < nul; ++i) {
    if (text[i] == '\n') {
      ++at.line;
      at.column = 1;
    } else {
      ++at.column;
    }
  }
  return at;
}

}  // namespace

void append_member_path(std::string& path, std::string_view name) {
  bool plain = !name.empty() && !std::isdigit(static_cast<unsigned char>(name.front()));
  for (char c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') plain = false;
  }
  if (plain) {
    if (!path.empty()) path += '.';
    path += name;
  } else {
    // Quoted as JSON and cut: a name from a hostile document (a megabyte, a terminal's escape
    // codes) reaches messages and logs through the path.
    path += '[';
    path += quoted(name);
    path += ']';
  }
}

void append_element_path(std::string& path, std::size_t index) {
  path += '[';
  path += std::to_string(index);
  path += ']';
}

std::string member_path(std::string_view parent, std::string_view name) {
  std::string out(parent);
  append_member_path(out, name);
  return out;
}

std::string element_path(std::string_view parent, std::size_t index) {
  std::string out(parent);
  append_element_path(out, index);
  return out;
}

std::string parent_path(std::string_view path) {
  // A quoted member name may hold dots and brackets: cut before its opening `["`.
  if (path.ends_with("\"]")) {
    if (auto open = path.rfind("[\""); open != std::string_view::npos) {
      return std::string(path.substr(0, open));
    }
  }
  if (path.ends_with(']')) {
    if (auto open = path.rfind('['); open != std::string_view::npos) {
      return std::string(path.substr(0, open));
    }
  }
  const auto dot = path.rfind('.');
  return dot == std::string_view::npos ? std::string() : std::string(path.substr(0, dot));
}

bool Bounds::contains(double x) const {
  return (min_open ? x > min : x >= min) && (max_open ? x < max : x <= max);
}

std::string Bounds::describe() const {
  const bool low = std::isfinite(min);
  const bool high = std::isfinite(max);
  if (low && high) {
    return std::string("in ") + (min_open ? "(" : "[") + format_bound(min) + ", " +
           format_bound(max) + (max_open ? ")" : "]");
  }
  if (low) return (min_open ? "> " : ">= ") + format_bound(min);
  if (high) return (max_open ? "< " : "<= ") + format_bound(max);
  return {};
}

Document::Document(std::string source, Style style) : source_(std::move(source)), style_(style) {}

Document::Document(std::string source, std::string_view text, Style style)
    : source_(std::move(source)), text_(text), with_lines_(true), style_(style) {}

Result<Json> Document::parse(std::string_view text) const {
  const std::string prefix = source_.empty() ? std::string() : source_ + ": ";
  if (auto nul = first_nul(text)) {
    return std::unexpected(Error{
        ErrorCode::kInvalidArgument,
        to_valid_utf8(source_ + (source_.empty() ? "line " : ":") + std::to_string(nul->line) +
                      ": a NUL byte (column " + std::to_string(nul->column) + "): not JSON text")});
  }
  if (auto deep = too_deep(text)) {
    return std::unexpected(Error{
        ErrorCode::kInvalidArgument,
        to_valid_utf8(source_ + (source_.empty() ? "line " : ":") + std::to_string(deep->line) +
                      ": nested deeper than " + std::to_string(kMaxDepth) +
                      " arrays and objects (column " + std::to_string(deep->column) + ")")});
  }
  try {
    return Json::parse(text);
  } catch (const Json::exception& e) {
    // A parse_error's message carries "at line L, column C"; out_of_range is a number overflow.
    return make_error(
        to_valid_utf8(prefix + "malformed JSON: " + cut(e.what(), kMaxParserMessage)));
  }
}

Error Document::error(std::string_view path, std::string_view what) const {
  std::string out = source_;
  if (with_lines_) {
    // Appended piecewise: `":" + string` trips GCC 12's false -Wrestrict (PR 105329) at -O3.
    out += ':';
    out += std::to_string(find_line(text_, path));
  }
  if (!out.empty()) out += ": ";
  if (style_ == Style::kPath) {
    out += path.empty() ? std::string_view("top level") : path;
    out += ": ";
  } else if (!path.empty()) {
    out += "field '";
    out += path;
    out += "': ";
  }
  out += what;
  return {ErrorCode::kInvalidArgument, to_valid_utf8(out)};
}

std::string describe_value(const Json& value) {
  switch (value.type()) {
    case Json::value_t::null:
      return "null";
    case Json::value_t::boolean:
      return value.get<bool>() ? "true" : "false";
    case Json::value_t::number_integer:
    case Json::value_t::number_unsigned:
      return value.dump();
    case Json::value_t::number_float: {
      const double d = value.get<double>();
      if (std::isnan(d)) return "NaN";
      if (std::isinf(d)) return d > 0 ? "infinity" : "-infinity";
      return value.dump();
    }
    case Json::value_t::string: {
      // Short strings as written (a bad enum value reads best quoted); long ones by kind.
      if (value.get_ref<const std::string&>().size() > 40) return "a string";
      return value.dump(-1, ' ', false, Json::error_handler_t::replace);
    }
    case Json::value_t::array:
      return "an array";
    case Json::value_t::object:
      return "an object";
    case Json::value_t::binary:
      return "binary data";
    case Json::value_t::discarded:
      break;
  }
  return "nothing";
}

std::string quoted(std::string_view text, std::size_t max) {
  return Json(cut(text, max)).dump(-1, ' ', false, Json::error_handler_t::replace);
}

Result<Node> Node::object() const {
  if (!value_->is_object()) return mismatch("an object");
  return *this;
}

Result<Node> Node::array() const {
  if (!value_->is_array()) return mismatch("an array");
  return *this;
}

Result<Node> Node::array(std::size_t size, std::string_view per) const {
  if (!value_->is_array()) return mismatch("an array");
  if (value_->size() != size) {
    std::string what =
        "has " + std::to_string(value_->size()) + " values, expected " + std::to_string(size);
    if (!per.empty()) what += " (one per " + std::string(per) + ")";
    return fail(what);
  }
  return *this;
}

Result<std::string> Node::string() const {
  if (!value_->is_string()) return mismatch("a string");
  return value_->get<std::string>();
}

Result<bool> Node::boolean() const {
  if (!value_->is_boolean()) return mismatch("true or false");
  return value_->get<bool>();
}

Result<double> Node::number(const Bounds& bounds) const {
  const std::string range = bounds.describe();
  const std::string expected = range.empty() ? "a number" : "a number " + range;
  if (!value_->is_number()) return mismatch(expected);
  const double v = value_->get<double>();
  if (!std::isfinite(v) || !bounds.contains(v)) return mismatch(expected);
  return v;
}

bool Node::has(std::string_view key) const {
  return value_->is_object() && value_->contains(std::string(key));
}

Result<Node> Node::required(std::string_view key) const {
  if (!value_->is_object()) return mismatch("an object");
  auto it = value_->find(std::string(key));
  if (it == value_->end()) return fail_at(key, "missing");
  return Node(*document_, *it, member_path(path_, key));
}

std::optional<Node> Node::optional(std::string_view key) const {
  if (!value_->is_object()) return std::nullopt;
  auto it = value_->find(std::string(key));
  if (it == value_->end()) return std::nullopt;
  return Node(*document_, *it, member_path(path_, key));
}

Result<void> Node::only(std::initializer_list<std::string_view> allowed) const {
  if (!value_->is_object()) return mismatch("an object");
  for (auto it = value_->begin(); it != value_->end(); ++it) {
    const std::string& key = it.key();
    if (key.starts_with('_') || key == "comment") continue;
    if (std::ranges::find(allowed, key) != allowed.end()) continue;
    std::string list;
    for (std::string_view a : allowed) {
      if (!list.empty()) list += ", ";
      list += a;
    }
    return fail_at(key, "unknown field (expected one of: " + list + ")");
  }
  return {};
}

std::vector<std::pair<std::string, Node>> Node::members() const {
  std::vector<std::pair<std::string, Node>> out;
  if (!value_->is_object()) return out;
  for (auto it = value_->begin(); it != value_->end(); ++it) {
    out.emplace_back(it.key(), Node(*document_, it.value(), member_path(path_, it.key())));
  }
  return out;
}

Result<Node> Node::object(std::string_view key) const {
  auto m = required(key);
  if (!m) return m;
  return m->object();
}

Result<Node> Node::array(std::string_view key) const {
  auto m = required(key);
  if (!m) return m;
  return m->array();
}

Result<std::string> Node::string(std::string_view key) const {
  auto m = required(key);
  if (!m) return std::unexpected(m.error());
  return m->string();
}

Result<bool> Node::boolean(std::string_view key) const {
  auto m = required(key);
  if (!m) return std::unexpected(m.error());
  return m->boolean();
}

Result<double> Node::number(std::string_view key, const Bounds& bounds) const {
  auto m = required(key);
  if (!m) return std::unexpected(m.error());
  return m->number(bounds);
}

Result<std::string> Node::string_or(std::string_view key, std::string fallback) const {
  auto m = optional(key);
  if (!m) return fallback;
  return m->string();
}

Result<bool> Node::boolean_or(std::string_view key, bool fallback) const {
  auto m = optional(key);
  if (!m) return fallback;
  return m->boolean();
}

Result<double> Node::number_or(std::string_view key, double fallback, const Bounds& bounds) const {
  auto m = optional(key);
  if (!m) return fallback;
  return m->number(bounds);
}

}  // namespace tbt::json
