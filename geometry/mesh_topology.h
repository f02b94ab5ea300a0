#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "geometry/mesh.h"

// Welding, clean-up and topology of triangle meshes.
namespace posedb::geometry {

// Merges vertices with bit-identical coordinates (-0 equals +0), keeping first-seen order, and
// drops triangles that then repeat a vertex (or have an index out of range). Vertices that no
// kept triangle uses are removed, so a stray point cannot widen the hull. Expected O(n) (one
// hash table). Returns the number of dropped triangles through `dropped_triangles` when it is
// not null. Thread-safe.
TriangleMesh WeldVertices(const TriangleMesh& mesh, int* dropped_triangles = nullptr);

// WeldVertices' table, for callers that produce positions one at a time (the loader welds
// while it reads, without a copy of the unwelded soup). Add returns the index of a position
// among the distinct ones so far, in first-seen order; bit-identical coordinates (-0 equals
// +0) are one position. Expected O(1) per call. Thread-compatible.
class PositionWelder {
 public:
  explicit PositionWelder(std::size_t expected_positions = 0);
  int Add(const Eigen::Vector3d& p);
  const std::vector<Eigen::Vector3d>& positions() const { return positions_; }
  int size() const { return static_cast<int>(positions_.size()); }
  // Hands over the distinct positions; the welder starts empty again.
  std::vector<Eigen::Vector3d> TakePositions();

 private:
  void Rehash(std::size_t capacity);

  // Per slot: the index into positions_ (-1 when empty) and the hash's low 32 bits, so that
  // a probe reads positions_ only when the tags agree (an STL repeats each position about six
  // times: most adds are hits, and most collisions end at the tag).
  std::vector<std::int32_t> slots_;
  std::vector<std::uint32_t> tags_;
  std::vector<Eigen::Vector3d> positions_;
  std::size_t mask_ = 0;
  int shift_ = 0;
};

// The mesh without the vertices that no triangle uses, the others keeping their order.
TriangleMesh WithoutUnusedVertices(TriangleMesh mesh);

// Counts edges by use (boundary, manifold, non-manifold), misoriented edges, connected bodies,
// and zero-area triangles, and fills the topology fields of a report (vertices, triangles,
// degenerate_triangles, bodies, *_edges, closed, oriented, watertight). `oriented` also needs
// a positive total signed volume (normals outward), as in the test manifest. Triangle indices
// must be valid. O(n) plus small per-vertex sorts. Thread-safe.
MeshReport AnalyzeTopology(const TriangleMesh& mesh);

// Signed volume enclosed by the triangles (divergence theorem); positive for a closed mesh with
// outward normals. mm^3.
double SignedVolume(const TriangleMesh& mesh);

// Flips triangles so that every body of a closed mesh is consistently oriented with outward
// normals (voids inside another body inward), when it can be decided. Returns the number of
// triangles flipped. Works per shell (triangles connected through edges that exactly two
// triangles use): a shell with a boundary or non-manifold edge, or one that cannot be oriented
// consistently (a Klein bottle), is left as it is. A shell nested inside an odd number of other
// closed shells is a void (negative volume), otherwise an outer shell (positive): decided by
// bounding boxes and ray parity. Thread-compatible (mutates `mesh` only).
int OrientOutward(TriangleMesh& mesh);

// OrientOutward, then AnalyzeTopology of the result, sharing one pass over the edges (what the
// loader does). The report's flipped_triangles holds OrientOutward's count.
MeshReport OrientOutwardAndAnalyze(TriangleMesh& mesh);

}  // namespace posedb::geometry
