#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

#include "core/result.h"
#include "geometry/mesh.h"

// The convex hull of a point set (a quickhull over CGAL's exact orientation predicate behind
// this interface: the only file that includes CGAL is convex_hull.cc).
namespace posedb::geometry {

struct ConvexHull {
  std::vector<Eigen::Vector3d> vertices;  // p_M, mm: the extreme points only (corners)
  std::vector<int> source_index;          // index of each hull vertex in the input points
  std::vector<Triangle> triangles;        // outward, counter-clockwise seen from outside
};

// Convex hull of `points` with the extreme points as vertices (as qhull and the paper count
// hull vertices): points inside a face or an edge, also within float round-off, are not
// vertices. Duplicates are allowed. kInvalidContent "zero_volume" when the points span less
// than three dimensions (fewer than four points, all collinear or coplanar, relative to their
// extent). O(n log n) expected, also with many coplanar points. Thread-safe.
core::Result<ConvexHull> ConvexHullOf(std::span<const Eigen::Vector3d> points);

// The triangles of the surface of conv(points), indices into `points`, outward (counter-
// clockwise seen from outside), in no canonical order. Points on the surface (inside a face or
// an edge) may be vertices too; of equal points the first is used. Faster than ConvexHullOf
// where most points are extreme (no pre-filter, no canonical form): for the polar dual of a
// hull's face planes. kInvalidContent "zero_volume" or "non_finite" as ConvexHullOf.
// Deterministic for a given input order. Thread-safe.
core::Result<std::vector<Triangle>> HullSurfaceTriangles(std::span<const Eigen::Vector3d> points);

namespace internal {
// ConvexHullOf as it was before issue 18's own quickhull: CGAL's hull surface (convex_hull_3,
// or Triangulation_3 where many points lie on an axis-aligned extreme plane), each triangle
// judged by its own rounded plane in the corner pass. The tests' reference; same contract.
core::Result<ConvexHull> ConvexHullOfByCgal(std::span<const Eigen::Vector3d> points);
// CGAL's hull surface with ConvexHullOf's corner pass (triangles judged by their exactly planar
// faces): where the old rule was misled by a sliver triangle, the reference for the quickhull.
core::Result<ConvexHull> ConvexHullOfByCgalWithPlanarFaces(std::span<const Eigen::Vector3d> points);
}  // namespace internal

}  // namespace posedb::geometry
