// PNG bytes decode back to the same pixels, 16-bit heights included, deterministically.
#include "render/png.h"

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace posedb::render {
namespace {

cv::Mat Decode(const std::string& png) {
  const std::vector<unsigned char> bytes(png.begin(), png.end());
  return cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
}

TEST(PngTest, GrayRoundTrips) {
  GrayImage image(7, 5);
  for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = static_cast<uint8_t>(i * 7);
  const auto png = EncodePng(image);
  ASSERT_TRUE(png.ok());
  EXPECT_EQ(png->substr(1, 3), "PNG");
  const cv::Mat mat = Decode(*png);
  ASSERT_EQ(mat.type(), CV_8UC1);
  ASSERT_EQ(mat.cols, 7);
  ASSERT_EQ(mat.rows, 5);
  for (int v = 0; v < 5; ++v) {
    for (int u = 0; u < 7; ++u) EXPECT_EQ(mat.at<uint8_t>(v, u), image.at(u, v));
  }
}

TEST(PngTest, SixteenBitHeightsArePreserved) {
  HeightImage image(4, 3);
  const uint16_t values[] = {0, 1, 255, 256, 1000, 4095, 40000, 65535, 12345, 2, 3, 54321};
  for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = values[i];
  const auto png = EncodePng(image);
  ASSERT_TRUE(png.ok());
  const cv::Mat mat = Decode(*png);
  ASSERT_EQ(mat.type(), CV_16UC1);
  for (int v = 0; v < 3; ++v) {
    for (int u = 0; u < 4; ++u) EXPECT_EQ(mat.at<uint16_t>(v, u), image.at(u, v));
  }
}

TEST(PngTest, RgbKeepsItsChannelOrder) {
  RgbImage image(2, 1);
  image.at(0, 0, 0) = 255;  // red
  image.at(1, 0, 2) = 200;  // blue
  const auto png = EncodePng(image);
  ASSERT_TRUE(png.ok());
  const cv::Mat bgr = Decode(*png);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 1), cv::Vec3b(200, 0, 0));
}

TEST(PngTest, SameImageGivesSameBytes) {
  HeightImage image(64, 64);
  for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = static_cast<uint16_t>(i * 37);
  const auto a = EncodePng(image), b = EncodePng(image);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*a, *b);
}

TEST(PngTest, EmptyOrInconsistentImagesAreRefused) {
  EXPECT_EQ(EncodePng(GrayImage()).status().reason(), "bad_image");
  GrayImage wrong(4, 4);
  wrong.pixels.pop_back();
  const auto result = EncodePng(wrong);
  EXPECT_EQ(result.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_EQ(result.status().reason(), "bad_image");
}

}  // namespace
}  // namespace posedb::render
