#pragma once

#include <opencv2/core.hpp>

#include "render/image.h"

// Internal to render/: views of render images as OpenCV matrices and back. Included only by
// render/*.cc (OpenCV stays out of the public headers).
namespace posedb::render::internal {

// A cv::Mat sharing the image's pixels (no copy); valid while the image lives unchanged.
template <typename T, int kChannels>
cv::Mat MatView(Image<T, kChannels>& image) {
  return cv::Mat(image.height, image.width, CV_MAKETYPE(cv::DataType<T>::depth, kChannels),
                 image.pixels.data());
}

template <typename T, int kChannels>
cv::Mat MatView(const Image<T, kChannels>& image) {
  return cv::Mat(image.height, image.width, CV_MAKETYPE(cv::DataType<T>::depth, kChannels),
                 const_cast<T*>(image.pixels.data()));
}

// A copy of an 8-bit, 3-channel RGB matrix.
inline RgbImage RgbFromMat(const cv::Mat& mat) {
  RgbImage image(mat.cols, mat.rows);
  cv::Mat view = MatView(image);
  mat.copyTo(view);
  return image;
}

}  // namespace posedb::render::internal
