#include "render/png.h"

#include <exception>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "render/opencv_image.h"

namespace posedb::render {
namespace {

// A fixed zlib level and strategy, so the bytes depend on the pixels alone. Level 3 encodes a
// 512 x 512 pose's three images in about 15 ms on one core (level 6: 32 ms) for 25% more bytes.
constexpr int kCompressionLevel = 3;

template <typename T, int kChannels>
core::Status CheckImage(const Image<T, kChannels>& image) {
  if (image.width < 1 || image.height < 1 ||
      image.pixels.size() != static_cast<size_t>(image.width) * image.height * kChannels) {
    return core::InvalidArgumentError("bad_image", "the image is empty or its size is wrong");
  }
  return core::OkStatus();
}

core::Result<std::string> Encode(const cv::Mat& mat) {
  std::vector<unsigned char> bytes;
  try {
    if (!cv::imencode(".png", mat, bytes,
                      {cv::IMWRITE_PNG_COMPRESSION, kCompressionLevel, cv::IMWRITE_PNG_STRATEGY,
                       cv::IMWRITE_PNG_STRATEGY_DEFAULT})) {
      return core::InternalError("png_encode", "the PNG encoder failed");
    }
  } catch (const std::exception& e) {
    return core::InternalError("png_encode", std::string("the PNG encoder failed: ") + e.what());
  }
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace

core::Result<std::string> EncodePng(const GrayImage& image) {
  POSEDB_RETURN_IF_ERROR(CheckImage(image));
  return Encode(internal::MatView(image));
}

core::Result<std::string> EncodePng(const HeightImage& image) {
  POSEDB_RETURN_IF_ERROR(CheckImage(image));
  return Encode(internal::MatView(image));
}

// OpenCV stores colour as B G R.
core::Result<std::string> EncodePng(const RgbImage& image) {
  POSEDB_RETURN_IF_ERROR(CheckImage(image));
  cv::Mat bgr;
  try {
    cv::cvtColor(internal::MatView(image), bgr, cv::COLOR_RGB2BGR);
  } catch (const std::exception& e) {
    return core::InternalError("png_encode", std::string("colour conversion failed: ") + e.what());
  }
  return Encode(bgr);
}

}  // namespace posedb::render
