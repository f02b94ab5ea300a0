#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

// Plain in-memory images, the one image type of posedb: row-major, top row first, channels
// interleaved, no library types, so that every layer can hold and pass them. core/png.h turns
// them into PNG bytes and back.
//
// Continuous pixel coordinates (docs/DESIGN.md section 3): pixel (u, v) is column u, row v from
// the top; it covers [u, u+1) x [v, v+1), and its centre is (u+0.5, v+0.5).
namespace posedb::core {

// An owned image of `kChannels` values of type T per pixel. Thread-compatible.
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
  bool empty() const { return width <= 0 || height <= 0; }
  friend bool operator==(const Image& a, const Image& b) = default;
};

using GrayImage = Image<std::uint8_t, 1>;     // 8-bit gray, or a 0/255 mask
using Gray16Image = Image<std::uint16_t, 1>;  // 16-bit gray (render::HeightImage: 0.01 mm units)
using RgbImage = Image<std::uint8_t, 3>;      // 8-bit sRGB, R G B order

// A borrowed 8-bit gray image (a decoded frame, a raw request body, a window of a larger
// image): valid while its owner is.
struct GrayView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int stride = 0;  // bytes from one row to the next

  GrayView() = default;
  GrayView(const std::uint8_t* d, int w, int h, int s) : data(d), width(w), height(h), stride(s) {}
  GrayView(const GrayImage& image)  // NOLINT(google-explicit-constructor): a view of it
      : data(image.pixels.data()), width(image.width), height(image.height), stride(image.width) {}
  // Not of a temporary: kept past the full expression (a view stored in options), it dangles.
  GrayView(GrayImage&&) = delete;
  std::uint8_t at(int u, int v) const { return data[static_cast<size_t>(v) * stride + u]; }
  bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
};

}  // namespace posedb::core
