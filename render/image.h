#pragma once

#include <cstdint>
#include <vector>

// Plain in-memory images: row-major, top row first, channels interleaved. No library types, so
// every layer can hold and pass them; render/png.h turns them into PNG bytes.
namespace posedb::render {

// `kChannels` values of type T per pixel; pixel (u, v) is column u, row v from the top, and
// covers [u, u+1) x [v, v+1) in continuous pixel coordinates (docs/DESIGN.md section 3).
template <typename T, int kChannels>
struct Image {
  int width = 0;
  int height = 0;
  std::vector<T> pixels;  // width * height * kChannels values

  Image() = default;
  Image(int w, int h, T fill = T{})
      : width(w), height(h), pixels(static_cast<size_t>(w) * h * kChannels, fill) {}

  static constexpr int channels() { return kChannels; }
  T& at(int u, int v, int c = 0) {
    return pixels[(static_cast<size_t>(v) * width + u) * kChannels + c];
  }
  const T& at(int u, int v, int c = 0) const {
    return pixels[(static_cast<size_t>(v) * width + u) * kChannels + c];
  }
  friend bool operator==(const Image& a, const Image& b) = default;
};

using GrayImage = Image<std::uint8_t, 1>;     // 8-bit gray or 0/255 mask
using HeightImage = Image<std::uint16_t, 1>;  // heights in units of 0.01 mm
using RgbImage = Image<std::uint8_t, 3>;      // 8-bit sRGB, R G B order

struct Rgb {
  std::uint8_t r = 0;
  std::uint8_t g = 0;
  std::uint8_t b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

}  // namespace posedb::render
