#pragma once
// The interchange file (README.md here, "The interchange file"): JSON lines, a header then one
// example per line. Parsing and writing only, no SQLite and no disk, so the parser is fuzzed on
// its own (fuzz/import_fuzz.cpp); Database::export_file and import_file wrap it.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/examples/record.hpp"

namespace tbt::examples::interchange {

inline constexpr std::string_view kFormat = "tbt-examples";
// 3: an example's "context" has either layout (record.hpp: base_context or cog_context values),
// the header's "context" is the base length. 2 added each example's "state". Versions 1 (every
// example active) and 2 are still read: there every context has the header's length, either
// layout's.
inline constexpr int kFileVersion = 3;
inline constexpr int kOldestFileVersion = 1;

std::string hex16(std::uint64_t v);
std::optional<std::uint64_t> parse_hex16(std::string_view s);

// A context length as its robot's base length: cog_context(motors) is base_context(motors);
// any other length is itself (a layout of no robot we know, so of another robot).
std::size_t base_of(std::size_t context, std::size_t motors);

// Compatibility is the fingerprint, the motor and sensor counts and the context's base length
// (base_of: a context with the CoG velocity and one without are the same robot's); the name is
// informative only. Nothing: the same robot; else what differs, naming both.
std::optional<std::string> robot_mismatch(const RobotInfo& theirs, const RobotInfo& ours);

struct Parsed {
  std::vector<Record> records;     // original_id = the file's id; id 0; every one check_record()ed
  std::vector<std::size_t> lines;  // the line of each record (1-based)
};

// Every line of `content` checked (the header against `robot`, each example with check_record
// against it), or the first problem as "<name>:<line>: field '<path>': <what>".
Result<Parsed> parse(std::string_view name, std::string_view content, const RobotInfo& robot);

// The file for `records` (their `id` is written as the file's id, their context as it is, either
// layout), header first (version kFileVersion, the robot's base context); `exported` is the
// header's UNIX time.
Result<std::string> write(const RobotInfo& robot, const std::vector<Record>& records,
                          std::int64_t exported);

}  // namespace tbt::examples::interchange
