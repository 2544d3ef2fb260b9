#pragma once
// Where each value of a JSON text starts (its line), by path (fields.hpp's member_path and
// element_path), so that an error found after parsing can name its line: nlohmann's DOM keeps no
// positions. The scanner walks text that has already parsed, so it only follows the grammar and
// never diagnoses it.
#include <map>
#include <string>
#include <string_view>

namespace tbt::json {

// path -> 1-based line of the first character of the value; the root is "". Values nested deeper
// than kMaxDepth (fields.hpp) are not listed.
std::map<std::string, int> value_lines(std::string_view text);

// The line of the value at `path`, or (a missing member) of its nearest enclosing value; 1 if
// none is found.
int line_of(const std::map<std::string, int>& lines, std::string_view path);
// The same, from the text, keeping nothing but the value's enclosing paths (memory bounded by the
// nesting, not by the document): what an error uses.
int find_line(std::string_view text, std::string_view path);

}  // namespace tbt::json
