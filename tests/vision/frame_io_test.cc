// Frame decoding and encoding: every PNG colour type and depth, interlaced PNG, baseline and
// progressive JPEG, binary and plain PGM/PPM, agreement with the OpenCV decoder this replaced,
// truncated, damaged, random and oversized inputs.
#include "vision/frame_io.h"

// <cstdio> first: jpeglib.h uses FILE and size_t without including anything.
#include <cstdio>

#include <jpeglib.h>
#include <png.h>
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/png.h"

namespace posedb::vision {
namespace {

using std::string_literals::operator""s;

// ---- Test encoders --------------------------------------------------------------------------

enum class Interlace { kNone, kAdam7 };

// A PNG to write: `data` holds the rows packed in PNG byte order (16-bit samples big-endian,
// 1-, 2- and 4-bit samples packed most significant first).
struct PngSpec {
  int width = 0;
  int height = 0;
  int colour_type = PNG_COLOR_TYPE_GRAY;
  int bit_depth = 8;
  Interlace interlace = Interlace::kNone;
  std::vector<png_color> palette;
  std::vector<png_byte> transparency;  // tRNS alpha per palette entry
  std::vector<std::uint8_t> data;
};

void AppendBytes(png_structp png, png_bytep data, png_size_t length) {
  static_cast<std::string*>(png_get_io_ptr(png))->append(reinterpret_cast<char*>(data), length);
}

void NoFlush(png_structp) {}

// The setjmp's function holds no object with a destructor, so libpng's longjmp skips none.
bool WritePng(png_structp png, png_infop info, const PngSpec& spec, png_bytepp rows,
              std::string* out) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, out, AppendBytes, NoFlush);
  png_set_IHDR(png, info, spec.width, spec.height, spec.bit_depth, spec.colour_type,
               spec.interlace == Interlace::kAdam7 ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (!spec.palette.empty()) {
    png_set_PLTE(png, info, spec.palette.data(), static_cast<int>(spec.palette.size()));
  }
  if (!spec.transparency.empty()) {
    png_set_tRNS(png, info, spec.transparency.data(), static_cast<int>(spec.transparency.size()),
                 nullptr);
  }
  png_write_info(png, info);
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  return true;
}

std::string PngOf(PngSpec spec) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  const size_t row_bytes = spec.data.size() / static_cast<size_t>(spec.height);
  std::vector<png_bytep> rows;
  for (int v = 0; v < spec.height; ++v) rows.push_back(spec.data.data() + v * row_bytes);
  std::string out;
  const bool written = WritePng(png, info, spec, rows.data(), &out);
  png_destroy_write_struct(&png, &info);
  EXPECT_TRUE(written);
  return out;
}

// A PNG whose header claims width x height, followed by an empty IDAT: no pixel data at all.
bool WriteHeaderOnly(png_structp png, png_infop info, int width, int height, std::string* out) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, out, AppendBytes, NoFlush);
  png_set_IHDR(png, info, width, height, 8, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_write_chunk(png, reinterpret_cast<png_const_bytep>("IDAT"), nullptr, 0);
  return true;
}

std::string PngHeaderOnly(int width, int height) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  std::string out;
  const bool written = WriteHeaderOnly(png, info, width, height, &out);
  png_destroy_write_struct(&png, &info);
  EXPECT_TRUE(written);
  return out;
}

enum class JpegMode { kBaseline, kProgressive };

// `pixels`: width * height * components samples, gray (1) or RGB (3). libjpeg's default error
// handler exits the process, which fails the test loudly: the inputs here are always valid.
std::string JpegOf(int width, int height, int components, const std::vector<std::uint8_t>& pixels,
                   JpegMode mode = JpegMode::kBaseline) {
  jpeg_compress_struct cinfo;
  jpeg_error_mgr errors;
  cinfo.err = jpeg_std_error(&errors);
  jpeg_create_compress(&cinfo);
  unsigned char* buffer = nullptr;
  unsigned long size = 0;
  jpeg_mem_dest(&cinfo, &buffer, &size);
  cinfo.image_width = static_cast<JDIMENSION>(width);
  cinfo.image_height = static_cast<JDIMENSION>(height);
  cinfo.input_components = components;
  cinfo.in_color_space = components == 1 ? JCS_GRAYSCALE : JCS_RGB;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, 95, TRUE);
  if (mode == JpegMode::kProgressive) jpeg_simple_progression(&cinfo);
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = const_cast<std::uint8_t*>(pixels.data()) +
                   static_cast<size_t>(cinfo.next_scanline) * width * components;
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  jpeg_destroy_compress(&cinfo);
  std::string out(reinterpret_cast<char*>(buffer), size);
  std::free(buffer);
  return out;
}

// ---- Pixels ---------------------------------------------------------------------------------

// BT.601 luma of the colours below, rounded: 0.299 R + 0.587 G + 0.114 B.
struct Colour {
  std::uint8_t r, g, b;
  std::uint8_t gray;
};
constexpr Colour kColours[] = {{0, 0, 0, 0},     {255, 255, 255, 255}, {255, 0, 0, 76},
                               {0, 255, 0, 150}, {0, 0, 255, 29},      {100, 150, 200, 141},
                               {10, 20, 30, 18}, {200, 100, 50, 124}};
constexpr int kColourCount = sizeof(kColours) / sizeof(kColours[0]);

// A 13 x 7 pattern of every gray level class (odd sizes catch stride mistakes).
constexpr int kWidth = 13;
constexpr int kHeight = 7;
std::uint8_t GrayAt(int u, int v) { return static_cast<std::uint8_t>((u * 19 + v * 37) % 256); }
const Colour& ColourAt(int u, int v) { return kColours[(u + 2 * v) % kColourCount]; }

std::vector<std::uint8_t> GrayPattern() {
  std::vector<std::uint8_t> out;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) out.push_back(GrayAt(u, v));
  }
  return out;
}

std::vector<std::uint8_t> ColourGrays() {
  std::vector<std::uint8_t> out;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) out.push_back(ColourAt(u, v).gray);
  }
  return out;
}

enum class Content { kGray, kColour };
enum class Alpha { kNone, kRamp };

// The pattern's samples in PNG byte order, 8-bit or 16-bit (v * 257, i.e. the byte twice), with
// an alpha ramp that must not change the gray.
std::vector<std::uint8_t> Rows(int bytes_per_sample, Content content, Alpha alpha) {
  std::vector<std::uint8_t> out;
  auto put = [&](std::uint8_t value) {
    out.insert(out.end(), static_cast<size_t>(bytes_per_sample), value);
  };
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      if (content == Content::kColour) {
        put(ColourAt(u, v).r);
        put(ColourAt(u, v).g);
        put(ColourAt(u, v).b);
      } else {
        put(GrayAt(u, v));
      }
      if (alpha == Alpha::kRamp) put(static_cast<std::uint8_t>(u * 20));
    }
  }
  return out;
}

PngSpec Spec(int colour_type, int bit_depth, std::vector<std::uint8_t> data) {
  PngSpec spec;
  spec.width = kWidth;
  spec.height = kHeight;
  spec.colour_type = colour_type;
  spec.bit_depth = bit_depth;
  spec.data = std::move(data);
  return spec;
}

// The pattern in a palette of kColours, one index byte per pixel, with a tRNS chunk.
PngSpec PaletteSpec() {
  std::vector<std::uint8_t> indices;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) indices.push_back(static_cast<std::uint8_t>((u + 2 * v) % 8));
  }
  PngSpec spec = Spec(PNG_COLOR_TYPE_PALETTE, 8, indices);
  for (const Colour& c : kColours) spec.palette.push_back({c.r, c.g, c.b});
  spec.transparency = {0, 40, 80, 120, 160, 200, 240, 255};
  return spec;
}

// 1 bit per pixel, most significant first: a checkerboard of 0 and 255.
PngSpec OneBitSpec() {
  std::vector<std::uint8_t> data;
  for (int v = 0; v < kHeight; ++v) {
    std::uint8_t bytes[2] = {0, 0};
    for (int u = 0; u < kWidth; ++u) {
      if ((u + v) % 2 == 1) bytes[u / 8] |= static_cast<std::uint8_t>(0x80 >> (u % 8));
    }
    data.insert(data.end(), bytes, bytes + 2);
  }
  return Spec(PNG_COLOR_TYPE_GRAY, 1, data);
}

std::vector<std::uint8_t> Checkerboard() {
  std::vector<std::uint8_t> out;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) out.push_back((u + v) % 2 == 1 ? 255 : 0);
  }
  return out;
}

int MaxDifference(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  EXPECT_EQ(a.size(), b.size());
  int worst = 0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

// The decoder frame_io.cc used before: OpenCV's imdecode, cvtColor and convertTo.
std::vector<std::uint8_t> OpenCvGray(const std::string& bytes) {
  const cv::Mat raw(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
  cv::Mat decoded = cv::imdecode(raw, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  if (decoded.channels() == 3) cv::cvtColor(decoded, decoded, cv::COLOR_BGR2GRAY);
  if (decoded.channels() == 4) cv::cvtColor(decoded, decoded, cv::COLOR_BGRA2GRAY);
  if (decoded.depth() == CV_16U) decoded.convertTo(decoded, CV_8U, 1.0 / 257.0);
  return std::vector<std::uint8_t>(decoded.datastart, decoded.dataend);
}

long PeakMemoryKb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

// ---- PNG ------------------------------------------------------------------------------------

struct PngCase {
  const char* name;
  PngSpec spec;
  std::vector<std::uint8_t> gray;  // the expected DecodeFrame pixels
};

std::vector<PngCase> PngCases() {
  PngSpec interlaced_gray = Spec(PNG_COLOR_TYPE_GRAY, 8, Rows(1, Content::kGray, Alpha::kNone));
  interlaced_gray.interlace = Interlace::kAdam7;
  PngSpec interlaced_rgb = Spec(PNG_COLOR_TYPE_RGB, 16, Rows(2, Content::kColour, Alpha::kNone));
  interlaced_rgb.interlace = Interlace::kAdam7;
  return {
      {"gray 8", Spec(PNG_COLOR_TYPE_GRAY, 8, Rows(1, Content::kGray, Alpha::kNone)),
       GrayPattern()},
      {"gray 16", Spec(PNG_COLOR_TYPE_GRAY, 16, Rows(2, Content::kGray, Alpha::kNone)),
       GrayPattern()},
      {"gray 1", OneBitSpec(), Checkerboard()},
      {"gray+alpha 8", Spec(PNG_COLOR_TYPE_GRAY_ALPHA, 8, Rows(1, Content::kGray, Alpha::kRamp)),
       GrayPattern()},
      {"gray+alpha 16", Spec(PNG_COLOR_TYPE_GRAY_ALPHA, 16, Rows(2, Content::kGray, Alpha::kRamp)),
       GrayPattern()},
      {"rgb 8", Spec(PNG_COLOR_TYPE_RGB, 8, Rows(1, Content::kColour, Alpha::kNone)),
       ColourGrays()},
      {"rgb 16", Spec(PNG_COLOR_TYPE_RGB, 16, Rows(2, Content::kColour, Alpha::kNone)),
       ColourGrays()},
      {"rgba 8", Spec(PNG_COLOR_TYPE_RGBA, 8, Rows(1, Content::kColour, Alpha::kRamp)),
       ColourGrays()},
      {"rgba 16", Spec(PNG_COLOR_TYPE_RGBA, 16, Rows(2, Content::kColour, Alpha::kRamp)),
       ColourGrays()},
      {"palette 8 + tRNS", PaletteSpec(), ColourGrays()},
      {"interlaced gray 8", interlaced_gray, GrayPattern()},
      {"interlaced rgb 16", interlaced_rgb, ColourGrays()},
  };
}

TEST(FrameIoTest, EveryPngColourTypeDecodesToKnownGray) {
  for (const PngCase& c : PngCases()) {
    SCOPED_TRACE(c.name);
    const auto decoded = DecodeFrame(PngOf(c.spec));
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    EXPECT_EQ(decoded->width, kWidth);
    EXPECT_EQ(decoded->height, kHeight);
    EXPECT_EQ(decoded->pixels, c.gray);
  }
}

TEST(FrameIoTest, PngDecodesExactlyAsTheOpenCvDecoderItReplaced) {
  for (const PngCase& c : PngCases()) {
    SCOPED_TRACE(c.name);
    const std::string png = PngOf(c.spec);
    const auto decoded = DecodeFrame(png);
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    EXPECT_EQ(decoded->pixels, OpenCvGray(png));
  }
}

TEST(FrameIoTest, SixteenBitGrayPngKeepsItsSamplesAndRoundsTo8Bits) {
  // v / 257 rounds down below 128.5 / 257 of a level and up from there.
  const std::vector<std::uint16_t> values = {0, 128, 129, 25828, 25829, 65534, 65535, 1000};
  const std::vector<std::uint8_t> gray8 = {0, 0, 1, 100, 101, 255, 255, 4};
  PngSpec spec;
  spec.width = static_cast<int>(values.size());
  spec.height = 1;
  spec.bit_depth = 16;
  for (const std::uint16_t v : values) {
    spec.data.push_back(static_cast<std::uint8_t>(v >> 8));
    spec.data.push_back(static_cast<std::uint8_t>(v & 0xFF));
  }
  const std::string png = PngOf(spec);
  const auto wide = DecodeGray16(png);
  ASSERT_TRUE(wide.ok()) << wide.status();
  EXPECT_EQ(wide->width, 8);
  EXPECT_EQ(wide->pixels, values);
  const auto narrow = DecodeFrame(png);
  ASSERT_TRUE(narrow.ok()) << narrow.status();
  EXPECT_EQ(narrow->pixels, gray8);
}

TEST(FrameIoTest, DecodeGray16WidensAn8BitPngWithoutScaling) {
  const auto wide =
      DecodeGray16(PngOf(Spec(PNG_COLOR_TYPE_GRAY, 8, Rows(1, Content::kGray, Alpha::kNone))));
  ASSERT_TRUE(wide.ok()) << wide.status();
  const std::vector<std::uint8_t> pattern = GrayPattern();
  EXPECT_EQ(wide->pixels, std::vector<std::uint16_t>(pattern.begin(), pattern.end()));
}

TEST(FrameIoTest, EncodePngRoundTripsExactlyIncludingAStridedView) {
  GrayImage image(300, 200);
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) image.at(u, v) = static_cast<std::uint8_t>(u * v % 251);
  }
  const auto png = core::EncodePng(image);
  ASSERT_TRUE(png.ok()) << png.status();
  const auto decoded = DecodeFrame(*png);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->pixels, image.pixels);

  // A 100 x 50 window at (7, 9): rows `stride` = 300 bytes apart.
  const GrayView window(image.pixels.data() + 9 * 300 + 7, 100, 50, 300);
  const auto window_png = core::EncodePng(window);
  ASSERT_TRUE(window_png.ok()) << window_png.status();
  const auto window_decoded = DecodeFrame(*window_png);
  ASSERT_TRUE(window_decoded.ok()) << window_decoded.status();
  EXPECT_EQ(window_decoded->pixels, CopyOf(window).pixels);

  EXPECT_EQ(core::EncodePng(GrayView()).status().reason(), "bad_image");
}

// ---- JPEG -----------------------------------------------------------------------------------

// A smooth 64 x 48 gradient: at quality 95 the quantisation steps of the low frequencies that
// carry a gradient are 1 to 2 levels (the standard tables scaled by 0.1), so every decoded pixel
// lies within 3 levels of the source; the RGB -> YCbCr rounding adds at most 1 more in colour.
constexpr int kJpegWidth = 64;
constexpr int kJpegHeight = 48;
std::uint8_t GradientAt(int u, int v) { return static_cast<std::uint8_t>(40 + 2 * u + v); }

TEST(FrameIoTest, GrayJpegDecodesWithin3Levels) {
  std::vector<std::uint8_t> gray;
  for (int v = 0; v < kJpegHeight; ++v) {
    for (int u = 0; u < kJpegWidth; ++u) gray.push_back(GradientAt(u, v));
  }
  for (const JpegMode mode : {JpegMode::kBaseline, JpegMode::kProgressive}) {
    const auto decoded = DecodeFrame(JpegOf(kJpegWidth, kJpegHeight, 1, gray, mode));
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    EXPECT_EQ(decoded->width, kJpegWidth);
    EXPECT_EQ(decoded->height, kJpegHeight);
    EXPECT_LE(MaxDifference(decoded->pixels, gray), 3);
  }
}

TEST(FrameIoTest, ColourJpegDecodesToBt601GrayWithin3Levels) {
  std::vector<std::uint8_t> rgb;
  std::vector<std::uint8_t> gray;
  for (int v = 0; v < kJpegHeight; ++v) {
    for (int u = 0; u < kJpegWidth; ++u) {
      const int r = 30 + 3 * u;
      const int g = 60 + 2 * v;
      const int b = 200 - u - v;
      rgb.insert(rgb.end(), {static_cast<std::uint8_t>(r), static_cast<std::uint8_t>(g),
                             static_cast<std::uint8_t>(b)});
      gray.push_back(static_cast<std::uint8_t>(std::lround(0.299 * r + 0.587 * g + 0.114 * b)));
    }
  }
  const std::string jpeg = JpegOf(kJpegWidth, kJpegHeight, 3, rgb);
  const auto decoded = DecodeFrame(jpeg);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_LE(MaxDifference(decoded->pixels, gray), 3);
  // The old decoder went through RGB and back; taking Y directly differs by rounding only.
  EXPECT_LE(MaxDifference(decoded->pixels, OpenCvGray(jpeg)), 1);
}

// ---- PGM / PPM ------------------------------------------------------------------------------

std::string Big16(std::initializer_list<int> values) {
  std::string out;
  for (const int v : values) {
    out.push_back(static_cast<char>(v >> 8));
    out.push_back(static_cast<char>(v & 0xFF));
  }
  return out;
}

struct PnmCase {
  const char* name;
  std::string bytes;
  int width;
  std::vector<std::uint8_t> gray;     // DecodeFrame
  std::vector<std::uint16_t> gray16;  // DecodeGray16: samples as stored
};

TEST(FrameIoTest, PgmAndPpmDecodeToKnownGray) {
  const PnmCase cases[] = {
      {"P5 8-bit",
       "P5\n3 2\n255\n\x00\x10\x80\xC0\xFE\xFF"s,
       3,
       {0, 16, 128, 192, 254, 255},
       {0, 16, 128, 192, 254, 255}},
      {"P5 comments",
       std::string("P5 # a camera\n# frame\n3 # wide\n2\n255\t") + "\x01\x02\x03\x04\x05\x06",
       3,
       {1, 2, 3, 4, 5, 6},
       {1, 2, 3, 4, 5, 6}},
      {"P5 maxval 15", std::string("P5 2 1 15\n") + "\x0F\x05", 2, {255, 85}, {15, 5}},
      {"P5 16-bit",
       "P5\n3 1\n65535\n" + Big16({0, 25829, 65535}),
       3,
       {0, 101, 255},
       {0, 25829, 65535}},
      {"P5 12-bit", "P5\n2 1\n4095\n" + Big16({4095, 2048}), 2, {255, 128}, {4095, 2048}},
      {"P2 8-bit",
       "P2\n# plain\n3 2\n255\n0 16 128\n192  254\t255\n",
       3,
       {0, 16, 128, 192, 254, 255},
       {0, 16, 128, 192, 254, 255}},
      {"P2 16-bit", "P2 2 1 65535 25828 65535", 2, {100, 255}, {25828, 65535}},
      {"P6", "P6\n2 1\n255\n\xFF\x00\x00\x64\x96\xC8"s, 2, {76, 141}, {76, 141}},
      {"P6 16-bit", "P6 1 1 65535\n" + Big16({25700, 38550, 51400}), 1, {141}, {36172}},
      {"P3", "P3\n2 1\n255\n0 255 0   0 0 255\n", 2, {150, 29}, {150, 29}},
  };
  for (const PnmCase& c : cases) {
    SCOPED_TRACE(c.name);
    const auto decoded = DecodeFrame(c.bytes);
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    EXPECT_EQ(decoded->width, c.width);
    EXPECT_EQ(decoded->height, static_cast<int>(c.gray.size()) / c.width);
    EXPECT_EQ(decoded->pixels, c.gray);
    const auto wide = DecodeGray16(c.bytes);
    ASSERT_TRUE(wide.ok()) << wide.status();
    EXPECT_EQ(wide->pixels, c.gray16);
  }
}

TEST(FrameIoTest, MalformedPgmAndPpmAreUndecodable) {
  const std::string cases[] = {
      "P5",
      "P5\n",
      "P53 2 255\n......",
      std::string("P5\n3 2\n255\n") + "12345",    // a byte short
      std::string("P5\n3 2\n255\n") + "1234567",  // a byte over
      "P5\n3 2\n255",                             // no whitespace before the raster
      "P5\n3 2\n0\n......",
      "P5\n3 2\n65536\n......",
      "P5\n-3 2\n255\n......",
      "P5\n3x 2\n255\n......",
      "P5\n3 2.0\n255\n......",
      "P5\n0 2\n255\n",
      "P5\n99999999999 2\n255\n......",
      std::string("P5\n2 1\n100\n") + "\x10\xC8",  // 200 > maxval
      "P5\n2 1\n65535\n" + Big16({70, 1}).substr(0, 3),
      "P2\n2 1\n255\n1 256\n",
      "P2\n2 1\n255\n1\n",
      "P2\n2 1\n255\n1 2 3\n",
      "P2\n2 1\n255\n1 # no comments in the raster\n 2\n",
      "P2\n2 1\n255\n1 2x\n",
      "P3\n1 1\n255\n1 2\n",
      "P6\n1 1\n255\n\x01\x02",
      "P7\n1 1\n255\n\x01",
  };
  for (const std::string& bytes : cases) {
    SCOPED_TRACE(bytes);
    EXPECT_EQ(DecodeFrame(bytes).status().reason(), "undecodable_frame");
    EXPECT_EQ(DecodeGray16(bytes).status().reason(), "undecodable_frame");
  }
}

// ---- Damaged, random and oversized input ----------------------------------------------------

TEST(FrameIoTest, EveryTruncatedPngOrJpegIsUndecodable) {
  const std::string png = PngOf(PaletteSpec());
  std::vector<std::uint8_t> gray;
  for (int v = 0; v < 16; ++v) {
    for (int u = 0; u < 24; ++u) gray.push_back(GradientAt(u, v));
  }
  const std::string jpegs[] = {JpegOf(24, 16, 1, gray),
                               JpegOf(24, 16, 1, gray, JpegMode::kProgressive)};
  for (const std::string& file : {png, jpegs[0], jpegs[1]}) {
    ASSERT_TRUE(DecodeFrame(file).ok());
    for (size_t length = 0; length < file.size(); ++length) {
      SCOPED_TRACE(length);
      const std::string prefix = file.substr(0, length);
      EXPECT_EQ(DecodeFrame(prefix).status().reason(), "undecodable_frame");
      EXPECT_EQ(DecodeGray16(prefix).status().reason(), "undecodable_frame");
    }
  }
}

TEST(FrameIoTest, AnyFlippedBytePngDecodesOrIsUndecodable) {
  // Every chunk carries a CRC, so a flipped byte is refused, never decoded to other pixels.
  const std::string png =
      PngOf(Spec(PNG_COLOR_TYPE_RGB, 8, Rows(1, Content::kColour, Alpha::kNone)));
  for (size_t at = 0; at < png.size(); ++at) {
    SCOPED_TRACE(at);
    std::string damaged = png;
    damaged[at] = static_cast<char>(damaged[at] ^ 0x5A);
    const auto decoded = DecodeFrame(damaged);
    if (decoded.ok()) {
      EXPECT_EQ(decoded->pixels, ColourGrays());
    } else {
      EXPECT_EQ(decoded.status().reason(), "undecodable_frame");
    }
  }
}

TEST(FrameIoTest, RandomBytesAreUndecodableWhateverTheirMagic) {
  std::mt19937 rng(7);
  const std::string magics[] = {"", "\x89PNG\r\n\x1A\n", "\xFF\xD8\xFF", "P5\n", "P3 "};
  for (const std::string& magic : magics) {
    for (int trial = 0; trial < 200; ++trial) {
      std::string bytes = magic;
      const int length = static_cast<int>(rng() % 512);
      for (int i = 0; i < length; ++i) bytes.push_back(static_cast<char>(rng()));
      SCOPED_TRACE(trial);
      EXPECT_EQ(DecodeFrame(bytes).status().reason(), "undecodable_frame");
    }
  }
  const auto empty = DecodeFrame("");
  EXPECT_EQ(empty.status().reason(), "undecodable_frame");
  EXPECT_EQ(DecodeFrame("GIF89a....").status().message(),
            "the frame is not a PNG, JPEG or PGM/PPM image");
}

// A decoder that allocated before checking would touch 400 MB (20000 x 20000 8-bit samples).
constexpr long kAllocationSignKb = 64 * 1024;

TEST(FrameIoTest, OversizedHeadersAreRefusedBeforeAllocating) {
  std::vector<std::uint8_t> gray(16 * 16, 128);
  std::string jpeg = JpegOf(16, 16, 1, gray);
  // SOF0 (FF C0): length (2 bytes), precision (1), then height and width (2 bytes each).
  const size_t sof = jpeg.find("\xFF\xC0");
  ASSERT_NE(sof, std::string::npos);
  jpeg.replace(sof + 5, 4, "\x4E\x20\x4E\x20");  // 20000 x 20000
  const std::string cases[] = {
      PngHeaderOnly(20000, 20000), PngHeaderOnly(100, 20000), PngHeaderOnly(16384, 8192), jpeg,
      "P5\n20000 20000\n255\n",    "P2 20000 1 255 0",        "P6\n16385 16\n65535\n"};
  const long before_kb = PeakMemoryKb();
  for (const std::string& bytes : cases) {
    const auto decoded = DecodeFrame(bytes);
    EXPECT_EQ(decoded.status().reason(), "frame_dimensions") << decoded.status();
    EXPECT_EQ(DecodeGray16(bytes).status().reason(), "frame_dimensions");
  }
  EXPECT_LT(PeakMemoryKb() - before_kb, kAllocationSignKb);
}

}  // namespace
}  // namespace posedb::vision
