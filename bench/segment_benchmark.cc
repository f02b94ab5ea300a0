// Segmentation timings (vision::Segment) on a synthetic 1280 x 960 robot-cell frame
// (tests/vision/segment_scene.h: seven shaded parts, dust specks, an illumination ramp, noise
// sigma 3, blur 1 px, gain 0.9 between the empty table and the frame), one thread, warm:
// without a background (Otsu on the frame) and with the registered empty table.
//
// usage: segment_benchmark [--benchmark_repetitions=N ...]   (Google Benchmark flags)
#include <cstdio>
#include <cstdlib>

#include <benchmark/benchmark.h>

#include "tests/vision/segment_scene.h"
#include "vision/segment.h"

namespace posedb::vision {
namespace {

const testing::Scene& Cell() {
  static const testing::Scene scene = [] {
    testing::SceneSpec spec = testing::CellSpec(1280, 960);
    spec.gain = 0.9;
    return testing::MakeScene(spec, 7);
  }();
  return scene;
}

void BM_Segment(benchmark::State& state) {
  const testing::Scene& scene = Cell();
  SegmentOptions options;
  if (state.range(0) != 0) options.background = scene.background;
  size_t blobs = 0;
  for (auto _ : state) {
    auto seg = Segment(scene.frame, options);
    if (!seg.ok()) {
      state.SkipWithError(seg.status().ToString().c_str());
      return;
    }
    blobs = seg->blobs.size();
    benchmark::DoNotOptimize(seg);
  }
  state.counters["blobs"] = static_cast<double>(blobs);
}

BENCHMARK(BM_Segment)
    ->ArgName("background")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5)
    ->Repetitions(7)
    ->ReportAggregatesOnly(true);

}  // namespace
}  // namespace posedb::vision

BENCHMARK_MAIN();
