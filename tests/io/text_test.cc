#include "io/internal/text.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <string_view>

namespace metabeam::io::internal {
namespace {

TEST(TextTest, TheBlanksAreSpaceTabCrVtAndFfButNotLf) {
  for (const char c : {' ', '\t', '\r', '\v', '\f'}) EXPECT_TRUE(IsBlank(c)) << int{c};
  for (const char c : {'\n', '\0', 'a', '-', '\x7F'}) EXPECT_FALSE(IsBlank(c)) << int{c};
  EXPECT_FALSE(IsBlank(static_cast<char>(0xA0)));  // a byte of a UTF-8 no-break space
}

TEST(TextTest, TrimRemovesBlanksAtBothEndsAndTrimRightOnlyAtTheEnd) {
  EXPECT_EQ(Trim(" \t\r\v\f a b \f\v\r\t "), "a b");
  EXPECT_EQ(TrimRight("  a b \r"), "  a b");
  EXPECT_EQ(Trim("\n a \n"), "\n a \n");  // LF ends lines before anything is trimmed
  EXPECT_EQ(Trim(" \t "), "");
  EXPECT_EQ(Trim(""), "");
}

TEST(TextTest, DecodeUtf8AcceptsOnlyWellFormedSequences) {
  uint32_t cp = 0;
  EXPECT_EQ(DecodeUtf8("A", 0, &cp), 1u);
  EXPECT_EQ(cp, 0x41u);
  EXPECT_EQ(DecodeUtf8("\xC2\xB2", 0, &cp), 2u);  // ²
  EXPECT_EQ(cp, 0xB2u);
  EXPECT_EQ(DecodeUtf8("\xE2\x80\xA6", 0, &cp), 3u);  // …
  EXPECT_EQ(cp, 0x2026u);
  EXPECT_EQ(DecodeUtf8("\xF0\x9F\x98\x80", 0, &cp), 4u);  // U+1F600
  EXPECT_EQ(cp, 0x1F600u);
  EXPECT_EQ(DecodeUtf8("\xB2", 0, &cp), 0u);                            // a lone continuation byte
  EXPECT_EQ(DecodeUtf8("\xE2\x80", 0, &cp), 0u);                        // cut short
  EXPECT_EQ(DecodeUtf8("\xC0\xAF", 0, &cp), 0u);                        // an overlong '/'
  EXPECT_EQ(DecodeUtf8("\xED\xA0\x80", 0, &cp), 0u);                    // a surrogate
  EXPECT_EQ(DecodeUtf8("\xF4\x90\x80\x80", 0, &cp), 0u);                // above U+10FFFF
  EXPECT_EQ(DecodeUtf8(std::string_view("a\xC3\xA9", 3), 1, &cp), 2u);  // é in the middle
  EXPECT_EQ(cp, 0xE9u);
}

TEST(TextTest, PrintableKeepsWellFormedUtf8AsItIs) {
  const std::string text = "Beschleunigung m/s² — 加速度 😀";
  EXPECT_EQ(Printable(text), text);
}

TEST(TextTest, PrintableEscapesBytesThatAreNotUtf8) {
  EXPECT_EQ(Printable("g\xB2/Hz"), "g\\xB2/Hz");     // Latin-1 ²
  EXPECT_EQ(Printable("a\xE2\x80"), "a\\xE2\\x80");  // a sequence cut short
  EXPECT_EQ(Printable("\xC0\xAF"), "\\xC0\\xAF");    // overlong
  EXPECT_EQ(Printable("\xFF\xFE"), "\\xFF\\xFE");
}

TEST(TextTest, PrintableEscapesControlCharacters) {
  EXPECT_EQ(Printable(std::string("a\0b", 3)), "a\\x00b");
  EXPECT_EQ(Printable("tab\there\nnext\r"), "tab\\x09here\\x0Anext\\x0D");
  EXPECT_EQ(Printable("\x1B[31mred"), "\\x1B[31mred");  // a terminal escape sequence
  EXPECT_EQ(Printable("del\x7F"), "del\\x7F");
  EXPECT_EQ(Printable("c1\xC2\x9B"), "c1\\xC2\\x9B");  // U+009B, the C1 control sequence introducer
  EXPECT_EQ(Printable("nbsp\xC2\xA0"), "nbsp\xC2\xA0");  // U+00A0 is no control character
}

TEST(TextTest, PrintableCutsAfterMaxBytesButNeverInsideACharacter) {
  EXPECT_EQ(Printable("abcdef", 3), "abc…");
  EXPECT_EQ(Printable("abc", 3), "abc");
  // "é" starts at byte 2 of 3: it is kept whole, and the text ends there.
  EXPECT_EQ(Printable("ab\xC3\xA9", 3), "ab\xC3\xA9");
  EXPECT_EQ(Printable("ab\xC3\xA9z", 3), "ab\xC3\xA9…");
  EXPECT_EQ(Shown(std::string(61, 'x')), std::string(60, 'x') + "…");
  EXPECT_EQ(Shown(std::string(60, 'x')), std::string(60, 'x'));
}

}  // namespace
}  // namespace metabeam::io::internal
