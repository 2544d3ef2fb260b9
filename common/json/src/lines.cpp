#include "tbt/json/lines.hpp"

#include "tbt/json/fields.hpp"

namespace tbt::json {

namespace {

class Scanner {
 public:
  explicit Scanner(std::string_view text) : text_(text) {}

  std::map<std::string, int> run() {
    skip_space();
    if (pos_ < text_.size()) value("");
    return std::move(lines_);
  }

 private:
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

  // A string starting at pos_ (on the opening quote); returns its raw content (escapes kept,
  // which is what a member name without escapes looks like anyway).
  std::string_view string() {
    const std::size_t begin = ++pos_;
    while (pos_ < text_.size() && text_[pos_] != '"') {
      if (text_[pos_] == '\\') ++pos_;
      ++pos_;
    }
    const std::string_view content = text_.substr(begin, pos_ - begin);
    if (pos_ < text_.size()) ++pos_;
    return content;
  }

  void value(const std::string& path) {
    lines_.emplace(path, line_);
    if (pos_ >= text_.size()) return;
    const char c = text_[pos_];
    if (c == '{') {
      ++pos_;
      skip_space();
      while (pos_ < text_.size() && text_[pos_] != '}') {
        const std::string name(string());
        skip_space();
        if (pos_ < text_.size() && text_[pos_] == ':') ++pos_;
        skip_space();
        value(member_path(path, name));
        skip_space();
        if (pos_ < text_.size() && text_[pos_] == ',') ++pos_;
        skip_space();
      }
      if (pos_ < text_.size()) ++pos_;
    } else if (c == '[') {
      ++pos_;
      skip_space();
      for (std::size_t i = 0; pos_ < text_.size() && text_[pos_] != ']'; ++i) {
        value(element_path(path, i));
        skip_space();
        if (pos_ < text_.size() && text_[pos_] == ',') ++pos_;
        skip_space();
      }
      if (pos_ < text_.size()) ++pos_;
    } else if (c == '"') {
      string();
    } else {
      // A number or a literal: runs to the next delimiter.
      while (pos_ < text_.size()) {
        const char d = text_[pos_];
        if (d == ',' || d == '}' || d == ']' || d == ' ' || d == '\n' || d == '\t' || d == '\r') {
          break;
        }
        ++pos_;
      }
    }
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  int line_ = 1;
  std::map<std::string, int> lines_;
};

}  // namespace

std::map<std::string, int> value_lines(std::string_view text) {
  return Scanner(text).run();
}

int line_of(const std::map<std::string, int>& lines, std::string_view path) {
  std::string at(path);
  for (;;) {
    if (auto it = lines.find(at); it != lines.end()) return it->second;
    if (at.empty()) return 1;
    at = parent_path(at);
  }
}

}  // namespace tbt::json
