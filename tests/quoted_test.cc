// SPDX-License-Identifier: MIT
//
// Text quoted for messages (base/text_reader.h): trimmed and cut for lines of text files, escaped for
// bytes that may be anything, with valid UTF-8 shown as it is.
#include <string>

#include <gtest/gtest.h>

#include "base/text_reader.h"

namespace animera {
namespace {

constexpr QuoteStyle kEscaped{.quote = '"', .most = std::string_view::npos, .trim = false, .escape = true};

TEST(Quoted, TrimsAndCutsALineOfText) {
  EXPECT_EQ(Quoted("  ROOT Hips \t\r"), "'ROOT Hips'");
  EXPECT_EQ(Quoted(" \t "), "''");
  EXPECT_EQ(Quoted(std::string(150, 'a')), "'" + std::string(100, 'a') + "...'");
  EXPECT_EQ(Quoted("it's"), "'it's'");  // a line of text is shown as it is
}

TEST(Quoted, EscapesTheQuoteBackslashesAndControlCharacters) {
  EXPECT_EQ(Quoted("say \"hi\"\\\n\r\t\x01\x7f", kEscaped), R"("say \"hi\"\\\n\r\t\x01\x7f")");
  EXPECT_EQ(Quoted(std::string("\0a", 2), kEscaped), R"("\x00a")");
  EXPECT_EQ(Quoted("  kept  ", kEscaped), "\"  kept  \"");
  // The quote given is the one escaped.
  QuoteStyle single = kEscaped;
  single.quote = '\'';
  EXPECT_EQ(Quoted("'\"", single), R"('\'"')");
}

TEST(Quoted, ShowsValidUtf8AndEscapesEveryOtherByte) {
  EXPECT_EQ(Quoted("Hüfte 骨 🦴", kEscaped), "\"Hüfte 骨 🦴\"");
  EXPECT_EQ(Quoted("\xff", kEscaped), R"("\xff")");                  // never UTF-8
  EXPECT_EQ(Quoted("a\xc3", kEscaped), R"("a\xc3")");                // a sequence cut short
  EXPECT_EQ(Quoted("\xc3(", kEscaped), R"("\xc3(")");                // a lead byte without its continuation
  EXPECT_EQ(Quoted("\xc0\xaf", kEscaped), R"("\xc0\xaf")");          // overlong
  EXPECT_EQ(Quoted("\xed\xa0\x80", kEscaped), R"("\xed\xa0\x80")");  // a surrogate
  EXPECT_EQ(Quoted("\xf4\x90\x80\x80", kEscaped), R"("\xf4\x90\x80\x80")");  // past U+10FFFF
}

TEST(Quoted, CutsEscapedBytesByTheirCountBeforeEscaping) {
  QuoteStyle short_style = kEscaped;
  short_style.most = 4;
  EXPECT_EQ(Quoted("ab\ncdef", short_style), R"("ab\nc...")");
  EXPECT_EQ(Quoted("ab\nc", short_style), R"("ab\nc")");
}

TEST(QuotedName, CutsALongNameAtACharacterBoundaryWithAnEllipsis) {
  EXPECT_EQ(QuotedName("Hips"), "'Hips'");
  EXPECT_EQ(QuotedName(std::string(kShownNameBytes, 'a')), "'" + std::string(kShownNameBytes, 'a') + "'");
  EXPECT_EQ(QuotedName(std::string(1 << 20, 'a')), "'" + std::string(kShownNameBytes, 'a') + "...'");
  // 63 ASCII bytes and a two-byte character that would straddle the cut: the character goes whole.
  EXPECT_EQ(QuotedName(std::string(63, 'a') + "\xc3\xbc" + "tail"), "'" + std::string(63, 'a') + "...'");
  // A name is any bytes: control characters and the quote are escaped, as Quoted's escape style does.
  EXPECT_EQ(QuotedName("a'b\n"), R"('a\'b\n')");
}

}  // namespace
}  // namespace animera
