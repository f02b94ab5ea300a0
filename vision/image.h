#pragma once

#include <cstdint>
#include <vector>

// Camera frames and template images as plain 8-bit gray pixels: row-major, top row first, no
// library types, so the API, the CLI and the tests can hold them. Continuous pixel coordinates
// as docs/DESIGN.md section 3: pixel (u, v) covers [u, u+1) x [v, v+1), its centre is (u+0.5,
// v+0.5).
namespace posedb::vision {

// An owned 8-bit gray image.
struct GrayImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> pixels;  // width * height values

  GrayImage() = default;
  GrayImage(int w, int h, std::uint8_t fill = 0)
      : width(w), height(h), pixels(static_cast<size_t>(w) * h, fill) {}
  std::uint8_t& at(int u, int v) { return pixels[static_cast<size_t>(v) * width + u]; }
  std::uint8_t at(int u, int v) const { return pixels[static_cast<size_t>(v) * width + u]; }
  bool empty() const { return width <= 0 || height <= 0; }
};

// A borrowed 8-bit gray image (a decoded frame, a raw request body): valid while its owner is.
struct GrayView {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int stride = 0;  // bytes from one row to the next

  GrayView() = default;
  GrayView(const std::uint8_t* d, int w, int h, int s) : data(d), width(w), height(h), stride(s) {}
  GrayView(const GrayImage& image)  // NOLINT(google-explicit-constructor): a view of it
      : data(image.pixels.data()), width(image.width), height(image.height), stride(image.width) {}
  std::uint8_t at(int u, int v) const { return data[static_cast<size_t>(v) * stride + u]; }
  bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
};

}  // namespace posedb::vision
