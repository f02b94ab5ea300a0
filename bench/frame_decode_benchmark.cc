// frame_decode_benchmark: vision::DecodeFrame and vision::RawFrame on a realistic camera frame
// (bench/RESULTS.md, section "Match frame reading and decoding"), one thread, warm.
//
// The frame is the synthetic robot cell of tests/vision/segment_scene.h (seven shaded parts, an
// illumination ramp, sensor noise sigma 3, blur 1 px) at 1280 x 960 and 640 x 480: noise is what
// makes a camera's PNG large and slow, so a flat test pattern would flatter every codec. It is
// encoded as a camera or OpenCV writes it: PNG with OpenCV's defaults (zlib level 1, the Sub
// filter, the RLE strategy), PNG at zlib level 6 (libpng's and most tools' default: adaptive
// filters) and level 1 (adaptive filters), JPEG quality 90, gray or colour (the gray frame in
// all three channels), and raw 8-bit gray.
//
// usage: frame_decode_benchmark [Google Benchmark flags]
//        frame_decode_benchmark --write-frames DIR   (the frames as files, for
//                                                     bench/match_frames.sh)
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/vision/segment_scene.h"
#include "vision/frame_io.h"

namespace {

using namespace posedb;  // NOLINT: a benchmark's main file

// How the frame is written; the names are the benchmarks' and the files' names.
struct Format {
  const char* name;
  const char* extension;
  bool colour;
  std::vector<int> params;  // cv::imencode's; empty for raw gray
};

const std::vector<Format>& Formats() {
  static const std::vector<Format> formats = {
      {"png_opencv", "png", false, {}},
      {"png_l6", "png", false, {cv::IMWRITE_PNG_COMPRESSION, 6}},
      {"png_l1", "png", false, {cv::IMWRITE_PNG_COMPRESSION, 1}},
      {"jpeg_q90", "jpg", false, {cv::IMWRITE_JPEG_QUALITY, 90}},
      {"raw", "gray", false, {}},
      {"png_l6_rgb", "png", true, {cv::IMWRITE_PNG_COMPRESSION, 6}},
      {"jpeg_q90_rgb", "jpg", true, {cv::IMWRITE_JPEG_QUALITY, 90}},
  };
  return formats;
}

constexpr int kSizes[][2] = {{1280, 960}, {640, 480}};

const vision::GrayImage& Frame(int size) {
  static const vision::GrayImage frames[] = {
      testing::MakeScene(testing::CellSpec(kSizes[0][0], kSizes[0][1]), 7).frame,
      testing::MakeScene(testing::CellSpec(kSizes[1][0], kSizes[1][1]), 7).frame,
  };
  return frames[size];
}

// The frame's bytes in `format`: OpenCV's encoders, as a camera application would use them.
std::string Encoded(const Format& format, const vision::GrayImage& frame) {
  if (format.params.empty() && std::strcmp(format.extension, "gray") == 0) {
    return std::string(frame.pixels.begin(), frame.pixels.end());
  }
  cv::Mat gray(frame.height, frame.width, CV_8UC1, const_cast<std::uint8_t*>(frame.pixels.data()));
  cv::Mat image = gray;
  if (format.colour) cv::cvtColor(gray, image, cv::COLOR_GRAY2BGR);
  std::vector<std::uint8_t> bytes;
  cv::imencode(std::string(".") + format.extension, image, bytes, format.params);
  return std::string(bytes.begin(), bytes.end());
}

void BM_Decode(benchmark::State& state) {
  const Format& format = Formats()[static_cast<size_t>(state.range(0))];
  const vision::GrayImage& frame = Frame(static_cast<int>(state.range(1)));
  const std::string bytes = Encoded(format, frame);
  const bool raw = std::strcmp(format.extension, "gray") == 0;
  for (auto _ : state) {
    if (raw) {
      auto view = vision::RawFrame(bytes, frame.width, frame.height);
      benchmark::DoNotOptimize(view);
      continue;
    }
    auto decoded = vision::DecodeFrame(bytes);
    if (!decoded.ok()) {
      state.SkipWithError(decoded.status().ToString().c_str());
      return;
    }
    benchmark::DoNotOptimize(decoded);
  }
  state.SetLabel(std::string(format.name) + " " + std::to_string(frame.width) + "x" +
                 std::to_string(frame.height));
  state.counters["kB"] = static_cast<double>(bytes.size()) / 1000;
}

void Arguments(benchmark::internal::Benchmark* b) {
  b->ArgNames({"format", "size"});
  for (int size = 0; size < 2; ++size) {
    for (int format = 0; format < static_cast<int>(Formats().size()); ++format) {
      // Colour only at the cell camera's size.
      if (Formats()[format].colour && size != 0) continue;
      b->Args({format, size});
    }
  }
}

BENCHMARK(BM_Decode)
    ->Apply(Arguments)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.3)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

// Writes every format and size as DIR/<format>-<width>x<height>.<extension>.
int WriteFrames(const std::string& dir) {
  for (int size = 0; size < 2; ++size) {
    const vision::GrayImage& frame = Frame(size);
    for (const Format& format : Formats()) {
      const std::string path = dir + "/" + format.name + "-" + std::to_string(frame.width) + "x" +
                               std::to_string(frame.height) + "." + format.extension;
      std::ofstream(path, std::ios::binary) << Encoded(format, frame);
      std::printf("%s\n", path.c_str());
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--write-frames") return WriteFrames(argv[2]);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
