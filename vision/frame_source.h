#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "core/result.h"
#include "vision/image.h"

// Camera frames for a client of the match API (`posedb watch`): a V4L2 device, a video file, a
// network stream (RTSP, HTTP) or a folder of image files, each frame as 8-bit gray, and frames
// encoded for POST /v1/match. OpenCV's videoio and imgcodecs do the reading, in the .cc only.
// This is its own library target, posedb::vision_capture: videoio loads about 240 shared
// libraries (FFmpeg, GStreamer, libdc1394, ...) that the server and the other commands should
// not pay for at every start (vision/CMakeLists.txt).
namespace posedb::vision {

enum class SourceKind {
  kDevice,       // a V4L2 camera: /dev/videoN or an index "N"
  kVideoFile,    // a file FFmpeg reads (.avi, .mp4, .mkv, ...)
  kStream,       // a URL with a scheme: rtsp://, http://, https://, ...
  kImageFolder,  // a folder of .png, .jpg/.jpeg, .pgm, .bmp files (or one such file)
};

// "device", "video", "stream", "folder".
std::string_view SourceKindName(SourceKind kind);

// One frame as read from a source.
struct SourceFrame {
  GrayImage image;
  // Position in the source, from 0. A live source that skips frames (see FrameSource) leaves
  // gaps; the others count every frame.
  std::int64_t index = 0;
  // The source's timestamp in milliseconds: a video file's position in the file (from its
  // start), a folder file's modification time and a live source's capture time (Unix time).
  double source_ms = 0;
  std::string file;  // a folder's: the file name; empty for other sources
};

struct FrameSourceOptions {
  // The frame rate to ask a device for; 0 leaves the device's own.
  double device_fps = 0;
  // How long a live source that stopped delivering is reopened before Next gives up.
  double reconnect_s = 10;
  // When set and true, a Next waiting for a live frame returns kCancelled (checked every 50 ms;
  // a signal handler may set it).
  const std::atomic<bool>* stop = nullptr;
};

// A stream of frames. Live sources (devices, streams) are read by a thread of their own that
// keeps only the newest frame: Next returns the newest frame not returned yet, so a slow
// consumer gets fresh frames, not a queue of stale ones (skipped frames count as dropped()).
// Files and folders return every frame in order. Not thread-safe: one consumer thread.
class FrameSource {
 public:
  virtual ~FrameSource() = default;

  // The next frame, or std::nullopt at the end of a video file or folder (a live source has
  // none). Errors: kDataLoss "unreadable_frame" for a folder file that does not decode (the
  // source has moved past it: the caller may go on); kUnavailable "source_lost" when a live
  // source stopped delivering and could not be reopened within reconnect_s; kCancelled
  // "stopped" when options.stop was set.
  virtual core::Result<std::optional<SourceFrame>> Next() = 0;

  virtual SourceKind kind() const = 0;
  // Frames a live source captured that Next never returned; 0 for the others.
  virtual std::int64_t dropped() const { return 0; }
};

// Opens `spec`: an integer (device index) or a path under /dev/ is a device, text with "://" a
// stream, a folder a folder, a file with an image extension a one-image folder, any other file
// a video. Errors: kNotFound "source_not_found" for a path that does not exist, "no_images" for
// a folder without image files; kUnavailable "source_unreadable" when no OpenCV backend can
// open the device, file or stream (a message naming the spec). Blocks while a stream connects.
core::Result<std::unique_ptr<FrameSource>> OpenFrameSource(const std::string& spec,
                                                           const FrameSourceOptions& options);

enum class FrameEncoding {
  kPng,      // lossless; zlib level 1, run-length strategy (a camera's noise barely compresses)
  kJpeg,     // quality 90
  kRawGray,  // width * height bytes, row-major, no padding (POST with width and height)
};

// "png", "jpeg", "gray"; and back (std::nullopt for other names).
std::string_view FrameEncodingName(FrameEncoding encoding);
std::optional<FrameEncoding> FrameEncodingFromName(std::string_view name);

// The frame's bytes in `encoding`, as POST /v1/match accepts them. kInvalidArgument
// "bad_image" for an empty image; kInternal "encode_failed" when the encoder fails.
// Thread-safe.
core::Result<std::string> EncodedFrame(GrayView image, FrameEncoding encoding);

}  // namespace posedb::vision
