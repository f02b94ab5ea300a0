// PNG bytes decode back to the same pixels (by OpenCV's decoder and by DecodePng), 16-bit
// included, deterministically; strided views, damaged bytes and the size check before
// allocation.
#include "core/png.h"

#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace posedb::core {
namespace {

cv::Mat OpenCvDecode(const std::string& png) {
  const std::vector<unsigned char> bytes(png.begin(), png.end());
  return cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
}

Status AnySize(std::uint32_t, std::uint32_t) { return OkStatus(); }

GrayImage Pattern(int width, int height) {
  GrayImage image(width, height);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) image.at(u, v) = static_cast<std::uint8_t>(u * v % 251 + u);
  }
  return image;
}

TEST(PngTest, GrayRoundTrips) {
  GrayImage image(7, 5);
  for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = static_cast<uint8_t>(i * 7);
  const auto png = EncodePng(image);
  ASSERT_TRUE(png.ok()) << png.status();
  EXPECT_TRUE(IsPng(*png));
  const cv::Mat mat = OpenCvDecode(*png);
  ASSERT_EQ(mat.type(), CV_8UC1);
  ASSERT_EQ(mat.cols, 7);
  ASSERT_EQ(mat.rows, 5);
  for (int v = 0; v < 5; ++v) {
    for (int u = 0; u < 7; ++u) EXPECT_EQ(mat.at<uint8_t>(v, u), image.at(u, v));
  }
  const auto decoded = DecodePng(*png, AnySize);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->width, 7);
  EXPECT_EQ(decoded->height, 5);
  EXPECT_EQ(decoded->channels, 1);
  EXPECT_EQ(decoded->bit_depth, 8);
  EXPECT_EQ(decoded->u8, image.pixels);
  EXPECT_TRUE(decoded->u16.empty());
}

TEST(PngTest, SixteenBitSamplesArePreserved) {
  Gray16Image image(4, 3);
  const uint16_t values[] = {0, 1, 255, 256, 1000, 4095, 40000, 65535, 12345, 2, 3, 54321};
  for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = values[i];
  const auto png = EncodePng(image);
  ASSERT_TRUE(png.ok()) << png.status();
  const cv::Mat mat = OpenCvDecode(*png);
  ASSERT_EQ(mat.type(), CV_16UC1);
  for (int v = 0; v < 3; ++v) {
    for (int u = 0; u < 4; ++u) EXPECT_EQ(mat.at<uint16_t>(v, u), image.at(u, v));
  }
  const auto decoded = DecodePng(*png, AnySize);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->bit_depth, 16);
  EXPECT_EQ(decoded->u16, image.pixels);
  EXPECT_TRUE(decoded->u8.empty());
}

TEST(PngTest, RgbKeepsItsChannelOrder) {
  RgbImage image(2, 1);
  image.at(0, 0, 0) = 255;  // red
  image.at(1, 0, 2) = 200;  // blue
  const auto png = EncodePng(image);
  ASSERT_TRUE(png.ok()) << png.status();
  const cv::Mat bgr = OpenCvDecode(*png);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 1), cv::Vec3b(200, 0, 0));
  const auto decoded = DecodePng(*png, AnySize);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->channels, 3);
  EXPECT_EQ(decoded->u8, image.pixels);
}

TEST(PngTest, SameImageGivesSameBytes) {
  Gray16Image image(64, 64);
  for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = static_cast<uint16_t>(i * 37);
  const auto a = EncodePng(image), b = EncodePng(image);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*a, *b);
}

TEST(PngTest, AViewOfAWholeImageGivesTheImagesBytes) {
  const GrayImage image = Pattern(300, 200);
  const auto from_image = EncodePng(image);
  const auto from_view = EncodePng(GrayView(image));
  ASSERT_TRUE(from_image.ok() && from_view.ok());
  EXPECT_EQ(*from_image, *from_view);
}

TEST(PngTest, AStridedViewEncodesItsWindowOnly) {
  const GrayImage image = Pattern(300, 200);
  // A 100 x 50 window at (7, 9): rows 300 bytes apart.
  const GrayView window(image.pixels.data() + 9 * 300 + 7, 100, 50, 300);
  GrayImage copy(100, 50);
  for (int v = 0; v < 50; ++v) {
    for (int u = 0; u < 100; ++u) copy.at(u, v) = window.at(u, v);
  }
  const auto from_window = EncodePng(window);
  const auto from_copy = EncodePng(copy);
  ASSERT_TRUE(from_window.ok() && from_copy.ok());
  EXPECT_EQ(*from_window, *from_copy);
}

TEST(PngTest, EmptyOrInconsistentImagesAreRefused) {
  EXPECT_EQ(EncodePng(GrayImage()).status().reason(), "bad_image");
  EXPECT_EQ(EncodePng(GrayView()).status().reason(), "bad_image");
  GrayImage wrong(4, 4);
  wrong.pixels.pop_back();
  const auto result = EncodePng(wrong);
  EXPECT_EQ(result.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(result.status().reason(), "bad_image");
  const std::vector<std::uint8_t> pixels(16);
  EXPECT_EQ(EncodePng(GrayView(pixels.data(), 4, 4, 3)).status().reason(), "bad_image");
}

TEST(PngTest, DamagedOrTruncatedBytesAreUndecodable) {
  const auto png = EncodePng(Pattern(40, 30));
  ASSERT_TRUE(png.ok());
  for (const std::string& bad : {std::string(), std::string("not a png"), png->substr(0, 8),
                                 png->substr(0, 40), png->substr(0, png->size() - 1)}) {
    const auto decoded = DecodePng(bad, AnySize);
    EXPECT_EQ(decoded.status().code(), StatusCode::kInvalidArgument) << bad.size();
    EXPECT_EQ(decoded.status().reason(), "undecodable_png") << bad.size();
  }
  EXPECT_FALSE(IsPng("not a png"));
  EXPECT_FALSE(IsPng(png->substr(0, 7)));
}

TEST(PngTest, TheSizeCheckSeesTheHeaderAndItsErrorEndsTheDecode) {
  const auto png = EncodePng(Pattern(40, 30));
  ASSERT_TRUE(png.ok());
  std::uint32_t seen_width = 0, seen_height = 0;
  const auto decoded = DecodePng(*png, [&](std::uint32_t width, std::uint32_t height) {
    seen_width = width;
    seen_height = height;
    return InvalidArgumentError("too_big", "refused on the header");
  });
  EXPECT_EQ(seen_width, 40u);
  EXPECT_EQ(seen_height, 30u);
  EXPECT_EQ(decoded.status(), InvalidArgumentError("too_big", "refused on the header"));
}

}  // namespace
}  // namespace posedb::core
