// The byte codec: explicit little-endian bytes of known values, round trips of every number
// type, strings, arrays, and reads past the end failing for good.
#include "core/bytes.h"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace posedb::core {
namespace {

using std::string_literals::operator""s;

TEST(BytesTest, NumbersAreWrittenLittleEndian) {
  ByteWriter w;
  w.Put<std::uint8_t>(0xAB);
  w.Put<std::uint16_t>(0x0102);
  w.Put<std::uint32_t>(0x01020304);
  w.Put<std::int32_t>(-2);
  w.Put<std::uint64_t>(0x0102030405060708);
  w.Put<float>(1.0f);   // 0x3F800000
  w.Put<double>(-2.5);  // 0xC004000000000000
  const std::string expected = "\xAB"s + "\x02\x01"s + "\x04\x03\x02\x01"s + "\xFE\xFF\xFF\xFF"s +
                               "\x08\x07\x06\x05\x04\x03\x02\x01"s + "\0\0\x80\x3F"s +
                               "\0\0\0\0\0\0\x04\xC0"s;
  EXPECT_EQ(w.str(), expected);
}

TEST(BytesTest, ArraysAndStringsAreWrittenLittleEndian) {
  ByteWriter w;
  const std::int32_t values[] = {1, 0x0A0B0C0D};
  w.PutArray(values, 2);
  w.PutString("hi");
  w.PutBytes("PD", 2);
  EXPECT_EQ(w.Take(), "\x01\0\0\0"s + "\x0D\x0C\x0B\x0A"s + "\x02\0\0\0hi"s + "PD"s);
}

TEST(BytesTest, KnownBytesReadBackAsTheirValues) {
  const std::string bytes = "\x04\x03\x02\x01"s + "\0\0\0\0\0\0\x04\xC0"s + "\x02\0\0\0hi"s;
  ByteReader r(bytes);
  std::uint32_t u = 0;
  ASSERT_TRUE(r.Get(&u));
  EXPECT_EQ(u, 0x01020304u);
  EXPECT_EQ(r.Get<double>(), -2.5);
  EXPECT_EQ(r.GetString(), "hi");
  EXPECT_TRUE(r.done());
}

TEST(BytesTest, EveryNumberTypeRoundTrips) {
  ByteWriter w;
  w.Put<std::int8_t>(-128);
  w.Put<std::int16_t>(-12345);
  w.Put<std::uint16_t>(65535);
  w.Put<std::int32_t>(std::numeric_limits<std::int32_t>::min());
  w.Put<std::int64_t>(std::numeric_limits<std::int64_t>::min() + 1);
  w.Put<std::uint64_t>(std::numeric_limits<std::uint64_t>::max());
  w.Put<float>(-0.1f);
  w.Put<double>(std::numeric_limits<double>::denorm_min());
  w.Put<double>(std::numeric_limits<double>::infinity());
  const std::string bytes = w.Take();
  EXPECT_EQ(bytes.size(), 1u + 2 + 2 + 4 + 8 + 8 + 4 + 8 + 8);
  ByteReader r(bytes);
  EXPECT_EQ(r.Get<std::int8_t>(), -128);
  EXPECT_EQ(r.Get<std::int16_t>(), -12345);
  EXPECT_EQ(r.Get<std::uint16_t>(), 65535);
  EXPECT_EQ(r.Get<std::int32_t>(), std::numeric_limits<std::int32_t>::min());
  EXPECT_EQ(r.Get<std::int64_t>(), std::numeric_limits<std::int64_t>::min() + 1);
  EXPECT_EQ(r.Get<std::uint64_t>(), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(r.Get<float>(), -0.1f);
  EXPECT_EQ(r.Get<double>(), std::numeric_limits<double>::denorm_min());
  EXPECT_EQ(r.Get<double>(), std::numeric_limits<double>::infinity());
  EXPECT_TRUE(r.done());
  EXPECT_FALSE(r.failed());
}

TEST(BytesTest, ArraysRoundTrip) {
  const std::vector<double> values = {0.5, -1e300, 3.25};
  ByteWriter w;
  w.PutArray(values.data(), values.size());
  w.PutArray(values.data(), 0);
  std::vector<double> back(3);
  ByteReader r(w.str());
  ASSERT_TRUE(r.GetArray(back.data(), back.size()));
  EXPECT_EQ(back, values);
  EXPECT_TRUE(r.GetArray(back.data(), 0));
  EXPECT_TRUE(r.done());
}

TEST(BytesTest, EmptyStringsRoundTrip) {
  ByteWriter w;
  w.PutString("");
  ByteReader r(w.str());
  std::string text = "x";
  ASSERT_TRUE(r.GetString(&text));
  EXPECT_EQ(text, "");
  EXPECT_TRUE(r.done());
}

TEST(BytesTest, AShortReadFailsForGoodAndLeavesItsOutputAlone) {
  const std::string bytes = "\x01\x02\x03"s;
  ByteReader r(bytes);
  std::uint32_t value = 7;
  EXPECT_FALSE(r.Get(&value));
  EXPECT_EQ(value, 7u);
  EXPECT_TRUE(r.failed());
  // The three bytes are still there, but a failed reader reads nothing more.
  std::uint8_t byte = 9;
  EXPECT_FALSE(r.Get(&byte));
  EXPECT_EQ(byte, 9);
  EXPECT_EQ(r.Get<std::uint16_t>(), 0);
  EXPECT_FALSE(r.done());
}

TEST(BytesTest, StringsLongerThanTheInputOrTheLimitFail) {
  const std::string short_bytes = "\x05\0\0\0abc"s;
  const std::string bytes = "\x05\0\0\0abcde"s;
  ByteReader cut(short_bytes);
  EXPECT_EQ(cut.GetString(), "");
  EXPECT_TRUE(cut.failed());

  ByteReader over(bytes);
  std::string text;
  EXPECT_FALSE(over.GetString(&text, 4));
  EXPECT_TRUE(over.failed());

  ByteReader fits(bytes);
  EXPECT_TRUE(fits.GetString(&text, 5));
  EXPECT_EQ(text, "abcde");
}

TEST(BytesTest, AnArrayLongerThanTheInputFailsWithoutOverflow) {
  const std::string bytes(8, '\0');
  ByteReader r(bytes);
  double value = 1;
  EXPECT_FALSE(r.GetArray(&value, std::numeric_limits<size_t>::max() / 4));
  EXPECT_EQ(value, 1);
  EXPECT_TRUE(r.failed());
}

TEST(BytesTest, RawBytesAreCopiedAsTheyAre) {
  ByteWriter w(16);
  w.PutBytes("\xFF\0\x01", 3);
  EXPECT_EQ(w.size(), 3u);
  char back[3] = {};
  ByteReader r(w.str());
  ASSERT_TRUE(r.GetBytes(back, 3));
  EXPECT_EQ(std::string(back, 3), "\xFF\0\x01"s);
  EXPECT_EQ(r.remaining(), 0u);
  EXPECT_FALSE(r.GetBytes(back, 1));
}

}  // namespace
}  // namespace posedb::core
