// Frame sources: image folders in name order with every file type converted to 8-bit gray,
// video files frame by frame with their positions, the errors of missing and unreadable sources;
// frame encoding for POST /v1/match.
#include "vision/frame_source.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "tests/support/test_paths.h"
#include "vision/frame_io.h"

namespace posedb::vision {
namespace {

using testing::TempDir;

// A gradient with a dark square at (x0, 20): each frame of a test tells itself apart.
cv::Mat Pattern(int width, int height, int x0) {
  cv::Mat mat(height, width, CV_8UC1);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u)
      mat.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(100 + u % 100);
  }
  mat(cv::Rect(x0, 20, 16, 16)).setTo(10);
  return mat;
}

std::vector<SourceFrame> ReadAll(FrameSource& source) {
  std::vector<SourceFrame> frames;
  for (;;) {
    auto next = source.Next();
    if (!next.ok() || !next->has_value()) break;
    frames.push_back(std::move(**next));
  }
  return frames;
}

TEST(FrameSourceTest, FolderGivesItsImagesInNameOrderAsGray) {
  TempDir dir;
  const cv::Mat gray = Pattern(64, 48, 5);
  cv::imwrite(dir.File("b.pgm"), gray);
  cv::Mat colour;
  cv::cvtColor(gray, colour, cv::COLOR_GRAY2BGR);
  cv::imwrite(dir.File("a.bmp"), colour);
  cv::Mat wide;
  gray.convertTo(wide, CV_16U, 257);
  cv::imwrite(dir.File("c.png"), wide);
  cv::imwrite(dir.File("d.JPG"), gray, {cv::IMWRITE_JPEG_QUALITY, 100});
  testing::WriteFileBytes(dir.File("notes.txt"), "not a frame");
  testing::WriteFileBytes(dir.File(".hidden.png"), "editor junk");

  auto source = OpenFrameSource(dir.path(), {});
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_EQ((*source)->kind(), SourceKind::kImageFolder);
  const std::vector<SourceFrame> frames = ReadAll(**source);
  ASSERT_EQ(frames.size(), 4u);
  const std::vector<std::string> names = {"a.bmp", "b.pgm", "c.png", "d.JPG"};
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].file, names[i]);
    EXPECT_EQ(frames[i].index, static_cast<std::int64_t>(i));
    EXPECT_GT(frames[i].source_ms, 1.6e12) << "a file's modification time, Unix ms";
    ASSERT_EQ(frames[i].image.width, 64);
    ASSERT_EQ(frames[i].image.height, 48);
    int worst = 0;
    for (int v = 0; v < 48; ++v) {
      for (int u = 0; u < 64; ++u) {
        worst = std::max(worst, std::abs(frames[i].image.at(u, v) - gray.at<std::uint8_t>(v, u)));
      }
    }
    EXPECT_LE(worst, i == 3 ? 2 : 0) << names[i];
  }
  EXPECT_EQ((*source)->dropped(), 0);
}

TEST(FrameSourceTest, AnUnreadableFolderFileIsReportedAndSkipped) {
  TempDir dir;
  cv::imwrite(dir.File("0.png"), Pattern(32, 40, 0));
  testing::WriteFileBytes(dir.File("1.png"), "\x89PNG but not really");
  cv::imwrite(dir.File("2.png"), Pattern(32, 40, 10));
  auto source = OpenFrameSource(dir.path(), {});
  ASSERT_TRUE(source.ok()) << source.status();
  auto first = (*source)->Next();
  ASSERT_TRUE(first.ok() && first->has_value());
  auto broken = (*source)->Next();
  ASSERT_FALSE(broken.ok());
  EXPECT_EQ(broken.status().code(), core::StatusCode::kDataLoss);
  EXPECT_EQ(broken.status().reason(), "unreadable_frame");
  EXPECT_NE(broken.status().message().find("1.png"), std::string::npos);
  auto third = (*source)->Next();
  ASSERT_TRUE(third.ok() && third->has_value());
  EXPECT_EQ((**third).index, 2);
  EXPECT_EQ((**third).file, "2.png");
  auto end = (*source)->Next();
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(end->has_value());
}

TEST(FrameSourceTest, OneImageFileIsAFolderOfOne) {
  TempDir dir;
  cv::imwrite(dir.File("frame.png"), Pattern(40, 48, 2));
  auto source = OpenFrameSource(dir.File("frame.png"), {});
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_EQ(ReadAll(**source).size(), 1u);
}

TEST(FrameSourceTest, VideoFileGivesEveryFrameWithItsPosition) {
  TempDir dir;
  const std::string path = dir.File("clip.avi");
  {
    cv::VideoWriter writer(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10,
                           cv::Size(160, 120), false);
    ASSERT_TRUE(writer.isOpened());
    for (int k = 0; k < 7; ++k) writer.write(Pattern(160, 120, 10 + 15 * k));
  }
  auto source = OpenFrameSource(path, {});
  ASSERT_TRUE(source.ok()) << source.status();
  EXPECT_EQ((*source)->kind(), SourceKind::kVideoFile);
  const std::vector<SourceFrame> frames = ReadAll(**source);
  ASSERT_EQ(frames.size(), 7u);
  for (size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].index, static_cast<std::int64_t>(k));
    EXPECT_NEAR(frames[k].source_ms, 100.0 * static_cast<double>(k), 1.0);
    EXPECT_TRUE(frames[k].file.empty());
    ASSERT_EQ(frames[k].image.width, 160);
    // The dark square moved with the frame (MJPEG is lossy: a margin of gray levels).
    EXPECT_LT(frames[k].image.at(10 + 15 * static_cast<int>(k) + 8, 28), 40);
    EXPECT_GT(frames[k].image.at(10 + 15 * static_cast<int>(k) + 8, 60), 80);
  }
}

TEST(FrameSourceTest, MissingAndUnreadableSourcesSayWhich) {
  TempDir dir;
  auto missing = OpenFrameSource(dir.File("nope.avi"), {});
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), core::StatusCode::kNotFound);
  EXPECT_EQ(missing.status().reason(), "source_not_found");
  EXPECT_NE(missing.status().message().find("nope.avi"), std::string::npos);

  auto no_device = OpenFrameSource("/dev/video-none", {});
  ASSERT_FALSE(no_device.ok());
  EXPECT_EQ(no_device.status().reason(), "source_not_found");

  std::filesystem::create_directory(dir.File("empty"));
  testing::WriteFileBytes(dir.File("empty/readme.txt"), "no images here");
  auto empty = OpenFrameSource(dir.File("empty"), {});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), core::StatusCode::kNotFound);
  EXPECT_EQ(empty.status().reason(), "no_images");

  testing::WriteFileBytes(dir.File("fake.avi"), std::string(4096, 'x'));
  auto fake = OpenFrameSource(dir.File("fake.avi"), {});
  ASSERT_FALSE(fake.ok());
  EXPECT_EQ(fake.status().code(), core::StatusCode::kUnavailable);
  EXPECT_EQ(fake.status().reason(), "source_unreadable");
  EXPECT_NE(fake.status().message().find("fake.avi"), std::string::npos);

  EXPECT_EQ(OpenFrameSource("", {}).status().code(), core::StatusCode::kInvalidArgument);
}

TEST(FrameSourceTest, EncodedFramesDecodeToTheSamePixels) {
  const cv::Mat mat = Pattern(70, 50, 30);
  GrayImage image(70, 50);
  for (int v = 0; v < 50; ++v) {
    for (int u = 0; u < 70; ++u) image.at(u, v) = mat.at<std::uint8_t>(v, u);
  }
  auto png = EncodedFrame(image, FrameEncoding::kPng);
  ASSERT_TRUE(png.ok()) << png.status();
  auto decoded = DecodeFrame(*png);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->pixels, image.pixels);

  auto jpeg = EncodedFrame(image, FrameEncoding::kJpeg);
  ASSERT_TRUE(jpeg.ok()) << jpeg.status();
  auto from_jpeg = DecodeFrame(*jpeg);
  ASSERT_TRUE(from_jpeg.ok()) << from_jpeg.status();
  EXPECT_EQ(from_jpeg->width, 70);
  EXPECT_NEAR(from_jpeg->at(35, 28), image.at(35, 28), 6);

  // Raw gray is the rows without padding, whatever the view's stride.
  const GrayView inner(image.pixels.data() + 70 * 2 + 3, 40, 30, 70);
  auto raw = EncodedFrame(inner, FrameEncoding::kRawGray);
  ASSERT_TRUE(raw.ok());
  ASSERT_EQ(raw->size(), 40u * 30u);
  EXPECT_EQ(static_cast<std::uint8_t>((*raw)[41]), image.at(4, 3));
  auto view = RawFrame(*raw, 40, 30);
  ASSERT_TRUE(view.ok());

  EXPECT_EQ(EncodedFrame(GrayView(), FrameEncoding::kPng).status().reason(), "bad_image");
  EXPECT_EQ(FrameEncodingFromName("gray"), FrameEncoding::kRawGray);
  EXPECT_EQ(FrameEncodingFromName("jpeg"), FrameEncoding::kJpeg);
  EXPECT_EQ(FrameEncodingFromName("tiff"), std::nullopt);
  EXPECT_EQ(FrameEncodingName(FrameEncoding::kPng), "png");
}

}  // namespace
}  // namespace posedb::vision
