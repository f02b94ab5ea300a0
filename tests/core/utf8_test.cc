#include "core/utf8.h"

#include <string>

#include <gtest/gtest.h>

namespace posedb::core {
namespace {

TEST(Utf8PrefixTest, ShortTextIsKeptWhole) {
  EXPECT_EQ(Utf8Prefix("abc", 3), "abc");
  EXPECT_EQ(Utf8Prefix("abc", 10), "abc");
  EXPECT_EQ(Utf8Prefix("", 0), "");
}

TEST(Utf8PrefixTest, ACutThroughACharacterMovesBeforeIt) {
  // "é" is 2 bytes, "€" 3, "𝄞" 4; a cut at every byte of each.
  for (const std::string character : {"\xC3\xA9", "\xE2\x82\xAC", "\xF0\x9D\x84\x9E"}) {
    const std::string text = "ab" + character + "cd";
    for (std::size_t cut = 2; cut < 2 + character.size(); ++cut) {
      EXPECT_EQ(Utf8Prefix(text, cut), "ab") << character << " cut at " << cut;
    }
    EXPECT_EQ(Utf8Prefix(text, 2 + character.size()), "ab" + character);
    EXPECT_EQ(Utf8Prefix(text, 3 + character.size()), "ab" + character + "c");
  }
}

TEST(Utf8PrefixTest, EveryCutOfValidTextIsValid) {
  const std::string text = "Größe \xE2\x80\x9C\xF0\x9F\x94\xA9\xE2\x80\x9D 日本語 ok";
  ASSERT_TRUE(IsValidUtf8(text));
  for (std::size_t cut = 0; cut <= text.size() + 1; ++cut) {
    const std::string_view prefix = Utf8Prefix(text, cut);
    EXPECT_TRUE(IsValidUtf8(prefix)) << "cut at " << cut;
    EXPECT_LE(prefix.size(), cut);
    EXPECT_GE(prefix.size() + 3, std::min(cut, text.size()));  // loses at most 3 bytes
  }
}

TEST(Utf8PrefixTest, BytesThatAreNotUtf8AreCutWhereAsked) {
  EXPECT_EQ(Utf8Prefix("a\x80\x80\x80\x80z", 3), "a\x80\x80");
  EXPECT_EQ(Utf8Prefix("ab\xFF\xFEz", 3), "ab\xFF");
  // The 2-byte character before the stray continuation bytes is whole: nothing moves.
  EXPECT_EQ(Utf8Prefix("\xC3\xA9\x80\x80z", 3), "\xC3\xA9\x80");
}

TEST(IsValidUtf8Test, AcceptsUtf8AndRejectsTheRest) {
  EXPECT_TRUE(IsValidUtf8(""));
  EXPECT_TRUE(IsValidUtf8("plain ASCII \"quotes\" \\ and \t tabs"));
  EXPECT_TRUE(IsValidUtf8("\xC3\xA9\xE2\x82\xAC\xF0\x9D\x84\x9E\xF4\x8F\xBF\xBF"));
  EXPECT_FALSE(IsValidUtf8("\xC3"));              // cut short
  EXPECT_FALSE(IsValidUtf8("ab\xE2\x82"));        // cut short
  EXPECT_FALSE(IsValidUtf8("\x80"));              // a lone continuation byte
  EXPECT_FALSE(IsValidUtf8("\xC0\xAF"));          // overlong "/"
  EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));      // a surrogate
  EXPECT_FALSE(IsValidUtf8("\xF4\x90\x80\x80"));  // above U+10FFFF
  EXPECT_FALSE(IsValidUtf8("\xFF"));
}

}  // namespace
}  // namespace posedb::core
