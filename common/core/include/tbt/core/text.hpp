#pragma once
// Text that crosses a boundary (a DDS string, a request, a file) may hold any bytes; JSON and the
// page need UTF-8. Checked or repaired here, once, at the boundary.
#include <string>
#include <string_view>

namespace tbt {

// Well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, at most U+10FFFF).
bool is_valid_utf8(std::string_view text);
// `text` with every ill-formed sequence replaced by U+FFFD; valid text comes back unchanged.
std::string to_valid_utf8(std::string_view text);

}  // namespace tbt
