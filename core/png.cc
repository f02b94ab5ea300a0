#include "core/png.h"

#include <png.h>

#include <bit>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

// libpng directly rather than OpenCV's imgcodecs, which pulls GDAL and a hundred more shared
// libraries into every posedb process (about 170 ms to load).
//
// libpng reports errors by longjmp. Each setjmp lives in a small function whose locals are all
// trivially destructible, and the buffers it fills are owned by its caller, so a jump never
// skips a C++ destructor.
namespace posedb::core {
namespace {

// A fixed zlib level and the default filters, so the bytes depend on the pixels alone. Level 3
// encodes a 512 x 512 pose's three images in about 15 ms on one core (level 6: 32 ms) for 25%
// more bytes.
constexpr int kCompressionLevel = 3;

// What libpng reads from (decoding only) and the text of the last error it reported.
struct PngContext {
  const std::uint8_t* data = nullptr;
  size_t size = 0;
  size_t offset = 0;
  char message[128] = "";
};

[[noreturn]] void PngError(png_structp png, png_const_charp message) {
  auto* context = static_cast<PngContext*>(png_get_error_ptr(png));
  std::snprintf(context->message, sizeof(context->message), "%s", message);
  png_longjmp(png, 1);
}

// Warnings (a bad ancillary chunk's CRC, say) are recovered from; they must not reach stderr.
void PngWarning(png_structp, png_const_charp) {}

// ---- Encoding -------------------------------------------------------------------------------

// Rows of samples to encode: `row_bytes` apart, `bit_depth` 8 or 16 (16-bit in host order).
struct Raster {
  const std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  size_t row_bytes = 0;
  int bit_depth = 8;
  int colour = PNG_COLOR_TYPE_GRAY;  // or PNG_COLOR_TYPE_RGB
};

void PngAppend(png_structp png, png_bytep data, png_size_t length) {
  static_cast<std::string*>(png_get_io_ptr(png))
      ->append(reinterpret_cast<const char*>(data), length);
}

void PngFlush(png_structp) {}

// Writes the PNG of `raster`, whose row pointers are `rows`, into `out`. False on a libpng
// error.
bool WritePng(png_structp png, png_infop info, const Raster& raster, png_bytepp rows,
              std::string* out) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_write_fn(png, out, PngAppend, PngFlush);
  png_set_compression_level(png, kCompressionLevel);
  png_set_IHDR(png, info, static_cast<png_uint_32>(raster.width),
               static_cast<png_uint_32>(raster.height), raster.bit_depth, raster.colour,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  // PNG stores 16-bit samples big-endian.
  if (raster.bit_depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  png_write_image(png, rows);
  png_write_end(png, nullptr);
  return true;
}

Result<std::string> Encode(const Raster& raster) {
  PngContext context;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &context, PngError, PngWarning);
  if (png == nullptr) return InternalError("png_encode", "libpng could not start");
  png_infop info = png_create_info_struct(png);
  std::string out;
  // libpng takes non-const row pointers but only reads through them when writing.
  std::vector<png_bytep> rows(static_cast<size_t>(raster.height));
  for (size_t v = 0; v < rows.size(); ++v) {
    rows[v] = const_cast<png_bytep>(raster.data + v * raster.row_bytes);
  }
  const bool written = info != nullptr && WritePng(png, info, raster, rows.data(), &out);
  png_destroy_write_struct(&png, &info);
  if (!written) return InternalError("png_encode", std::string("libpng: ") + context.message);
  return out;
}

template <typename T, int kChannels>
Result<std::string> EncodeImage(const Image<T, kChannels>& image) {
  if (image.width < 1 || image.height < 1 ||
      image.pixels.size() != static_cast<size_t>(image.width) * image.height * kChannels) {
    return InvalidArgumentError("bad_image", "the image is empty or its size is wrong");
  }
  Raster raster;
  raster.data = reinterpret_cast<const std::uint8_t*>(image.pixels.data());
  raster.width = image.width;
  raster.height = image.height;
  raster.row_bytes = static_cast<size_t>(image.width) * kChannels * sizeof(T);
  raster.bit_depth = sizeof(T) * 8;
  raster.colour = kChannels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB;
  return Encode(raster);
}

// ---- Decoding -------------------------------------------------------------------------------

void PngRead(png_structp png, png_bytep out, png_size_t length) {
  auto* source = static_cast<PngContext*>(png_get_io_ptr(png));
  if (length > source->size - source->offset) png_error(png, "the PNG is truncated");
  std::memcpy(out, source->data + source->offset, length);
  source->offset += length;
}

// A libpng read struct and its info struct, destroyed together.
class PngReader {
 public:
  explicit PngReader(PngContext* source)
      : png_(png_create_read_struct(PNG_LIBPNG_VER_STRING, source, PngError, PngWarning)),
        info_(png_ != nullptr ? png_create_info_struct(png_) : nullptr) {}
  ~PngReader() { png_destroy_read_struct(&png_, &info_, nullptr); }
  PngReader(const PngReader&) = delete;
  PngReader& operator=(const PngReader&) = delete;

  bool ok() const { return info_ != nullptr; }
  png_structp png() const { return png_; }
  png_infop info() const { return info_; }

 private:
  png_structp png_;
  png_infop info_;
};

// Reads the header and asks libpng for 1 (gray) or 3 (RGB) channels of 8 or 16 bits in native
// byte order: palettes and 1-, 2-, 4-bit gray expanded, alpha dropped, interlacing undone.
// False on a libpng error.
bool ReadPngHeader(png_structp png, png_infop info, PngContext* source) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_set_read_fn(png, source, PngRead);
  png_read_info(png, info);
  const int colour = png_get_color_type(png, info);
  const int bit_depth = png_get_bit_depth(png, info);
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colour == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  // A palette's tRNS chunk becomes an alpha channel when the palette expands; dropped likewise.
  const bool has_transparency = png_get_valid(png, info, PNG_INFO_tRNS) != 0;
  if ((colour & PNG_COLOR_MASK_ALPHA) != 0 || has_transparency) png_set_strip_alpha(png);
  if (bit_depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  return true;
}

// Decodes the rows, then reads on to IEND so that a truncated file is an error. False on a
// libpng error.
bool ReadPngRows(png_structp png, png_bytepp rows) {
  if (setjmp(png_jmpbuf(png))) return false;
  png_read_image(png, rows);
  png_read_end(png, nullptr);
  return true;
}

// Row pointers into the pixels, one row of samples apart.
std::vector<png_bytep> RowsOf(PngPixels& pixels) {
  const size_t row_values = static_cast<size_t>(pixels.width) * pixels.channels;
  std::vector<png_bytep> rows(static_cast<size_t>(pixels.height));
  for (size_t v = 0; v < rows.size(); ++v) {
    rows[v] = pixels.bit_depth == 16
                  ? reinterpret_cast<png_bytep>(pixels.u16.data() + v * row_values)
                  : pixels.u8.data() + v * row_values;
  }
  return rows;
}

Status Undecodable(const std::string& message) {
  return InvalidArgumentError("undecodable_png", message);
}

}  // namespace

Result<std::string> EncodePng(const GrayImage& image) { return EncodeImage(image); }
Result<std::string> EncodePng(const Gray16Image& image) { return EncodeImage(image); }
Result<std::string> EncodePng(const RgbImage& image) { return EncodeImage(image); }

Result<std::string> EncodePng(GrayView image) {
  if (image.empty() || image.stride < image.width) {
    return InvalidArgumentError("bad_image", "the image is empty or its stride is too short");
  }
  Raster raster;
  raster.data = image.data;
  raster.width = image.width;
  raster.height = image.height;
  raster.row_bytes = static_cast<size_t>(image.stride);
  return Encode(raster);
}

bool IsPng(std::string_view bytes) {
  return bytes.size() >= 8 &&
         png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) == 0;
}

Result<PngPixels> DecodePng(std::string_view bytes, const PngSizeCheck& check_size) {
  PngContext source{reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()};
  PngReader reader(&source);
  if (!reader.ok()) return InternalError("png_decode", "libpng could not start");
  if (!ReadPngHeader(reader.png(), reader.info(), &source)) {
    return Undecodable(std::string("the PNG header cannot be read: ") + source.message);
  }
  const png_uint_32 width = png_get_image_width(reader.png(), reader.info());
  const png_uint_32 height = png_get_image_height(reader.png(), reader.info());
  POSEDB_RETURN_IF_ERROR(check_size(width, height));
  PngPixels pixels;
  pixels.width = static_cast<int>(width);
  pixels.height = static_cast<int>(height);
  pixels.channels = png_get_channels(reader.png(), reader.info());
  pixels.bit_depth = png_get_bit_depth(reader.png(), reader.info());
  const size_t row_bytes =
      static_cast<size_t>(pixels.width) * pixels.channels * pixels.bit_depth / 8;
  // The transforms above leave no other layout; checked so the rows cannot overflow.
  if ((pixels.channels != 1 && pixels.channels != 3) ||
      (pixels.bit_depth != 8 && pixels.bit_depth != 16) ||
      png_get_rowbytes(reader.png(), reader.info()) != row_bytes) {
    return InternalError("png_decode", "libpng gave an unexpected pixel layout");
  }
  const size_t count = static_cast<size_t>(pixels.width) * pixels.height * pixels.channels;
  if (pixels.bit_depth == 16) {
    pixels.u16.resize(count);
  } else {
    pixels.u8.resize(count);
  }
  std::vector<png_bytep> rows = RowsOf(pixels);
  if (!ReadPngRows(reader.png(), rows.data())) {
    return Undecodable(std::string("the PNG cannot be decoded: ") + source.message);
  }
  return pixels;
}

}  // namespace posedb::core
