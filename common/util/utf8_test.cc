#include "common/util/utf8.h"

#include <gtest/gtest.h>

namespace p2a {
namespace {

TEST(Utf8Test, ValidTextIsKeptAsItIs) {
  const std::string text = "the mug's handle \xE2\x80\x94 caf\xC3\xA9 \xF0\x9F\x94\xA7";
  EXPECT_EQ(FirstInvalidUtf8(text), std::nullopt);
  EXPECT_EQ(SanitizeUtf8(text), text);
}

TEST(Utf8Test, FindsTheFirstInvalidByte) {
  EXPECT_EQ(FirstInvalidUtf8("caf\xE9!"), 3u);          // Latin-1 e-acute
  EXPECT_EQ(FirstInvalidUtf8("ab\xC0\xAF"), 2u);        // overlong '/'
  EXPECT_EQ(FirstInvalidUtf8("x\xED\xA0\x80"), 1u);     // a UTF-16 surrogate
  EXPECT_EQ(FirstInvalidUtf8("\xF4\x90\x80\x80"), 0u);  // above U+10FFFF
  EXPECT_EQ(FirstInvalidUtf8("ok\xE2\x80"), 2u);        // cut short at the end
  EXPECT_EQ(FirstInvalidUtf8(std::string("a\0b", 3)), std::nullopt);
}

TEST(Utf8Test, SanitizeReplacesEachInvalidByteAndResultIsValid) {
  const std::string latin1_page = "<html>Bad Gateway \xE0 \xFF\xFE</html>";
  const std::string clean = SanitizeUtf8(latin1_page);
  EXPECT_EQ(FirstInvalidUtf8(clean), std::nullopt);
  EXPECT_EQ(clean, "<html>Bad Gateway \xEF\xBF\xBD \xEF\xBF\xBD\xEF\xBF\xBD</html>");
}

TEST(Utf8Test, LogSafeEscapesNewlinesSoNoLineCanBeForged) {
  EXPECT_EQ(LogSafe("abc\n[error] forged"), "abc\\x0A[error] forged");
  EXPECT_EQ(LogSafe(std::string(300, 'a'), 10), std::string(10, 'a') + "...");
  EXPECT_EQ(FirstInvalidUtf8(LogSafe("\xFF\r")), std::nullopt);
  EXPECT_EQ(LogSafe("\xFF\r"), "\xEF\xBF\xBD\\x0D");
}

}  // namespace
}  // namespace p2a
