// Drop-test throughput: 5,000 drops per iteration onto the plane (physics::RunDropTest, the
// whole run: body, simulation on the given threads, classification), for hulls of about
// 100 and 500 vertices. Usage: drop_benchmark [benchmark flags]
//
// Reports drops_per_s (wall clock), drops_per_cpu_s (process CPU time over all threads: what a
// core does when nothing else competes for it), and the mean solver steps and simulated seconds
// per drop.
#include <ctime>
#include <string>

#include <benchmark/benchmark.h>

#include "geometry/part_analysis.h"
#include "physics/drop_statistics.h"
#include "tests/support/shapes.h"

namespace {

using posedb::geometry::PartAnalysis;

constexpr int kDrops = 5000;

// The parts, analysed once: cylinders whose hulls have 100 and 500 vertices, and a box.
const PartAnalysis& Part(int which) {
  static const auto make = [](posedb::geometry::TriangleMesh mesh) {
    posedb::geometry::LoadedMesh loaded;
    loaded.mesh = std::move(mesh);
    return *posedb::geometry::AnalyzePart(std::move(loaded), {});
  };
  static const PartAnalysis box = make(posedb::testing::Box(30, 20, 10));
  static const PartAnalysis cylinder_100 = make(posedb::testing::Cylinder(10, 30, 50));
  static const PartAnalysis cylinder_500 = make(posedb::testing::Cylinder(10, 30, 250));
  return which == 100 ? cylinder_100 : which == 500 ? cylinder_500 : box;
}

// state.range(0): hull kind (8: box, 100, 500 vertices); state.range(1): threads.
void BM_Drops(benchmark::State& state) {
  const PartAnalysis& part = Part(static_cast<int>(state.range(0)));
  posedb::physics::DropParams params;
  params.drops = kDrops;
  posedb::physics::RunControl control;
  control.threads = static_cast<int>(state.range(1));
  double steps = 0;
  double simulated_s = 0;
  double cpu_s = 0;
  for (auto _ : state) {
    const std::clock_t cpu_start = std::clock();
    auto result =
        posedb::physics::RunDropTest(part.hull, part.mass, part.poses.poses, params, control);
    if (!result.ok()) {
      state.SkipWithError(result.status().ToString().c_str());
      return;
    }
    cpu_s += static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;
    steps = result->mean_steps;
    simulated_s = result->mean_simulated_s;
    benchmark::DoNotOptimize(result->poses.data());
  }
  state.counters["hull_vertices"] = static_cast<double>(part.hull.vertices.size());
  state.counters["threads"] = static_cast<double>(control.threads);
  state.counters["drops_per_s"] = benchmark::Counter(static_cast<double>(kDrops),
                                                     benchmark::Counter::kIsIterationInvariantRate);
  state.counters["drops_per_cpu_s"] =
      cpu_s > 0 ? static_cast<double>(kDrops) * static_cast<double>(state.iterations()) / cpu_s
                : 0.0;
  state.counters["steps_per_drop"] = steps;
  state.counters["sim_s_per_drop"] = simulated_s;
}

BENCHMARK(BM_Drops)
    ->ArgNames({"hull", "threads"})
    ->ArgsProduct({{8, 100, 500}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
