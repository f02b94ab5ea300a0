#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

// Triangle meshes in the model frame M (the uploaded file's coordinates, scaled to mm).
namespace posedb::geometry {

using Triangle = std::array<int, 3>;

// Indexed triangles. A triangle's vertices are counter-clockwise seen from outside when the
// mesh is consistently oriented. Indices are valid (0 <= i < vertices.size()).
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;  // p_M, mm
  std::vector<Triangle> triangles;
};

// What the loader and the topology analysis found out about a mesh.
struct MeshReport {
  std::string format;            // "stl", "obj", ... as detected
  int input_triangles = 0;       // triangles as the file gave them, before clean-up
  int vertices = 0;              // after welding equal positions
  int triangles = 0;             // after dropping triangles with a repeated vertex
  int degenerate_triangles = 0;  // dropped (repeated vertex) or of zero area
  int bodies = 0;                // connected components (triangles sharing a vertex)
  int boundary_edges = 0;        // edges used by one triangle
  int nonmanifold_edges = 0;     // edges used by more than two triangles
  int misoriented_edges = 0;     // two-triangle edges traversed twice in the same direction
  int flipped_triangles = 0;     // reversed by the loader to face outward (OrientOutward)
  bool closed = false;           // no boundary and no non-manifold edge
  bool oriented = false;         // closed, every edge traversed once each way, volume > 0
  bool watertight = false;       // closed and oriented: the mesh bounds a solid as it stands
  std::vector<std::string> warnings;
};

// A mesh as loaded: geometry plus its report.
struct LoadedMesh {
  TriangleMesh mesh;
  MeshReport report;
};

}  // namespace posedb::geometry
