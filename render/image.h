#pragma once

#include <cstdint>

#include "core/image.h"

// Render's names for the images of core/image.h (one type for every layer; pixel (u, v) covers
// [u, u+1) x [v, v+1)), kept so that render/ code reads as before; and the colour of a pixel.
namespace posedb::render {

template <typename T, int kChannels>
using Image = core::Image<T, kChannels>;

using GrayImage = core::GrayImage;      // 8-bit gray or 0/255 mask
using HeightImage = core::Gray16Image;  // heights in units of 0.01 mm
using RgbImage = core::RgbImage;        // 8-bit sRGB, R G B order

struct Rgb {
  std::uint8_t r = 0;
  std::uint8_t g = 0;
  std::uint8_t b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

}  // namespace posedb::render
