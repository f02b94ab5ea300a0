#pragma once

#include <vector>

#include "geometry/mesh.h"

// Welding, clean-up and topology of triangle meshes.
namespace posedb::geometry {

// Merges vertices with bit-identical coordinates (-0 equals +0), keeping first-seen order, and
// drops triangles that then repeat a vertex. Expected O(n). Returns the number of dropped
// triangles through `dropped_triangles` when it is not null.
TriangleMesh WeldVertices(const TriangleMesh& mesh, int* dropped_triangles = nullptr);

// Counts edges by use (boundary, manifold, non-manifold), misoriented edges, connected bodies,
// and zero-area triangles, and fills the topology fields of a report (vertices, triangles,
// bodies, *_edges, closed, oriented, watertight). O(n log n).
MeshReport AnalyzeTopology(const TriangleMesh& mesh);

// Flips triangles so that every body of a closed mesh is consistently oriented with outward
// normals (voids inside another body inward), when it can be decided. Returns the number of
// triangles flipped. Bodies with boundary or non-manifold edges are left as they are.
int OrientOutward(TriangleMesh& mesh);

}  // namespace posedb::geometry
