#include "tbt/core/text.hpp"

#include <gtest/gtest.h>

namespace tbt {
namespace {

TEST(Utf8, WellFormedTextPassesUnchanged) {
  for (const char* s :
       {"", "plain", "caf\xC3\xA9", "\xE2\x82\xAC", "\xF0\x9F\x98\x80", "\xF4\x8F\xBF\xBF"}) {
    EXPECT_TRUE(is_valid_utf8(s)) << s;
    EXPECT_EQ(to_valid_utf8(s), s);
  }
}

TEST(Utf8, IllFormedBytesAreRefusedAndReplaced) {
  // A stray byte, a truncated sequence, an overlong '/', a surrogate, past U+10FFFF.
  for (const char* s : {"\xFF", "a\xC3", "\xC0\xAF", "\xED\xA0\x80", "\xF4\x90\x80\x80", "\x80"}) {
    EXPECT_FALSE(is_valid_utf8(s)) << s;
    const std::string fixed = to_valid_utf8(s);
    EXPECT_TRUE(is_valid_utf8(fixed));
    EXPECT_NE(fixed.find("\xEF\xBF\xBD"), std::string::npos);
  }
  EXPECT_EQ(to_valid_utf8("ok\xFFok"), "ok\xEF\xBF\xBDok");
  EXPECT_EQ(to_valid_utf8("\xC3\xA9\xFF"), "\xC3\xA9\xEF\xBF\xBD");  // what was valid stays
}

}  // namespace
}  // namespace tbt
