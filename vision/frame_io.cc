#include "vision/frame_io.h"

// <cstdio> first: jpeglib.h uses FILE and size_t without including anything.
#include <cstdio>

#include <jerror.h>
#include <jpeglib.h>

#include <csetjmp>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/png.h"

// libjpeg directly (and libpng through core/png.h) rather than OpenCV's imgcodecs, which pulls
// GDAL and a hundred more shared libraries into every posedb process.
//
// libjpeg reports errors by longjmp. Each setjmp lives in a small function whose locals are all
// trivially destructible, and the buffers they fill are owned by the caller, so a jump never
// skips a C++ destructor.
namespace posedb::vision {
namespace {

// ITU-R BT.601 luma, Y = 0.299 R + 0.587 G + 0.114 B, in 15-bit fixed point: the weights and
// rounding of OpenCV 4.6's cvtColor (equal on every 8-bit RGB triple and on random 16-bit ones),
// so colour frames decode to the same gray as before. The weights sum to 2^15: no overflow.
constexpr std::uint32_t kRedWeight = 9798;
constexpr std::uint32_t kGreenWeight = 19235;
constexpr std::uint32_t kBlueWeight = 3735;
constexpr int kWeightShift = 15;

// Pixels as a decoder produced them: `channels` (1 gray, 3 RGB) samples per pixel, rows packed,
// values in [0, max_value]. Samples are in `u8` when max_value <= 255, else in `u16`.
struct Samples {
  int width = 0;
  int height = 0;
  int channels = 1;
  std::uint32_t max_value = 255;
  std::vector<std::uint8_t> u8;
  std::vector<std::uint16_t> u16;

  bool wide() const { return max_value > 255; }
  size_t count() const { return static_cast<size_t>(width) * height * channels; }
  void Allocate() {
    if (wide()) {
      u16.resize(count());
    } else {
      u8.resize(count());
    }
  }
};

core::Status Undecodable(const std::string& message) {
  return core::InvalidContentError("undecodable_frame", message);
}

// Checked on the header alone, before any pixel memory is allocated.
core::Status CheckSides(std::uint64_t width, std::uint64_t height) {
  if (width > kMaxFrameSide || height > kMaxFrameSide) {
    return core::InvalidContentError(
        "frame_dimensions", "the frame is " + std::to_string(width) + " x " +
                                std::to_string(height) + " pixels; the largest side accepted is " +
                                std::to_string(kMaxFrameSide));
  }
  if (width == 0 || height == 0) return Undecodable("the frame has no pixels");
  if (width * height > static_cast<std::uint64_t>(kMaxFramePixels)) {
    return core::InvalidContentError("frame_dimensions",
                                     "the frame is " + std::to_string(width) + " x " +
                                         std::to_string(height) + " pixels; at most " +
                                         std::to_string(kMaxFramePixels / (1 << 20)) +
                                         " megapixels are accepted");
  }
  return core::OkStatus();
}

// ---- PNG (core/png.h) -----------------------------------------------------------------------

core::Result<Samples> DecodePng(std::string_view bytes) {
  core::Result<core::PngPixels> png = core::DecodePng(bytes, CheckSides);
  if (!png.ok()) {
    const core::Status status = png.status();
    return status.reason() == "undecodable_png" ? Undecodable(status.message()) : status;
  }
  Samples samples;
  samples.width = png->width;
  samples.height = png->height;
  samples.channels = png->channels;
  samples.max_value = png->bit_depth == 16 ? 65535 : 255;
  samples.u8 = std::move(png->u8);
  samples.u16 = std::move(png->u16);
  return samples;
}

// ---- JPEG -----------------------------------------------------------------------------------

// libjpeg's error manager, where its errors jump to, and the last error's text.
struct JpegErrors {
  jpeg_error_mgr manager;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = "";
};

// A decompressor and its error manager. `cinfo` starts zeroed, so destroying it is safe even when
// jpeg_create_decompress never ran or failed part way.
struct JpegDecoder {
  jpeg_decompress_struct cinfo{};
  JpegErrors errors{};

  JpegDecoder() = default;
  ~JpegDecoder() { jpeg_destroy_decompress(&cinfo); }
  JpegDecoder(const JpegDecoder&) = delete;
  JpegDecoder& operator=(const JpegDecoder&) = delete;
};

[[noreturn]] void JpegErrorExit(j_common_ptr cinfo) {
  // `manager` is the first member, so libjpeg's pointer to it is a pointer to the JpegErrors.
  auto* errors = reinterpret_cast<JpegErrors*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, errors->message);
  std::longjmp(errors->jump, 1);
}

// libjpeg pads a stream that ends early with a fake end marker and only warns; a frame cut short
// is an error here. Other warnings (recoverable corrupt data) are dropped, never printed.
void JpegEmitMessage(j_common_ptr cinfo, int level) {
  if (level < 0 && cinfo->err->msg_code == JWRN_JPEG_EOF) JpegErrorExit(cinfo);
}

void JpegOutputMessage(j_common_ptr) {}

// Reads the header and sets gray output (libjpeg takes Y of YCbCr, i.e. BT.601 luma, and
// converts RGB with the same weights). False on a libjpeg error.
bool ReadJpegHeader(JpegDecoder* decoder, std::string_view bytes) {
  jpeg_decompress_struct* cinfo = &decoder->cinfo;
  cinfo->err = jpeg_std_error(&decoder->errors.manager);
  decoder->errors.manager.error_exit = JpegErrorExit;
  decoder->errors.manager.emit_message = JpegEmitMessage;
  decoder->errors.manager.output_message = JpegOutputMessage;
  if (setjmp(decoder->errors.jump)) return false;
  jpeg_create_decompress(cinfo);
  jpeg_mem_src(cinfo, reinterpret_cast<const unsigned char*>(bytes.data()),
               static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(cinfo, TRUE);
  cinfo->out_color_space = JCS_GRAYSCALE;
  jpeg_calc_output_dimensions(cinfo);
  return true;
}

// Decodes every scanline into `pixels` (output_width bytes a row), then reads to the end marker.
// False on a libjpeg error.
bool ReadJpegRows(JpegDecoder* decoder, std::uint8_t* pixels) {
  jpeg_decompress_struct* cinfo = &decoder->cinfo;
  if (setjmp(decoder->errors.jump)) return false;
  jpeg_start_decompress(cinfo);
  while (cinfo->output_scanline < cinfo->output_height) {
    JSAMPROW row = pixels + static_cast<size_t>(cinfo->output_scanline) * cinfo->output_width;
    jpeg_read_scanlines(cinfo, &row, 1);
  }
  jpeg_finish_decompress(cinfo);
  return true;
}

core::Result<Samples> DecodeJpeg(std::string_view bytes) {
  JpegDecoder decoder;
  if (!ReadJpegHeader(&decoder, bytes)) {
    return Undecodable(std::string("the JPEG header cannot be read: ") + decoder.errors.message);
  }
  const jpeg_decompress_struct& cinfo = decoder.cinfo;
  POSEDB_RETURN_IF_ERROR(CheckSides(cinfo.output_width, cinfo.output_height));
  if (cinfo.output_components != 1) {
    return Undecodable("the JPEG's colour space cannot be converted to gray");
  }
  Samples samples;
  samples.width = static_cast<int>(cinfo.output_width);
  samples.height = static_cast<int>(cinfo.output_height);
  samples.Allocate();
  if (!ReadJpegRows(&decoder, samples.u8.data())) {
    return Undecodable(std::string("the JPEG cannot be decoded: ") + decoder.errors.message);
  }
  return samples;
}

bool IsJpeg(std::string_view bytes) {
  return bytes.size() >= 3 && static_cast<std::uint8_t>(bytes[0]) == 0xFF &&
         static_cast<std::uint8_t>(bytes[1]) == 0xD8 && static_cast<std::uint8_t>(bytes[2]) == 0xFF;
}

// ---- PGM / PPM (Netpbm, https://netpbm.sourceforge.net/doc/pgm.html and ppm.html) ----------

enum class Comments { kAllowed, kNotAllowed };

bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

// Skips whitespace and, where allowed (the header), '#' comments to the end of their line.
void SkipSpace(std::string_view bytes, size_t* at, Comments comments) {
  while (*at < bytes.size()) {
    if (IsSpace(bytes[*at])) {
      ++*at;
    } else if (comments == Comments::kAllowed && bytes[*at] == '#') {
      while (*at < bytes.size() && bytes[*at] != '\n' && bytes[*at] != '\r') ++*at;
    } else {
      return;
    }
  }
}

// An unsigned decimal token at `at`, ended by whitespace or the end of the bytes; nullopt when
// there are no digits, a non-digit follows them, or the value exceeds `max`.
std::optional<std::uint32_t> ReadNumber(std::string_view bytes, size_t* at, std::uint32_t max) {
  const size_t start = *at;
  std::uint64_t value = 0;
  while (*at < bytes.size() && bytes[*at] >= '0' && bytes[*at] <= '9') {
    value = value * 10 + static_cast<std::uint64_t>(bytes[*at] - '0');
    if (value > max) return std::nullopt;
    ++*at;
  }
  if (*at == start || (*at < bytes.size() && !IsSpace(bytes[*at]))) return std::nullopt;
  return static_cast<std::uint32_t>(value);
}

// The header: magic, width, height, maxval, each after whitespace or comments.
struct PnmHeader {
  char kind = 0;  // '2' plain PGM, '3' plain PPM, '5' PGM, '6' PPM
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint32_t max_value = 0;
  size_t raster = 0;  // offset of the first sample
};

// A bound on header numbers that keeps their products in range; larger sides fail CheckSides.
constexpr std::uint32_t kMaxPnmNumber = 1u << 30;

core::Result<PnmHeader> ReadPnmHeader(std::string_view bytes) {
  PnmHeader header;
  header.kind = bytes[1];
  size_t at = 2;
  if (at >= bytes.size() || !IsSpace(bytes[at])) return Undecodable("the PGM/PPM magic is bad");
  std::optional<std::uint32_t> numbers[3];
  for (auto& number : numbers) {
    SkipSpace(bytes, &at, Comments::kAllowed);
    number = ReadNumber(bytes, &at, kMaxPnmNumber);
    // A binary raster starts after exactly one whitespace byte, so the header needs one.
    if (!number || at >= bytes.size()) return Undecodable("the PGM/PPM header is malformed");
  }
  header.width = *numbers[0];
  header.height = *numbers[1];
  header.max_value = *numbers[2];
  POSEDB_RETURN_IF_ERROR(CheckSides(header.width, header.height));
  if (header.max_value < 1 || header.max_value > 65535) {
    return Undecodable("the PGM/PPM maxval " + std::to_string(header.max_value) +
                       " is outside [1, 65535]");
  }
  header.raster = at + 1;
  return header;
}

// A binary raster: exactly count() samples, one byte each up to maxval 255, else two bytes
// big-endian.
core::Status ReadBinaryRaster(std::string_view raster, Samples* samples) {
  const size_t sample_bytes = samples->wide() ? 2 : 1;
  if (raster.size() != samples->count() * sample_bytes) {
    return Undecodable("the PGM/PPM raster has " + std::to_string(raster.size()) +
                       " bytes; its header calls for " +
                       std::to_string(samples->count() * sample_bytes));
  }
  samples->Allocate();
  const auto* in = reinterpret_cast<const std::uint8_t*>(raster.data());
  for (size_t i = 0; i < samples->count(); ++i) {
    const std::uint32_t value = sample_bytes == 2 ? (in[2 * i] << 8 | in[2 * i + 1]) : in[i];
    if (value > samples->max_value) return Undecodable("a PGM/PPM sample exceeds its maxval");
    if (samples->wide()) {
      samples->u16[i] = static_cast<std::uint16_t>(value);
    } else {
      samples->u8[i] = static_cast<std::uint8_t>(value);
    }
  }
  return core::OkStatus();
}

// A plain (ASCII) raster: exactly count() decimal samples separated by whitespace.
core::Status ReadPlainRaster(std::string_view bytes, size_t at, Samples* samples) {
  // Each sample takes at least a digit and a separator: refuse before allocating.
  if (bytes.size() - at < 2 * samples->count() - 1) {
    return Undecodable("the plain PGM/PPM raster is shorter than its header calls for");
  }
  samples->Allocate();
  for (size_t i = 0; i < samples->count(); ++i) {
    SkipSpace(bytes, &at, Comments::kNotAllowed);
    const std::optional<std::uint32_t> value = ReadNumber(bytes, &at, samples->max_value);
    if (!value) return Undecodable("plain PGM/PPM sample " + std::to_string(i) + " is bad");
    if (samples->wide()) {
      samples->u16[i] = static_cast<std::uint16_t>(*value);
    } else {
      samples->u8[i] = static_cast<std::uint8_t>(*value);
    }
  }
  SkipSpace(bytes, &at, Comments::kNotAllowed);
  if (at != bytes.size()) return Undecodable("the plain PGM/PPM raster has extra data");
  return core::OkStatus();
}

core::Result<Samples> DecodePnm(std::string_view bytes) {
  POSEDB_ASSIGN_OR_RETURN(const PnmHeader header, ReadPnmHeader(bytes));
  Samples samples;
  samples.width = static_cast<int>(header.width);
  samples.height = static_cast<int>(header.height);
  samples.channels = header.kind == '3' || header.kind == '6' ? 3 : 1;
  samples.max_value = header.max_value;
  if (header.kind == '5' || header.kind == '6') {
    POSEDB_RETURN_IF_ERROR(ReadBinaryRaster(bytes.substr(header.raster), &samples));
  } else {
    POSEDB_RETURN_IF_ERROR(ReadPlainRaster(bytes, header.raster, &samples));
  }
  return samples;
}

bool IsPnm(std::string_view bytes) {
  return bytes.size() >= 2 && bytes[0] == 'P' &&
         (bytes[1] == '2' || bytes[1] == '3' || bytes[1] == '5' || bytes[1] == '6');
}

// ---- Conversion -----------------------------------------------------------------------------

core::Result<Samples> DecodeSamples(std::string_view bytes) {
  if (bytes.empty()) return Undecodable("the frame is empty");
  if (core::IsPng(bytes)) return DecodePng(bytes);
  if (IsJpeg(bytes)) return DecodeJpeg(bytes);
  if (IsPnm(bytes)) return DecodePnm(bytes);
  return Undecodable("the frame is not a PNG, JPEG or PGM/PPM image");
}

// RGB samples to gray in place: pixel i's gray overwrites sample i, never one not yet read.
template <typename T>
void RgbToGray(std::vector<T>* values) {
  const size_t pixels = values->size() / 3;
  T* p = values->data();
  for (size_t i = 0; i < pixels; ++i) {
    const std::uint32_t y = kRedWeight * p[3 * i] + kGreenWeight * p[3 * i + 1] +
                            kBlueWeight * p[3 * i + 2] + (1u << (kWeightShift - 1));
    p[i] = static_cast<T>(y >> kWeightShift);
  }
  values->resize(pixels);
}

void ToOneChannel(Samples* samples) {
  if (samples->channels != 3) return;
  if (samples->wide()) {
    RgbToGray(&samples->u16);
  } else {
    RgbToGray(&samples->u8);
  }
  samples->channels = 1;
}

// Rescales [0, max] to [0, 255], rounding to nearest (for 16 bits the same as v / 257 rounded).
template <typename T>
std::vector<std::uint8_t> ScaledTo8Bits(const std::vector<T>& values, std::uint32_t max) {
  std::vector<std::uint8_t> out(values.size());
  for (size_t i = 0; i < values.size(); ++i) {
    out[i] = static_cast<std::uint8_t>((values[i] * 255u + max / 2) / max);
  }
  return out;
}

GrayImage Gray8Of(Samples samples) {
  ToOneChannel(&samples);
  GrayImage image;
  image.width = samples.width;
  image.height = samples.height;
  if (samples.wide()) {
    image.pixels = ScaledTo8Bits(samples.u16, samples.max_value);
  } else if (samples.max_value != 255) {
    image.pixels = ScaledTo8Bits(samples.u8, samples.max_value);
  } else {
    image.pixels = std::move(samples.u8);
  }
  return image;
}

Gray16Image Gray16Of(Samples samples) {
  ToOneChannel(&samples);
  Gray16Image image;
  image.width = samples.width;
  image.height = samples.height;
  if (samples.wide()) {
    image.pixels = std::move(samples.u16);
  } else {
    image.pixels.assign(samples.u8.begin(), samples.u8.end());
  }
  return image;
}

}  // namespace

core::Result<GrayImage> DecodeFrame(std::string_view bytes) {
  POSEDB_ASSIGN_OR_RETURN(Samples samples, DecodeSamples(bytes));
  return Gray8Of(std::move(samples));
}

core::Result<Gray16Image> DecodeGray16(std::string_view bytes) {
  POSEDB_ASSIGN_OR_RETURN(Samples samples, DecodeSamples(bytes));
  return Gray16Of(std::move(samples));
}

core::Result<GrayView> RawFrame(std::string_view bytes, int width, int height) {
  if (width < 1 || height < 1 || width > kMaxFrameSide || height > kMaxFrameSide) {
    return core::InvalidContentError(
        "bad_frame_size",
        "a raw frame needs width and height from 1 to " + std::to_string(kMaxFrameSide));
  }
  if (bytes.size() != static_cast<size_t>(width) * static_cast<size_t>(height)) {
    return core::InvalidContentError(
        "bad_frame_size", "a raw 8-bit frame of " + std::to_string(width) + " x " +
                              std::to_string(height) + " has " +
                              std::to_string(static_cast<size_t>(width) * height) + " bytes, not " +
                              std::to_string(bytes.size()));
  }
  return GrayView(reinterpret_cast<const std::uint8_t*>(bytes.data()), width, height, width);
}

GrayImage CopyOf(GrayView view) {
  GrayImage image(view.width, view.height);
  for (int v = 0; v < view.height; ++v) {
    std::memcpy(&image.pixels[static_cast<size_t>(v) * view.width],
                view.data + static_cast<size_t>(v) * view.stride, static_cast<size_t>(view.width));
  }
  return image;
}

}  // namespace posedb::vision
