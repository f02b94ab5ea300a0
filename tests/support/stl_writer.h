#pragma once

#include <string>

#include "geometry/mesh.h"

// STL, OBJ and PLY encoding of test meshes, so tests and benchmarks load real files through
// the real loader.
namespace posedb::testing {

// Binary STL bytes (float32 coordinates, facet normals from the winding).
std::string EncodeBinaryStl(const geometry::TriangleMesh& mesh);
// ASCII STL text.
std::string EncodeAsciiStl(const geometry::TriangleMesh& mesh, const std::string& name = "part");

// Wavefront OBJ text: `v x y z` per vertex (9 significant digits), `f a b c` (1-based).
std::string EncodeObj(const geometry::TriangleMesh& mesh);

enum class PlyEncoding { kAscii, kBinaryLittleEndian };
// PLY 1.0: vertex x y z as float, face as `list uchar int vertex_indices`.
std::string EncodePly(const geometry::TriangleMesh& mesh, PlyEncoding encoding);

void WriteBinaryStl(const std::string& path, const geometry::TriangleMesh& mesh);
void WriteAsciiStl(const std::string& path, const geometry::TriangleMesh& mesh);

}  // namespace posedb::testing
