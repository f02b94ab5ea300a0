// The image type: row-major indexing with interleaved channels, fill, equality, and views
// with a stride.
#include "core/image.h"

#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

namespace posedb::core {
namespace {

TEST(ImageTest, PixelsAreRowMajorWithChannelsInterleaved) {
  RgbImage image(3, 2);
  ASSERT_EQ(image.pixels.size(), 3u * 2 * 3);
  image.at(2, 1, 1) = 7;  // column 2, row 1 (the bottom row), green
  EXPECT_EQ(image.pixels[(1 * 3 + 2) * 3 + 1], 7);
  EXPECT_EQ(RgbImage::channels(), 3);
  Gray16Image heights(4, 2, 500);
  heights.at(3, 0) = 65535;
  EXPECT_EQ(heights.pixels[3], 65535);
  EXPECT_EQ(heights.pixels[4], 500);
}

TEST(ImageTest, EqualityComparesSizeAndPixels) {
  GrayImage a(2, 2, 9), b(2, 2, 9);
  EXPECT_EQ(a, b);
  b.at(1, 1) = 0;
  EXPECT_NE(a, b);
  EXPECT_NE(GrayImage(4, 1), GrayImage(1, 4));
  EXPECT_TRUE(GrayImage().empty());
  EXPECT_FALSE(a.empty());
}

TEST(ImageTest, AViewReadsThroughItsStride) {
  GrayImage image(5, 3);
  for (int v = 0; v < 3; ++v) {
    for (int u = 0; u < 5; ++u) image.at(u, v) = static_cast<std::uint8_t>(10 * v + u);
  }
  const GrayView whole(image);
  EXPECT_EQ(whole.stride, 5);
  EXPECT_EQ(whole.at(4, 2), 24);
  // A 2 x 2 window at (1, 1).
  const GrayView window(image.pixels.data() + 5 + 1, 2, 2, 5);
  EXPECT_EQ(window.at(0, 0), 11);
  EXPECT_EQ(window.at(1, 1), 22);
  EXPECT_TRUE(GrayView().empty());
}

}  // namespace
}  // namespace posedb::core
