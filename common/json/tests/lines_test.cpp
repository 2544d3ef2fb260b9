// The line scanner: every value's path and line, and the line of a value that is missing.
#include "tbt/json/lines.hpp"

#include <gtest/gtest.h>

#include <string>

#include "tbt/json/fields.hpp"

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

TEST(Lines, FindLineFromTheTextAgreesWithTheMap) {
  const std::string text = "{\n \"a\": [1,\n  {\"b.c\": 2}],\n \"d\": \"x\"\n}";
  const auto lines = value_lines(text);
  for (const char* path : {"", "a", "a[0]", "a[1]", "a[1][\"b.c\"]", "a[1].missing", "a[7]", "d",
                           "d.x", "nowhere"}) {
    EXPECT_EQ(find_line(text, path), line_of(lines, path)) << path;
  }
  EXPECT_EQ(find_line("", "x"), 1);
}

// 100 000 levels once overflowed the stack (a recursive scanner) and would have built a path per
// level: now the walk is iterative and lists nothing below kMaxDepth.
TEST(Lines, ADeeplyNestedTextIsWalkedWithoutRecursion) {
  const std::size_t n = 100000;
  const std::string deep = std::string(n, '[') + "\n" + std::string(n, ']');
  EXPECT_EQ(value_lines(deep).size(), kMaxDepth + 1);
  EXPECT_EQ(find_line(deep, "[0][0]"), 1);
  EXPECT_EQ(find_line(deep, "[0][0][1]"), 1);
}

// The scanner follows the grammar without checking it; on text that is no JSON (a `}` closing an
// array) it once stood still forever (found by json_fuzz).
TEST(Lines, TextThatIsNoJsonIsWalkedToItsEnd) {
  EXPECT_EQ(find_line("[}", "[1]"), 1);
  EXPECT_EQ(find_line("{\"a\": [1, :, }, \n\"b\": 2}", "b"), 1);
  EXPECT_EQ(value_lines("[1 2 } ]").size(), 4u);  // the root, 1, 2 and the stray }
}

}  // namespace
}  // namespace tbt::json
