#include "vision/frame_source.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

// OpenCV's videoio (V4L2, FFmpeg, GStreamer backends) and imgcodecs behind the FrameSource
// interface. Every OpenCV call is inside a try block: cv::Exception stops here (docs/STYLE.md
// rule 14).
namespace posedb::vision {
namespace {

namespace fs = std::filesystem;
using SteadyClock = std::chrono::steady_clock;

// How long FFmpeg may take to open a stream or to deliver its next packet before the read
// fails (and a live source reconnects).
constexpr int kStreamTimeoutMs = 5000;

double UnixMs() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string Lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

bool IsImageFile(const fs::path& path) {
  const std::string ext = Lower(path.extension().string());
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".pgm" || ext == ".ppm" ||
         ext == ".bmp";
}

// OpenCV and its backends warn on stderr ("can't open camera by index", GStreamer pipeline
// notes); posedb reports failures itself, in one line. OPENCV_LOG_LEVEL still wins when set.
void QuietOpenCv() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (std::getenv("OPENCV_LOG_LEVEL") == nullptr) {
      cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    }
  });
}

// Any frame a backend or decoder gives (gray, BGR, BGRA; 8 or 16 bits) as 8-bit gray, with the
// BT.601 weights of DecodeFrame (cvtColor's).
GrayImage GrayOf(const cv::Mat& mat) {
  cv::Mat gray;
  if (mat.channels() == 3) {
    cv::cvtColor(mat, gray, cv::COLOR_BGR2GRAY);
  } else if (mat.channels() == 4) {
    cv::cvtColor(mat, gray, cv::COLOR_BGRA2GRAY);
  } else {
    gray = mat;
  }
  if (gray.depth() == CV_16U) {
    gray.convertTo(gray, CV_8U, 1.0 / 257.0);
  } else if (gray.depth() != CV_8U) {
    gray.convertTo(gray, CV_8U);
  }
  GrayImage image(gray.cols, gray.rows);
  for (int v = 0; v < gray.rows; ++v) {
    std::memcpy(&image.pixels[static_cast<size_t>(v) * gray.cols], gray.ptr<std::uint8_t>(v),
                static_cast<size_t>(gray.cols));
  }
  return image;
}

core::Status Unreadable(const std::string& message) {
  return core::UnavailableError("source_unreadable", message);
}

// ---------------------------------------------------------------------------------------------
// A folder of image files (or one file), in name order.

class FolderSource final : public FrameSource {
 public:
  explicit FolderSource(std::vector<fs::path> files) : files_(std::move(files)) {}

  core::Result<std::optional<SourceFrame>> Next() override {
    if (next_ >= files_.size()) return std::optional<SourceFrame>();
    const fs::path& path = files_[next_];
    SourceFrame frame;
    frame.index = static_cast<std::int64_t>(next_++);
    frame.file = path.filename().string();
    std::error_code error;
    const auto modified = fs::last_write_time(path, error);
    frame.source_ms = error ? UnixMs()
                            : std::chrono::duration<double, std::milli>(
                                  std::chrono::file_clock::to_sys(modified).time_since_epoch())
                                  .count();
    std::ifstream in(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) {
      return core::DataLossError("unreadable_frame", path.string() + ": cannot read the file");
    }
    try {
      const cv::Mat encoded(1, static_cast<int>(bytes.size()), CV_8UC1,
                            const_cast<char*>(bytes.data()));
      // Unchanged, then converted as every other source: 16-bit files scale by 1/257, and the
      // pixels stay in the sensor's order (no EXIF rotation), as the server decodes them.
      const cv::Mat mat = bytes.empty() ? cv::Mat() : cv::imdecode(encoded, cv::IMREAD_UNCHANGED);
      if (mat.empty()) {
        return core::DataLossError("unreadable_frame", path.string() + ": not a readable image");
      }
      frame.image = GrayOf(mat);
    } catch (const cv::Exception& e) {
      return core::DataLossError("unreadable_frame", path.string() + ": " + e.what());
    }
    return std::optional<SourceFrame>(std::move(frame));
  }

  SourceKind kind() const override { return SourceKind::kImageFolder; }

 private:
  std::vector<fs::path> files_;
  size_t next_ = 0;
};

// ---------------------------------------------------------------------------------------------
// A video file, frame by frame, in the caller's thread.

class VideoFileSource final : public FrameSource {
 public:
  VideoFileSource(cv::VideoCapture capture, SourceFrame first)
      : capture_(std::move(capture)), pending_(std::move(first)) {}

  core::Result<std::optional<SourceFrame>> Next() override {
    if (pending_) {
      std::optional<SourceFrame> first = std::move(pending_);
      pending_.reset();
      return first;
    }
    try {
      if (!capture_.read(mat_) || mat_.empty()) return std::optional<SourceFrame>();
      SourceFrame frame;
      frame.index = ++index_;
      frame.source_ms = capture_.get(cv::CAP_PROP_POS_MSEC);
      frame.image = GrayOf(mat_);
      return std::optional<SourceFrame>(std::move(frame));
    } catch (const cv::Exception& e) {
      return core::DataLossError("unreadable_frame", std::string("video: ") + e.what());
    }
  }

  SourceKind kind() const override { return SourceKind::kVideoFile; }

 private:
  cv::VideoCapture capture_;
  cv::Mat mat_;
  std::optional<SourceFrame> pending_;
  std::int64_t index_ = 0;
};

// ---------------------------------------------------------------------------------------------
// A device or a stream, read by its own thread that keeps the newest frame.

// Opens a live source; false when no backend could.
bool OpenLive(SourceKind kind, const std::string& spec, const FrameSourceOptions& options,
              cv::VideoCapture& capture) {
  if (kind == SourceKind::kDevice) {
    const bool is_index = std::all_of(spec.begin(), spec.end(), [](char c) {
      return std::isdigit(static_cast<unsigned char>(c)) != 0;
    });
    if (is_index) {
      capture.open(std::atoi(spec.c_str()), cv::CAP_V4L2);
    } else {
      capture.open(spec, cv::CAP_V4L2);
    }
    if (capture.isOpened() && options.device_fps > 0) {
      capture.set(cv::CAP_PROP_FPS, options.device_fps);
    }
    return capture.isOpened();
  }
  const std::vector<int> timeouts = {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, kStreamTimeoutMs,
                                     cv::CAP_PROP_READ_TIMEOUT_MSEC, kStreamTimeoutMs};
  if (capture.open(spec, cv::CAP_FFMPEG, timeouts)) return true;
  return capture.open(spec, cv::CAP_ANY);
}

class LiveSource final : public FrameSource {
 public:
  LiveSource(SourceKind kind, std::string spec, const FrameSourceOptions& options,
             cv::VideoCapture capture, SourceFrame first)
      : kind_(kind), spec_(std::move(spec)), options_(options), capture_(std::move(capture)) {
    latest_ = std::move(first);
    captured_ = 1;
    thread_ = std::thread([this] { Run(); });
  }
  ~LiveSource() override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      quit_ = true;
    }
    frame_ready_.notify_all();
    // A read in progress ends with its frame or its timeout (kStreamTimeoutMs for streams).
    thread_.join();
  }
  LiveSource(const LiveSource&) = delete;
  LiveSource& operator=(const LiveSource&) = delete;

  core::Result<std::optional<SourceFrame>> Next() override {
    std::unique_lock<std::mutex> lock(mu_);
    for (;;) {
      if (captured_ > returned_) {
        dropped_ += captured_ - returned_ - 1;
        returned_ = captured_;
        return std::optional<SourceFrame>(std::move(latest_));
      }
      if (!failure_.ok()) return failure_;
      if (options_.stop != nullptr && options_.stop->load()) {
        return core::CancelledError("stopped", "stopped");
      }
      frame_ready_.wait_for(lock, std::chrono::milliseconds(50));
    }
  }

  SourceKind kind() const override { return kind_; }
  std::int64_t dropped() const override {
    std::lock_guard<std::mutex> lock(mu_);
    return dropped_;
  }

 private:
  bool Quitting() {
    std::lock_guard<std::mutex> lock(mu_);
    return quit_;
  }

  // Sleeps up to `seconds`, waking early to quit; false when quitting.
  bool Pause(double seconds) {
    std::unique_lock<std::mutex> lock(mu_);
    return !frame_ready_.wait_for(lock, std::chrono::duration<double>(seconds),
                                  [this] { return quit_; });
  }

  // Reopens the source with back-off (0.2 s doubling to 2 s) for up to reconnect_s.
  bool Reconnect() {
    const auto deadline =
        SteadyClock::now() + std::chrono::duration_cast<SteadyClock::duration>(
                                 std::chrono::duration<double>(options_.reconnect_s));
    double delay_s = 0.2;
    while (SteadyClock::now() < deadline) {
      if (!Pause(delay_s)) return false;
      capture_.release();
      if (OpenLive(kind_, spec_, options_, capture_)) return true;
      delay_s = std::min(2 * delay_s, 2.0);
    }
    return false;
  }

  void Run() {
    cv::Mat mat;
    while (!Quitting()) {
      bool got = false;
      try {
        got = capture_.read(mat) && !mat.empty();
        if (got) {
          GrayImage image = GrayOf(mat);
          std::lock_guard<std::mutex> lock(mu_);
          latest_.image = std::move(image);
          latest_.index = captured_++;
          latest_.source_ms = UnixMs();
          latest_.file.clear();
        }
      } catch (const cv::Exception&) {
        got = false;
      }
      if (got) {
        frame_ready_.notify_all();
        continue;
      }
      bool reopened = false;
      try {
        reopened = Reconnect();
      } catch (const cv::Exception&) {
        reopened = false;
      }
      if (reopened) continue;
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (quit_) return;
        failure_ = core::UnavailableError(
            "source_lost", std::string(SourceKindName(kind_)) + " " + spec_ +
                               " stopped delivering frames and did not come back within " +
                               std::to_string(static_cast<int>(options_.reconnect_s)) + " s");
      }
      frame_ready_.notify_all();
      return;
    }
  }

  const SourceKind kind_;
  const std::string spec_;
  const FrameSourceOptions options_;
  cv::VideoCapture capture_;  // used by the reading thread only (after construction)
  std::thread thread_;

  mutable std::mutex mu_;
  std::condition_variable frame_ready_;
  SourceFrame latest_;         // GUARDED_BY(mu_)
  std::int64_t captured_ = 0;  // GUARDED_BY(mu_): frames read so far
  std::int64_t returned_ = 0;  // GUARDED_BY(mu_): captured_ when Next last returned
  std::int64_t dropped_ = 0;   // GUARDED_BY(mu_)
  core::Status failure_;       // GUARDED_BY(mu_)
  bool quit_ = false;          // GUARDED_BY(mu_)
};

core::Result<std::unique_ptr<FrameSource>> OpenFolder(const fs::path& path) {
  std::vector<fs::path> files;
  std::error_code error;
  for (fs::directory_iterator it(path, error), end; !error && it != end; it.increment(error)) {
    const std::string name = it->path().filename().string();
    if (name.empty() || name[0] == '.') continue;
    if (it->is_regular_file(error) && IsImageFile(it->path())) files.push_back(it->path());
  }
  if (error) return Unreadable(path.string() + ": cannot list the folder: " + error.message());
  if (files.empty()) {
    return core::NotFoundError("no_images",
                               path.string() + " has no .png, .jpg, .pgm or .bmp files");
  }
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    return a.filename().string() < b.filename().string();
  });
  return std::unique_ptr<FrameSource>(std::make_unique<FolderSource>(std::move(files)));
}

core::Result<std::unique_ptr<FrameSource>> OpenVideoFile(const std::string& path) {
  cv::VideoCapture capture;
  if (!capture.open(path, cv::CAP_FFMPEG)) capture.open(path, cv::CAP_ANY);
  cv::Mat mat;
  if (!capture.isOpened() || !capture.read(mat) || mat.empty()) {
    return Unreadable(path + ": not a video file OpenCV can read (FFmpeg)");
  }
  SourceFrame first;
  first.index = 0;
  first.source_ms = capture.get(cv::CAP_PROP_POS_MSEC);
  first.image = GrayOf(mat);
  return std::unique_ptr<FrameSource>(
      std::make_unique<VideoFileSource>(std::move(capture), std::move(first)));
}

core::Result<std::unique_ptr<FrameSource>> OpenLiveSource(SourceKind kind, const std::string& spec,
                                                          const FrameSourceOptions& options) {
  cv::VideoCapture capture;
  cv::Mat mat;
  const char* what = kind == SourceKind::kDevice ? "camera device" : "stream";
  if (!OpenLive(kind, spec, options, capture)) {
    return Unreadable("cannot open " + std::string(what) + " " + spec);
  }
  if (!capture.read(mat) || mat.empty()) {
    return Unreadable(std::string(what) + " " + spec + " opened but delivered no frame");
  }
  SourceFrame first;
  first.index = 0;
  first.source_ms = UnixMs();
  first.image = GrayOf(mat);
  return std::unique_ptr<FrameSource>(
      std::make_unique<LiveSource>(kind, spec, options, std::move(capture), std::move(first)));
}

}  // namespace

std::string_view SourceKindName(SourceKind kind) {
  switch (kind) {
    case SourceKind::kDevice:
      return "device";
    case SourceKind::kVideoFile:
      return "video";
    case SourceKind::kStream:
      return "stream";
    case SourceKind::kImageFolder:
      return "folder";
  }
  return "source";
}

core::Result<std::unique_ptr<FrameSource>> OpenFrameSource(const std::string& spec,
                                                           const FrameSourceOptions& options) {
  if (spec.empty()) return core::InvalidArgumentError("source", "the source is empty");
  QuietOpenCv();
  const bool is_index = std::all_of(spec.begin(), spec.end(), [](char c) {
    return std::isdigit(static_cast<unsigned char>(c)) != 0;
  });
  try {
    if (spec.find("://") != std::string::npos) {
      return OpenLiveSource(SourceKind::kStream, spec, options);
    }
    std::error_code error;
    const fs::path path(spec);
    if (!is_index && !fs::exists(path, error)) {
      return core::NotFoundError("source_not_found", spec + ": no such file, folder or device");
    }
    if (is_index || spec.rfind("/dev/", 0) == 0) {
      return OpenLiveSource(SourceKind::kDevice, spec, options);
    }
    if (fs::is_directory(path, error)) return OpenFolder(path);
    if (IsImageFile(path)) {
      return std::unique_ptr<FrameSource>(
          std::make_unique<FolderSource>(std::vector<fs::path>{path}));
    }
    return OpenVideoFile(spec);
  } catch (const cv::Exception& e) {
    return Unreadable(spec + ": " + e.what());
  }
}

std::string_view FrameEncodingName(FrameEncoding encoding) {
  switch (encoding) {
    case FrameEncoding::kPng:
      return "png";
    case FrameEncoding::kJpeg:
      return "jpeg";
    case FrameEncoding::kRawGray:
      return "gray";
  }
  return "png";
}

std::optional<FrameEncoding> FrameEncodingFromName(std::string_view name) {
  if (name == "png") return FrameEncoding::kPng;
  if (name == "jpeg" || name == "jpg") return FrameEncoding::kJpeg;
  if (name == "gray" || name == "raw") return FrameEncoding::kRawGray;
  return std::nullopt;
}

core::Result<std::string> EncodedFrame(GrayView image, FrameEncoding encoding) {
  if (image.empty()) return core::InvalidArgumentError("bad_image", "the image is empty");
  if (encoding == FrameEncoding::kRawGray) {
    std::string bytes(static_cast<size_t>(image.width) * image.height, '\0');
    for (int v = 0; v < image.height; ++v) {
      std::memcpy(&bytes[static_cast<size_t>(v) * image.width],
                  image.data + static_cast<size_t>(v) * image.stride,
                  static_cast<size_t>(image.width));
    }
    return bytes;
  }
  // On a 1280 x 960 camera frame level 1 with run-length matches took 20 % less time than plain
  // level 1 and 45 % less than level 3, for 15 % fewer bytes (flat areas still shrink).
  static const std::vector<int> kPngParams = {
      cv::IMWRITE_PNG_COMPRESSION, 1, cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE};
  try {
    const cv::Mat mat(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.data),
                      static_cast<size_t>(image.stride));
    std::vector<uchar> bytes;
    const bool encoded = encoding == FrameEncoding::kPng
                             ? cv::imencode(".png", mat, bytes, kPngParams)
                             : cv::imencode(".jpg", mat, bytes, {cv::IMWRITE_JPEG_QUALITY, 90});
    if (!encoded) {
      return core::InternalError("encode_failed", "OpenCV could not encode the frame");
    }
    return std::string(bytes.begin(), bytes.end());
  } catch (const cv::Exception& e) {
    return core::InternalError("encode_failed", e.what());
  }
}

}  // namespace posedb::vision
