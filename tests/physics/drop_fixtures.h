#pragma once

#include <vector>

#include <gtest/gtest.h>

#include "geometry/part_analysis.h"
#include "physics/drop_statistics.h"

// Shared set-up of the physics tests: a part analysed by the geometry core, dropped.
namespace posedb::physics::testing {

inline geometry::PartAnalysis Analyzed(const geometry::TriangleMesh& mesh) {
  geometry::LoadedMesh loaded;
  loaded.mesh = mesh;
  auto analysis = geometry::AnalyzePart(std::move(loaded), {});
  EXPECT_TRUE(analysis.ok()) << analysis.status();
  return analysis.ok() ? std::move(*analysis) : geometry::PartAnalysis{};
}

inline DropParams Params(int drops, double restitution = 0, std::uint64_t seed = 1) {
  DropParams params;
  params.drops = drops;
  params.restitution = restitution;
  params.seed = seed;
  return params;
}

// Runs the drop test on `poses` (the part's own by default); fails the test on an error.
inline DropResult Dropped(const geometry::PartAnalysis& part, const DropParams& params,
                          int threads = 2, const std::vector<geometry::Pose>* poses = nullptr) {
  RunControl control;
  control.threads = threads;
  auto result =
      RunDropTest(part.hull, part.mass, poses ? *poses : part.poses.poses, params, control);
  EXPECT_TRUE(result.ok()) << result.status();
  return result.ok() ? std::move(*result) : DropResult{};
}

inline int TotalCount(const DropResult& result) {
  int total = 0;
  for (const PoseCount& p : result.poses) total += p.count;
  for (const UnmatchedCluster& u : result.unmatched) total += u.count;
  return total;
}

}  // namespace posedb::physics::testing
