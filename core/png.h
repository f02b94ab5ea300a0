#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/image.h"
#include "core/result.h"
#include "core/status.h"

// PNG bytes in memory, both ways: the one place that uses libpng (docs/STYLE.md rule 3), shared
// by render/ (stored renders) and vision/ (camera frames).
namespace posedb::core {

// PNG bytes of an 8-bit gray, 16-bit gray or 8-bit RGB image, or of a (strided) gray view: zlib
// level 3, the default filters, no ancillary chunks, so that the same pixels give the same bytes
// on any thread and in any process of the same build. kInvalidArgument "bad_image" for an empty
// image or one whose pixel count does not match its size; kInternal "png_encode" if libpng
// fails. Thread-safe.
Result<std::string> EncodePng(const GrayImage& image);
Result<std::string> EncodePng(const Gray16Image& image);
Result<std::string> EncodePng(const RgbImage& image);
Result<std::string> EncodePng(GrayView image);

// True when `bytes` start with the 8-byte PNG signature.
bool IsPng(std::string_view bytes);

// The pixels of a decoded PNG: `channels` (1 gray, 3 RGB) samples per pixel, rows packed, top
// row first. 8-bit samples are in `u8`, 16-bit ones in `u16` (host byte order); the other
// vector is empty.
struct PngPixels {
  int width = 0;
  int height = 0;
  int channels = 1;
  int bit_depth = 8;  // 8 or 16
  std::vector<std::uint8_t> u8;
  std::vector<std::uint16_t> u16;
};

// Called with the width and height of the PNG's header before any pixel memory is allocated;
// an error it returns ends the decode and is returned as it is.
using PngSizeCheck = std::function<Status(std::uint32_t width, std::uint32_t height)>;

// Decodes a PNG to gray or RGB samples of 8 or 16 bits: palettes become RGB, 1-, 2- and 4-bit
// gray becomes 8-bit, alpha (and a tRNS chunk) is dropped, interlacing is undone; the decode
// reads on to IEND, so a truncated file is an error. kInvalidArgument "undecodable_png" when the
// bytes are not a PNG or are damaged or truncated (the message says which); the error of
// `check_size`; kInternal "png_decode" if libpng cannot start. Thread-safe.
Result<PngPixels> DecodePng(std::string_view bytes, const PngSizeCheck& check_size);

}  // namespace posedb::core
