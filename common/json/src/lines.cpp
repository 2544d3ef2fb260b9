#include "tbt/json/lines.hpp"

#include <algorithm>
#include <functional>
#include <vector>

#include "tbt/json/fields.hpp"

namespace tbt::json {

namespace {

// Walks the text's values in order, calling `visit(path, line)` for each until it returns false.
// Iterative, with one path string shared by all values: a hostile nesting costs neither stack nor
// a copy of its path per level. Values deeper than kMaxDepth are walked but not visited (their
// paths are not built: Document::parse refuses such text anyway).
class Scanner {
 public:
  using Visit = std::function<bool(const std::string& path, int line)>;

  explicit Scanner(std::string_view text) : text_(text) {}

  void run(const Visit& visit) {
    skip_space();
    if (pos_ >= text_.size()) return;
    std::vector<Frame> stack;
    std::string path;
    for (;;) {
      if (stack.size() <= kMaxDepth && !visit(path, line_)) return;
      if (pos_ >= text_.size()) return;
      const char c = text_[pos_];
      if (c == '{' || c == '[') {
        ++pos_;
        stack.push_back({c == '{', 0, path.size()});
        skip_space();
      } else {
        if (c == '"') {
          string();
        } else {
          literal();
        }
        if (stack.empty()) return;
        after_value();
      }
      // Close the containers that end here; then the next member or element of the innermost.
      for (;;) {
        if (stack.empty()) return;
        const Frame& f = stack.back();
        if (pos_ < text_.size() && text_[pos_] != (f.object ? '}' : ']')) break;
        if (pos_ < text_.size()) ++pos_;
        stack.pop_back();
        if (stack.empty()) return;
        after_value();
      }
      Frame& f = stack.back();
      path.resize(f.path_size);
      if (f.object) {
        const std::string_view name = string();
        skip_space();
        if (pos_ < text_.size() && text_[pos_] == ':') ++pos_;
        skip_space();
        if (stack.size() <= kMaxDepth) append_member_path(path, name);
      } else if (stack.size() <= kMaxDepth) {
        append_element_path(path, f.index);
      }
      ++f.index;
    }
  }

 private:
  struct Frame {
    bool object;
    std::size_t index;      // of the next element
    std::size_t path_size;  // the container's own path is path.substr(0, path_size)
  };

  void skip_space() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
      } else if (c != ' ' && c != '\t' && c != '\r') {
        return;
      }
      ++pos_;
    }
  }

  // Past the separator after a member or an element.
  void after_value() {
    skip_space();
    if (pos_ < text_.size() && text_[pos_] == ',') ++pos_;
    skip_space();
  }

  // A string starting at pos_ (on the opening quote); returns its raw content (escapes kept,
  // which is what a member name without escapes looks like anyway).
  std::string_view string() {
    const std::size_t begin = ++pos_;
    while (pos_ < text_.size() && text_[pos_] != '"') {
      if (text_[pos_] == '\\') ++pos_;
      ++pos_;
    }
    const std::size_t end = std::min(pos_, text_.size());
    if (pos_ < text_.size()) ++pos_;
    return text_.substr(begin, end - begin);
  }

  // A number or a literal: runs to the next delimiter. At least one character, so that text
  // that is no JSON (a `}` closing an array) cannot hold the walk in place.
  void literal() {
    if (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    while (pos_ < text_.size()) {
      const char d = text_[pos_];
      if (d == ',' || d == '}' || d == ']' || d == ' ' || d == '\n' || d == '\t' || d == '\r') {
        break;
      }
      ++pos_;
    }
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

}  // namespace

std::map<std::string, int> value_lines(std::string_view text) {
  std::map<std::string, int> lines;
  Scanner(text).run([&](const std::string& path, int line) {
    lines.emplace(path, line);
    return true;
  });
  return lines;
}

int line_of(const std::map<std::string, int>& lines, std::string_view path) {
  std::string at(path);
  for (;;) {
    if (auto it = lines.find(at); it != lines.end()) return it->second;
    if (at.empty()) return 1;
    at = parent_path(at);
  }
}

int find_line(std::string_view text, std::string_view path) {
  // The value and its enclosing ones, nearest first: the first of them the text has wins, as in
  // the map version above, but nothing is kept of the other values.
  std::vector<std::string> chain{std::string(path)};
  while (!chain.back().empty()) chain.push_back(parent_path(chain.back()));
  std::vector<int> found(chain.size(), 0);
  Scanner(text).run([&](const std::string& p, int line) {
    for (std::size_t i = 0; i < chain.size(); ++i) {
      if (found[i] == 0 && p == chain[i]) found[i] = line;
    }
    return found[0] == 0;  // the value itself: done
  });
  for (int line : found) {
    if (line > 0) return line;
  }
  return 1;
}

}  // namespace tbt::json
