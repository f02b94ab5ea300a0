#include "core/png.h"

#include <libdeflate.h>
#include <png.h>

#include <bit>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

// libpng directly rather than OpenCV's imgcodecs, which pulls GDAL and a hundred more shared
// libraries into every posedb process (about 170 ms to load). The common camera PNG (8 bits,
// not interlaced, no palette) is decoded without libpng, by libdeflate and the unfiltering
// below, at about twice libpng's speed over zlib (bench/RESULTS.md, "Match frame reading and
// decoding"); everything else, and every file that path finds anything wrong with, goes to
// libpng, so libpng alone decides what is an error and what its message says.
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

// The libpng decode: the header, the size check, the rows, on to IEND.
Result<PngPixels> DecodeWithLibpng(std::string_view bytes, const PngSizeCheck& check_size) {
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

// ---- Decoding with libdeflate (PNG specification, sections 5, 9 and 10) ------------------

// An 8-bit, non-interlaced gray, gray + alpha, RGB or RGBA PNG whose every chunk was read with a
// good CRC: its header and its zlib stream (the IDAT chunks' data, concatenated).
struct PlainPng {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  int channels = 1;  // in the file: 1 gray, 2 gray + alpha, 3 RGB, 4 RGBA
  std::vector<std::string_view> idat;
};

// libpng's own bounds: the largest side it reads by default (png_set_user_limits) and the largest
// chunk it reads without complaint (PNG_USER_CHUNK_MALLOC_MAX). Beyond them the file goes to
// libpng, which decides.
constexpr std::uint32_t kMaxPlainSide = 1000000;
constexpr std::uint32_t kMaxPlainChunk = 8000000;

std::uint32_t BigEndian32(const char* p) {
  const auto* b = reinterpret_cast<const std::uint8_t*>(p);
  return std::uint32_t{b[0]} << 24 | std::uint32_t{b[1]} << 16 | std::uint32_t{b[2]} << 8 | b[3];
}

bool IsChunkType(std::string_view type) {
  for (char c : type) {
    if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z'))) return false;
  }
  return true;
}

// The IHDR fields of a plain PNG; nullopt for any other header.
std::optional<PlainPng> PlainHeader(std::string_view ihdr) {
  if (ihdr.size() != 13) return std::nullopt;
  PlainPng png;
  png.width = BigEndian32(ihdr.data());
  png.height = BigEndian32(ihdr.data() + 4);
  const int depth = static_cast<std::uint8_t>(ihdr[8]);
  const int colour = static_cast<std::uint8_t>(ihdr[9]);
  if (png.width < 1 || png.width > kMaxPlainSide || png.height < 1 || png.height > kMaxPlainSide ||
      depth != 8 || ihdr[10] != 0 || ihdr[11] != 0 || ihdr[12] != 0) {
    return std::nullopt;
  }
  switch (colour) {
    case PNG_COLOR_TYPE_GRAY:
      png.channels = 1;
      break;
    case PNG_COLOR_TYPE_GRAY_ALPHA:
      png.channels = 2;
      break;
    case PNG_COLOR_TYPE_RGB:
      png.channels = 3;
      break;
    case PNG_COLOR_TYPE_RGB_ALPHA:
      png.channels = 4;
      break;
    default:
      return std::nullopt;
  }
  return png;
}

// Walks the chunks from the signature to IEND, checking every CRC: IHDR first, one run of IDAT, no
// other critical chunk (a PLTE, say). nullopt for anything else.
std::optional<PlainPng> ScanPlainPng(std::string_view bytes) {
  if (!IsPng(bytes)) return std::nullopt;
  std::optional<PlainPng> png;
  enum class Idat { kBefore, kIn, kAfter } idat = Idat::kBefore;
  for (size_t at = 8; bytes.size() - at >= 12;) {
    const std::uint32_t length = BigEndian32(bytes.data() + at);
    if (length > kMaxPlainChunk || bytes.size() - at - 12 < length) return std::nullopt;
    const std::string_view type = bytes.substr(at + 4, 4);
    const std::string_view data = bytes.substr(at + 8, length);
    const std::uint32_t crc = BigEndian32(bytes.data() + at + 8 + length);
    if (!IsChunkType(type) || libdeflate_crc32(0, type.data(), 4 + length) != crc) {
      return std::nullopt;
    }
    at += 12 + length;
    if (!png) {
      if (type != "IHDR") return std::nullopt;
      png = PlainHeader(data);
      if (!png) return std::nullopt;
    } else if (type == "IDAT") {
      if (idat == Idat::kAfter) return std::nullopt;
      idat = Idat::kIn;
      png->idat.push_back(data);
    } else if (type == "IEND") {
      return idat == Idat::kBefore ? std::nullopt : png;
    } else if (type[0] >= 'A' && type[0] <= 'Z') {
      return std::nullopt;
    } else if (idat == Idat::kIn) {
      idat = Idat::kAfter;
    }
  }
  return std::nullopt;
}

// The Paeth predictor (PNG specification, section 9.4) written as three distances so that the
// compiler can select without branches: p = a + b - c, |p - a| = |b - c| and so on.
inline std::uint8_t Paeth(int a, int b, int c) {
  const int pa = std::abs(b - c);
  const int pb = std::abs(a - c);
  const int pc = std::abs(a + b - 2 * c);
  const int bc = pb <= pc ? b : c;
  return static_cast<std::uint8_t>(pa <= pb && pa <= pc ? a : bc);
}

// Reverses one row's filter: `in` (filtered, n bytes) into `out`, `prev` the row above as
// reconstructed (zeros above the first row), `kBpp` bytes a pixel. False on a filter type above 4.
template <int kBpp>
bool Unfilter(int filter, const std::uint8_t* in, const std::uint8_t* prev, std::uint8_t* out,
              size_t n) {
  switch (filter) {
    case 0:
      std::memmove(out, in, n);
      return true;
    case 1:
      for (size_t i = 0; i < kBpp; ++i) out[i] = in[i];
      for (size_t i = kBpp; i < n; ++i) out[i] = in[i] + out[i - kBpp];
      return true;
    case 2:
      for (size_t i = 0; i < n; ++i) out[i] = in[i] + prev[i];
      return true;
    case 3:
      for (size_t i = 0; i < kBpp; ++i) out[i] = in[i] + (prev[i] >> 1);
      for (size_t i = kBpp; i < n; ++i) out[i] = in[i] + ((out[i - kBpp] + prev[i]) >> 1);
      return true;
    case 4:
      for (size_t i = 0; i < kBpp; ++i) out[i] = in[i] + prev[i];
      for (size_t i = kBpp; i < n; ++i) {
        out[i] = in[i] + Paeth(out[i - kBpp], prev[i], prev[i - kBpp]);
      }
      return true;
    default:
      return false;
  }
}

bool UnfilterRow(int channels, int filter, const std::uint8_t* in, const std::uint8_t* prev,
                 std::uint8_t* out, size_t n) {
  switch (channels) {
    case 1:
      return Unfilter<1>(filter, in, prev, out, n);
    case 2:
      return Unfilter<2>(filter, in, prev, out, n);
    case 3:
      return Unfilter<3>(filter, in, prev, out, n);
    default:
      return Unfilter<4>(filter, in, prev, out, n);
  }
}

// The zlib stream inflated in one call, to exactly height rows of a filter byte and width *
// channels samples. nullptr when it is damaged or has another length.
std::unique_ptr<std::uint8_t[]> Inflated(const PlainPng& png, size_t size) {
  std::string joined;
  std::string_view stream = png.idat.empty() ? std::string_view() : png.idat[0];
  if (png.idat.size() > 1) {
    for (std::string_view data : png.idat) joined.append(data);
    stream = joined;
  }
  auto out = std::make_unique_for_overwrite<std::uint8_t[]>(size);
  const std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> inflater(
      libdeflate_alloc_decompressor(), libdeflate_free_decompressor);
  if (inflater == nullptr ||
      libdeflate_zlib_decompress(inflater.get(), stream.data(), stream.size(), out.get(), size,
                                 nullptr) != LIBDEFLATE_SUCCESS) {
    return nullptr;
  }
  return out;
}

// The pixels of a plain PNG, alpha dropped: gray and RGB rows are unfiltered straight into the
// result, rows with alpha in place and then copied without it. nullopt when the stream or a filter
// type is bad.
std::optional<PngPixels> DecodePlain(const PlainPng& png) {
  const size_t row_bytes = static_cast<size_t>(png.width) * png.channels;
  const size_t stride = row_bytes + 1;
  std::unique_ptr<std::uint8_t[]> rows = Inflated(png, stride * png.height);
  if (rows == nullptr) return std::nullopt;
  PngPixels pixels;
  pixels.width = static_cast<int>(png.width);
  pixels.height = static_cast<int>(png.height);
  pixels.channels = png.channels <= 2 ? 1 : 3;
  pixels.u8.resize(static_cast<size_t>(png.width) * png.height * pixels.channels);
  const bool alpha = png.channels % 2 == 0;
  const std::vector<std::uint8_t> zeros(row_bytes, 0);
  const std::uint8_t* prev = zeros.data();
  for (size_t v = 0; v < png.height; ++v) {
    std::uint8_t* filtered = rows.get() + v * stride;
    std::uint8_t* out = alpha ? filtered + 1 : pixels.u8.data() + v * row_bytes;
    if (!UnfilterRow(png.channels, filtered[0], filtered + 1, prev, out, row_bytes)) {
      return std::nullopt;
    }
    prev = out;
    if (!alpha) continue;
    const int kept = pixels.channels;
    std::uint8_t* to = pixels.u8.data() + v * png.width * kept;
    for (size_t u = 0; u < png.width; ++u) {
      for (int c = 0; c < kept; ++c) to[u * kept + c] = out[u * png.channels + c];
    }
  }
  return pixels;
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
  const std::optional<PlainPng> plain = ScanPlainPng(bytes);
  if (!plain) return DecodeWithLibpng(bytes, check_size);
  POSEDB_RETURN_IF_ERROR(check_size(plain->width, plain->height));
  std::optional<PngPixels> pixels = DecodePlain(*plain);
  if (pixels) return *std::move(pixels);
  // A damaged stream: libpng says what is wrong (the size was checked once already).
  return DecodeWithLibpng(bytes, [](std::uint32_t, std::uint32_t) { return OkStatus(); });
}

}  // namespace posedb::core
