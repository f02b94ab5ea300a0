// DecodePng's libdeflate path for plain PNGs (8 bits, not interlaced, no palette): every
// colour type with every filter libpng writes, streams split over many IDAT chunks, and the
// files it must hand to libpng (a bad filter type, a short or long stream, chunks out of
// order), whose errors stay libpng's.
#include <png.h>
#include <zlib.h>

#include <algorithm>
#include <csetjmp>
#include <cstdint>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/png.h"

namespace posedb::core {
namespace {

Status AnySize(std::uint32_t, std::uint32_t) { return OkStatus(); }

// An image to write with libpng: `channels` 1 (gray), 2 (gray + alpha), 3 (RGB), 4 (RGBA).
struct Plain {
  int width = 0;
  int height = 0;
  int channels = 1;
  std::vector<std::uint8_t> samples;
};

// Camera-like rows: a ramp with noise, so that every filter has something to predict.
Plain NoisyImage(int width, int height, int channels, std::uint32_t seed) {
  Plain image{width, height, channels, {}};
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 3);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      for (int c = 0; c < channels; ++c) {
        const double level = 60 + 120.0 * u / width + 20 * c + noise(rng);
        image.samples.push_back(static_cast<std::uint8_t>(std::clamp(level, 0.0, 255.0)));
      }
    }
  }
  return image;
}

void AppendBytes(png_structp png, png_bytep data, png_size_t length) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<char*>(data), length);
}

void NoFlush(png_structp) {}

int ColourType(int channels) {
  switch (channels) {
    case 1:
      return PNG_COLOR_TYPE_GRAY;
    case 2:
      return PNG_COLOR_TYPE_GRAY_ALPHA;
    case 3:
      return PNG_COLOR_TYPE_RGB;
    default:
      return PNG_COLOR_TYPE_RGB_ALPHA;
  }
}

// The setjmp's function holds no object with a destructor, so libpng's longjmp skips none.
bool WritePng(png_structp png, png_infop info, const Plain& image, int filters, png_bytepp rows,
              std::string* out) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, out, AppendBytes, NoFlush);
  png_set_IHDR(png, info, image.width, image.height, 8, ColourType(image.channels),
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, filters);
  // Small IDAT chunks: the stream is split over many of them, as cameras write it.
  png_set_compression_buffer_size(png, 256);
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  return true;
}

// The image's PNG with only `filters` (PNG_FILTER_NONE, ... or PNG_ALL_FILTERS) allowed.
std::string PngOf(Plain image, int filters) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  std::vector<png_bytep> rows;
  for (int v = 0; v < image.height; ++v) {
    rows.push_back(image.samples.data() + static_cast<size_t>(v) * image.width * image.channels);
  }
  std::string out;
  const bool written = WritePng(png, info, image, filters, rows.data(), &out);
  png_destroy_write_struct(&png, &info);
  EXPECT_TRUE(written);
  return out;
}

// The samples without alpha: what DecodePng returns.
std::vector<std::uint8_t> WithoutAlpha(const Plain& image) {
  if (image.channels % 2 != 0) return image.samples;
  std::vector<std::uint8_t> out;
  for (size_t i = 0; i < image.samples.size(); ++i) {
    if (i % image.channels != static_cast<size_t>(image.channels - 1)) {
      out.push_back(image.samples[i]);
    }
  }
  return out;
}

TEST(PngPlainTest, EveryColourTypeAndFilterDecodesToItsSamples) {
  const int filters[] = {PNG_FILTER_NONE, PNG_FILTER_SUB,   PNG_FILTER_UP,
                         PNG_FILTER_AVG,  PNG_FILTER_PAETH, PNG_ALL_FILTERS};
  const int sizes[][2] = {{1, 1}, {1, 7}, {7, 1}, {37, 23}, {200, 61}};
  for (int channels = 1; channels <= 4; ++channels) {
    for (int filter : filters) {
      for (const auto& size : sizes) {
        SCOPED_TRACE(testing::Message() << channels << " channels, filters " << filter << ", "
                                        << size[0] << " x " << size[1]);
        const Plain image = NoisyImage(size[0], size[1], channels, 17);
        const auto decoded = DecodePng(PngOf(image, filter), AnySize);
        ASSERT_TRUE(decoded.ok()) << decoded.status();
        EXPECT_EQ(decoded->width, size[0]);
        EXPECT_EQ(decoded->height, size[1]);
        EXPECT_EQ(decoded->channels, channels <= 2 ? 1 : 3);
        EXPECT_EQ(decoded->bit_depth, 8);
        EXPECT_TRUE(decoded->u16.empty());
        EXPECT_EQ(decoded->u8, WithoutAlpha(image));
      }
    }
  }
}

// ---- Hand-made files ------------------------------------------------------------------------

void Append32(std::string* out, std::uint32_t value) {
  for (int shift = 24; shift >= 0; shift -= 8) out->push_back(static_cast<char>(value >> shift));
}

std::string Chunk(const std::string& type, const std::string& data) {
  std::string out;
  Append32(&out, static_cast<std::uint32_t>(data.size()));
  out += type + data;
  const std::string crc_input = type + data;
  Append32(&out,
           static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(crc_input.data()),
                                            static_cast<uInt>(crc_input.size()))));
  return out;
}

std::string GrayHeader(int width, int height) {
  std::string ihdr;
  Append32(&ihdr, static_cast<std::uint32_t>(width));
  Append32(&ihdr, static_cast<std::uint32_t>(height));
  ihdr += std::string("\x08\x00\x00\x00\x00", 5);
  return Chunk("IHDR", ihdr);
}

std::string Zlib(const std::string& raw) {
  std::string out(compressBound(static_cast<uLong>(raw.size())), '\0');
  uLongf size = out.size();
  compress2(reinterpret_cast<Bytef*>(out.data()), &size, reinterpret_cast<const Bytef*>(raw.data()),
            static_cast<uLong>(raw.size()), 6);
  out.resize(size);
  return out;
}

const std::string kSignature("\x89PNG\r\n\x1A\n", 8);

// A 4 x 2 gray file from its filtered rows (a filter byte and 4 samples each) and chunks put
// between its IDAT chunks (the stream split in two) and before IEND.
std::string GrayFile(const std::string& filtered, const std::string& between = "",
                     const std::string& after = "") {
  const std::string stream = Zlib(filtered);
  const size_t half = stream.size() / 2;
  return kSignature + GrayHeader(4, 2) + Chunk("IDAT", stream.substr(0, half)) + between +
         Chunk("IDAT", stream.substr(half)) + after + Chunk("IEND", "");
}

const std::string kRows("\x00\x01\x02\x03\x04\x01\x0A\x01\x01\x01", 10);  // None, then Sub

TEST(PngPlainTest, HandMadeRowsDecode) {
  for (const std::string& file :
       {GrayFile(kRows), GrayFile(kRows, "", Chunk("tEXt", std::string("a\0b", 3))),
        GrayFile(kRows) + "trailing bytes after IEND"}) {
    const auto decoded = DecodePng(file, AnySize);
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    EXPECT_EQ(decoded->u8, (std::vector<std::uint8_t>{1, 2, 3, 4, 10, 11, 12, 13}));
  }
}

TEST(PngPlainTest, WhatThisPathCannotDecideIsLibpngsError) {
  std::string bad_filter = kRows;
  bad_filter[5] = 5;
  const std::string cases[] = {
      GrayFile(bad_filter),                                  // filter type 5
      GrayFile(kRows.substr(0, 9)),                          // a sample short
      GrayFile(kRows + std::string(5, '\0')),                // a row too many: libpng only warns
      GrayFile(kRows, Chunk("PLTE", std::string(3, '\0'))),  // a critical chunk in the IDATs
      kSignature + GrayHeader(4, 2) + Chunk("IEND", ""),     // no IDAT
  };
  for (size_t i = 0; i < std::size(cases); ++i) {
    SCOPED_TRACE(i);
    const auto decoded = DecodePng(cases[i], AnySize);
    if (i == 2) {
      ASSERT_TRUE(decoded.ok()) << decoded.status();
      EXPECT_EQ(decoded->u8, (std::vector<std::uint8_t>{1, 2, 3, 4, 10, 11, 12, 13}));
      continue;
    }
    EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(decoded.status().reason(), "undecodable_png");
    // libpng's message, as DecodePng words it.
    EXPECT_EQ(decoded.status().message().rfind("the PNG", 0), 0u) << decoded.status().message();
  }
}

}  // namespace
}  // namespace posedb::core
