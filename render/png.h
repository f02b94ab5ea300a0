#pragma once

#include <string>

#include "core/result.h"
#include "render/image.h"

// PNG encoding in memory (no temporary files). The same image gives the same bytes, on any
// thread and in any process of the same build.
namespace posedb::render {

// 8-bit gray, 16-bit gray and 8-bit RGB PNGs. kInvalidArgument "bad_image" for an empty image
// or one whose pixel count does not match its size; kInternal "png_encode" if the encoder
// fails. Thread-safe.
core::Result<std::string> EncodePng(const GrayImage& image);
core::Result<std::string> EncodePng(const HeightImage& image);
core::Result<std::string> EncodePng(const RgbImage& image);

}  // namespace posedb::render
