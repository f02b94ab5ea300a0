#include "render/png.h"

#include <png.h>

#include <csetjmp>
#include <string>
#include <vector>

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

void AppendToString(png_structp png, png_bytep data, png_size_t length) {
  auto* out = static_cast<std::string*>(png_get_io_ptr(png));
  out->append(reinterpret_cast<const char*>(data), length);
}

void NoFlush(png_structp) {}

// libpng directly rather than OpenCV's imgcodecs: imgcodecs pulls in GDAL and a hundred more
// libraries that cost every posedb process about 170 ms to load.
template <typename T, int kChannels>
core::Result<std::string> Encode(const Image<T, kChannels>& image) {
  POSEDB_RETURN_IF_ERROR(CheckImage(image));
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (png == nullptr) return core::InternalError("png_encode", "libpng could not start");
  png_infop info = png_create_info_struct(png);
  std::string out;
  // Row pointers live outside the setjmp scope so a longjmp cannot skip their destructors.
  std::vector<png_bytep> rows(static_cast<size_t>(image.height));
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return core::InternalError("png_encode", "the PNG encoder failed");
  }
  png_set_write_fn(png, &out, AppendToString, NoFlush);
  png_set_compression_level(png, kCompressionLevel);
  constexpr int kBitDepth = sizeof(T) * 8;
  constexpr int kColour = kChannels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB;
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width),
               static_cast<png_uint_32>(image.height), kBitDepth, kColour, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if constexpr (kBitDepth == 16) png_set_swap(png);  // PNG stores 16-bit samples big-endian
  for (int v = 0; v < image.height; ++v) {
    rows[v] = reinterpret_cast<png_bytep>(
        const_cast<T*>(image.pixels.data() + static_cast<size_t>(v) * image.width * kChannels));
  }
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return out;
}

}  // namespace

core::Result<std::string> EncodePng(const GrayImage& image) { return Encode(image); }
core::Result<std::string> EncodePng(const HeightImage& image) { return Encode(image); }
core::Result<std::string> EncodePng(const RgbImage& image) { return Encode(image); }

}  // namespace posedb::render
