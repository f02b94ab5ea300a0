// In-process timing per mesh file of make_bench_meshes: the load alone (parse, weld,
// topology, from memory) and the load with the analysis (mass properties, hull, poses), each
// through posedb's readers (`built_in`) and through assimp alone (`assimp`, the loader before
// issue 18), so one run gives both and their ratio.
// Usage: poses_benchmark --mesh-dir=DIR [benchmark flags]
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include "geometry/mesh_io.h"
#include "geometry/part_analysis.h"
#include "tests/support/test_paths.h"

namespace {

enum class Stage { kLoad, kLoadAndAnalyze };

posedb::geometry::LoadOptions OptionsFor(const std::string& path,
                                         posedb::geometry::MeshReaders readers) {
  posedb::geometry::LoadOptions options;
  options.format_hint = std::filesystem::path(path).extension().string().substr(1);
  options.readers = readers;
  return options;
}

void BM_Mesh(benchmark::State& state, const std::string& path, Stage stage,
             posedb::geometry::MeshReaders readers) {
  const std::string bytes = posedb::testing::ReadFileBytes(path);
  const posedb::geometry::LoadOptions options = OptionsFor(path, readers);
  int vertices = 0, hull_vertices = 0, poses = 0;
  for (auto _ : state) {
    auto loaded = posedb::geometry::ReadMeshFromMemory(bytes, options);
    if (!loaded.ok()) {
      state.SkipWithError(loaded.status().ToString().c_str());
      return;
    }
    vertices = loaded->report.vertices;
    if (stage == Stage::kLoad) {
      benchmark::DoNotOptimize(loaded->mesh.vertices.data());
      continue;
    }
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
  if (stage == Stage::kLoadAndAnalyze) {
    state.counters["hull_vertices"] = hull_vertices;
    state.counters["poses"] = poses;
  }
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
    const std::string extension = entry.path().extension().string();
    if (extension == ".stl" || extension == ".obj" || extension == ".ply") {
      files.push_back(entry.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  using posedb::geometry::MeshReaders;
  for (const std::string& file : files) {
    const std::string name = std::filesystem::path(file).filename().string();
    for (const auto& [stage, stage_name] :
         {std::pair{Stage::kLoad, "/load"}, std::pair{Stage::kLoadAndAnalyze, "/analyze"}}) {
      for (const auto& [readers, readers_name] :
           {std::pair{MeshReaders::kBuiltInFirst, "/built_in"},
            std::pair{MeshReaders::kAssimpOnly, "/assimp"}}) {
        benchmark::RegisterBenchmark((name + stage_name + readers_name).c_str(), BM_Mesh, file,
                                     stage, readers)
            ->Unit(benchmark::kMillisecond);
      }
    }
  }
  int rest_argc = static_cast<int>(rest.size());
  benchmark::Initialize(&rest_argc, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
