// libFuzzer target: camera-frame decoding on the match path (DecodeFrame and DecodeGray16:
// posedb's PNG, JPEG and PGM/PPM readers over libpng and libjpeg), under AddressSanitizer so
// that a read past a buffer or a longjmp over a live object is a finding, not luck.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "vision/frame_io.h"

namespace {

// Every outcome is an image whose pixel count matches its size, or an error with a reason.
template <typename Image>
void CheckOutcome(const posedb::core::Result<Image>& decoded) {
  if (decoded.ok()) {
    const Image& image = *decoded;
    if (image.width < 1 || image.height < 1 || image.width > posedb::vision::kMaxFrameSide ||
        image.height > posedb::vision::kMaxFrameSide ||
        image.pixels.size() != static_cast<std::size_t>(image.width) * image.height) {
      __builtin_trap();
    }
  } else if (decoded.status().reason().empty()) {
    __builtin_trap();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  CheckOutcome(posedb::vision::DecodeFrame(bytes));
  CheckOutcome(posedb::vision::DecodeGray16(bytes));
  return 0;
}
