// The line scanner: every value's path and line, and the line of a value that is missing.
#include "tbt/json/lines.hpp"

#include <gtest/gtest.h>

namespace tbt::json {
namespace {

TEST(Lines, PathsAndLines) {
  const auto lines = value_lines("{\n \"a\": [1,\n  {\"b.c\": 2}],\n \"d\": \"x\"\n}");
  EXPECT_EQ(lines.at(""), 1);
  EXPECT_EQ(lines.at("a"), 2);
  EXPECT_EQ(lines.at("a[0]"), 2);
  EXPECT_EQ(lines.at("a[1]"), 3);
  EXPECT_EQ(lines.at("a[1][\"b.c\"]"), 3);
  EXPECT_EQ(lines.at("d"), 4);
}

TEST(Lines, AMissingValueTakesItsEnclosingValuesLine) {
  const auto lines = value_lines("{\n \"a\": [1,\n  {\"b.c\": 2}],\n \"d\": \"x\"\n}");
  EXPECT_EQ(line_of(lines, "a[1][\"b.c\"]"), 3);
  EXPECT_EQ(line_of(lines, "a[1].missing"), 3);
  EXPECT_EQ(line_of(lines, "a[7]"), 2);
  EXPECT_EQ(line_of(lines, "nowhere"), 1);
  EXPECT_EQ(line_of({}, "x"), 1);
}

}  // namespace
}  // namespace tbt::json
