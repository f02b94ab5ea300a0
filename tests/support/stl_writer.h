#pragma once

#include <string>

#include "geometry/mesh.h"

// STL encoding of test meshes, so tests load real files through the real loader.
namespace posedb::testing {

// Binary STL bytes (float32 coordinates, facet normals from the winding).
std::string EncodeBinaryStl(const geometry::TriangleMesh& mesh);
// ASCII STL text.
std::string EncodeAsciiStl(const geometry::TriangleMesh& mesh, const std::string& name = "part");

void WriteBinaryStl(const std::string& path, const geometry::TriangleMesh& mesh);
void WriteAsciiStl(const std::string& path, const geometry::TriangleMesh& mesh);

}  // namespace posedb::testing
