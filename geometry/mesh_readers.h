#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

// posedb's own readers for the plain formats users upload most (STL, OBJ, PLY), faster than
// assimp's; geometry/mesh_io.cc tries them first and hands anything they do not take to assimp.
namespace posedb::geometry {

// A mesh as a file states it, before welding: positions in the file's unit, rounded to float
// as assimp rounds them (so that both readers weld the same corners), and triangles of
// indices into them (polygons fan-triangulated).
struct MeshSoup {
  std::vector<std::array<float, 3>> positions;
  // Empty for STL: there the positions are taken three at a time, one facet each.
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::size_t TriangleCount() const {
    return triangles.empty() ? positions.size() / 3 : triangles.size();
  }
};

// Each reader returns the soup of a file it reads completely, or nullopt when the file is
// anything else: another format, a feature the reader leaves to assimp (an OBJ line or
// point, a PLY tristrip, an unknown PLY type), or content that is malformed (a facet of four
// vertices, a bad number, an index out of range, a truncated file). The caller then runs the
// general path (posedb's checks and assimp), which reports what is wrong with the file, so a
// file gets the same error as before these readers. Never more than `max_triangles`
// triangles: a larger file is nullopt too. No exceptions but std::bad_alloc. Thread-safe.

// Binary STL (84-byte header, little-endian float32 facets; the size must match the count)
// or ASCII STL (one or more `solid ... endsolid` blocks, keywords in any case).
std::optional<MeshSoup> ReadStlSoup(std::string_view bytes, std::size_t max_triangles);

// Wavefront OBJ: `v x y z` (with optional r g b), `f` with 3 or more corners `i`, `i/t`,
// `i/t/n` or `i//n` (negative: relative to the vertices so far); vt, vn, vp, g, o, s, usemtl,
// mtllib and comments are ignored (no file is opened).
std::optional<MeshSoup> ReadObjSoup(std::string_view bytes, std::size_t max_triangles);

// PLY, ascii or binary little or big endian 1.0: a `vertex` element with x, y, z of type
// float or double among other scalar properties, and a `face` element whose list property
// vertex_indices (or vertex_index) has an integer count and integer indices, other scalar or
// list properties skipped; other elements are skipped.
std::optional<MeshSoup> ReadPlySoup(std::string_view bytes, std::size_t max_triangles);

}  // namespace posedb::geometry
