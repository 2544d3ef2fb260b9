#pragma once
// The interchange file (README.md here, "The interchange file"): JSON lines, a header then one
// example per line. Parsing and writing only, no SQLite and no disk, so the parser is fuzzed on
// its own (fuzz/import_fuzz.cpp); Database::export_file and import_file wrap it.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "tbt/core/error.hpp"
#include "tbt/examples/record.hpp"

namespace tbt::examples::interchange {

inline constexpr std::string_view kFormat = "tbt-examples";
// 2 adds each example's "state"; version-1 files (every example active) are still read.
inline constexpr int kFileVersion = 2;
inline constexpr int kOldestFileVersion = 1;

std::string hex16(std::uint64_t v);
std::optional<std::uint64_t> parse_hex16(std::string_view s);

// Compatibility is the fingerprint and the lengths; the name is informative only. Nothing: the
// same robot; else what differs, naming both.
std::optional<std::string> robot_mismatch(const RobotInfo& theirs, const RobotInfo& ours);

struct Parsed {
  std::vector<Record> records;     // original_id = the file's id; id 0; every one check_record()ed
  std::vector<std::size_t> lines;  // the line of each record (1-based)
};

// Every line of `content` checked (the header against `robot`, each example with check_record
// against it), or the first problem as "<name>:<line>: field '<path>': <what>".
Result<Parsed> parse(std::string_view name, std::string_view content, const RobotInfo& robot);

// The file for `records` (their `id` is written as the file's id), header first; `exported` is
// the header's UNIX time.
Result<std::string> write(const RobotInfo& robot, const std::vector<Record>& records,
                          std::int64_t exported);

}  // namespace tbt::examples::interchange
