// In-process timing of load (from memory), mass properties, hull and poses per mesh.
// Usage: poses_benchmark --mesh-dir=DIR [benchmark flags]
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "geometry/mesh_io.h"
#include "geometry/part_analysis.h"
#include "tests/support/test_paths.h"

namespace {

void BM_LoadAndAnalyze(benchmark::State& state, const std::string& path) {
  const std::string bytes = posedb::testing::ReadFileBytes(path);
  posedb::geometry::LoadOptions options;
  options.format_hint = "stl";
  int vertices = 0, hull_vertices = 0, poses = 0;
  for (auto _ : state) {
    auto loaded = posedb::geometry::ReadMeshFromMemory(bytes, options);
    if (!loaded.ok()) {
      state.SkipWithError(loaded.status().ToString().c_str());
      return;
    }
    vertices = loaded->report.vertices;
    auto analysis = posedb::geometry::AnalyzePart(std::move(*loaded), {});
    if (!analysis.ok()) {
      state.SkipWithError(analysis.status().ToString().c_str());
      return;
    }
    hull_vertices = static_cast<int>(analysis->hull.vertices.size());
    poses = static_cast<int>(analysis->poses.poses.size());
    benchmark::DoNotOptimize(analysis->poses.poses.data());
  }
  state.counters["vertices"] = vertices;
  state.counters["hull_vertices"] = hull_vertices;
  state.counters["poses"] = poses;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = "bench-meshes";
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (std::strncmp(argv[i], "--mesh-dir=", 11) == 0) {
      dir = argv[i] + 11;
    } else {
      rest.push_back(argv[i]);
    }
  }
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() == ".stl") files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  for (const std::string& file : files) {
    benchmark::RegisterBenchmark(std::filesystem::path(file).stem().c_str(), BM_LoadAndAnalyze,
                                 file)
        ->Unit(benchmark::kMillisecond);
  }
  int rest_argc = static_cast<int>(rest.size());
  benchmark::Initialize(&rest_argc, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
