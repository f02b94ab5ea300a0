#pragma once

#include <cstdint>
#include <string_view>

#include "core/result.h"
#include "vision/image.h"

// Camera frames from bytes: PNG (core/png.h), baseline and progressive JPEG (libjpeg) and
// binary or plain PGM/PPM bodies decoded to 8-bit gray, raw 8-bit gray bodies viewed in place.
// Other formats (BMP, TIFF, WebP, ...) are not read.
namespace posedb::vision {

// The largest frame side accepted, in pixels.
inline constexpr int kMaxFrameSide = 16384;
// The most pixels a frame may have (64 Mpx; the largest industrial cameras have about 65). A
// PNG of a few kilobytes can declare 16384 x 16384 colour pixels of 16 bits, 1.6 GB to decode:
// the budget keeps such a bomb to about 400 MB per decode, refused on the header.
inline constexpr std::int64_t kMaxFramePixels = std::int64_t{1} << 26;

// Decodes a PNG, JPEG, PGM or PPM image to 8-bit gray: colour is converted (ITU-R BT.601
// weights), alpha dropped, 16-bit samples scaled to 8 bits (v / 257, rounded), PGM/PPM samples
// from [0, maxval] to [0, 255]. kInvalidContent "undecodable_frame" when the bytes are empty, not
// one of those formats, damaged or truncated; "frame_dimensions" for a side above kMaxFrameSide
// or more than kMaxFramePixels pixels (checked on the header, before pixels are allocated).
// Thread-safe.
core::Result<GrayImage> DecodeFrame(std::string_view bytes);

// A view of raw 8-bit gray pixels, row-major without padding. kInvalidContent "bad_frame_size"
// when width or height is outside [1, kMaxFrameSide] or the byte count is not width * height.
// The view borrows `bytes`. Thread-safe.
core::Result<GrayView> RawFrame(std::string_view bytes, int width, int height);

// Decodes a 16-bit (or 8-bit, widened without scaling) gray PNG; colour is converted as by
// DecodeFrame, JPEG and PGM/PPM are read too (PGM/PPM samples unscaled). Errors as DecodeFrame.
core::Result<Gray16Image> DecodeGray16(std::string_view bytes);

// A copy of the viewed pixels.
GrayImage CopyOf(GrayView view);

}  // namespace posedb::vision
