#pragma once

#include <functional>
#include <future>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/result.h"
#include "geometry/convex_hull.h"
#include "geometry/mass_properties.h"
#include "geometry/mesh.h"
#include "geometry/stable_poses.h"

// The geometry pipeline for one part: mass properties, hull, stable poses (docs/DESIGN.md section
// 2, steps 2-9). The CLI, the jobs and the tests all call this.
namespace posedb::geometry {

struct PartOptions {
  double density_kg_per_m3 = kDefaultDensityKgPerM3;
  PoseOptions poses;
  // Polled between the steps; returning true stops the analysis with kCancelled "cancelled",
  // so that a job told to stop does not run on for seconds (docs/DESIGN.md section 6).
  std::function<bool()> cancelled;
};

struct PartTimings {
  double mass_ms = 0;
  double hull_ms = 0;
  double poses_ms = 0;
};

struct PartAnalysis {
  LoadedMesh loaded;  // mesh as analysed (oriented outward where that could be decided)
  MassProperties mass;
  // From a CAD file whose exact B-rep mass properties are in `mass`: the tessellation's own,
  // beside them, to show the tessellation's error.
  std::optional<MassProperties> mesh_mass;
  ConvexHull hull;
  PoseAnalysis poses;
  std::vector<std::string> warnings;  // mesh report warnings plus those of each step
  PartTimings timings;
};

// Runs the pipeline on a loaded mesh. A mesh that does not bound a solid (open, non-manifold
// beyond repair) takes its mass properties from the hull, with a warning. A CAD file's closed
// solid takes them from its B-rep (loaded.brep, exact), with the mesh's beside them; a CAD file
// without a closed solid is treated as an open mesh. Errors come from the
// steps: zero_volume, com_outside_hull, invalid options; kCancelled "cancelled" when
// options.cancelled said so. Thread-safe.
core::Result<PartAnalysis> AnalyzePart(LoadedMesh loaded, const PartOptions& options);

// A convex hull under way on another thread, and the milliseconds it took.
using PendingHull = std::future<std::pair<core::Result<ConvexHull>, double>>;

// Starts ConvexHullOf(vertices) on another thread (std::async).
PendingHull StartHull(std::vector<Eigen::Vector3d> vertices);

// AnalyzePart with the hull of exactly `loaded.mesh.vertices` already started, for callers that
// start it before the mesh is complete (LoadOptions::on_vertices). Thread-safe.
core::Result<PartAnalysis> AnalyzePart(LoadedMesh loaded, const PartOptions& options,
                                       PendingHull hull);

}  // namespace posedb::geometry
