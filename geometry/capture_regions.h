#pragma once

#include <vector>

#include "geometry/polyhedron.h"
#include "geometry/stable_poses.h"

// Quasi-static capture regions on the sphere of orientations (docs/ALGORITHMS.md section 3): the
// exact fraction of starting orientations that roll down into each resting face. Internal to
// geometry/.
namespace posedb::geometry {

struct FlowSetup {
  // sink[f]: the motion ends at face f (a stable face).
  std::vector<bool> sink;
};

struct FlowResult {
  // Per face: the fraction of the sphere whose motion ends at that face (0 unless a sink).
  std::vector<double> probability;
  // Per face: the sink its normal flows to, or -1 when the motion could not be followed.
  std::vector<int> outcome;
  // Fraction of the sphere whose motion could not be followed (numerical trouble): ~0.
  double lost = 0;
};

// Follows the gradient flow of the COM height exactly: vertex regions are spherical polygons
// in which the flow is radial from a_v; their boundary arcs are valleys or crossings; capture
// regions are unions of lune-clipped vertex regions whose areas follow from Girard's theorem.
// Deterministic; O(number of arcs x breakpoints).
FlowResult QuasiStaticFlow(const ConvexPolyhedron& polyhedron, const PolyhedronTopology& topology,
                           const FlowSetup& setup);

// Minima (given as `stable`), saddles (edges balanced strictly inside their arc) and maxima
// (vertices whose direction from the COM lies strictly inside their normal cone).
EquilibriumCounts CountEquilibria(const ConvexPolyhedron& polyhedron,
                                  const PolyhedronTopology& topology,
                                  const std::vector<bool>& stable);

}  // namespace posedb::geometry
