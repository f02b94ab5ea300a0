// libFuzzer target: the mesh-parse path as the sandbox's child runs it (ReadMeshFromMemory:
// posedb's own STL, OBJ and PLY readers, posedb's pre-checks, assimp, the CAD reader of
// geometry/step_io.cc for content that looks like STEP, IGES or BREP, welding, topology), one
// format hint per input, and each of posedb's readers on the bytes directly.
// The first byte picks the hint (its value mod 8) and the readers (bit 3 set: assimp only);
// the rest is the file.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "geometry/mesh_io.h"
#include "geometry/mesh_readers.h"

namespace {

// A soup's triangles index its positions; an STL soup holds whole facets.
void CheckSoup(const std::optional<posedb::geometry::MeshSoup>& soup) {
  if (!soup) return;
  if (soup->triangles.empty()) {
    if (soup->positions.empty() || soup->positions.size() % 3 != 0) __builtin_trap();
    return;
  }
  for (const auto& t : soup->triangles) {
    for (std::uint32_t v : t) {
      if (v >= soup->positions.size()) __builtin_trap();
    }
  }
}

}  // namespace

// The CAD module (OpenCASCADE) is loaded and its readers' one-time state built before the first
// input, so that neither counts as a leak of an input.
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  static const char kStep[] =
      "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION((''),'2;1');\nFILE_NAME('','',(''),(''),'','','');"
      "\nFILE_SCHEMA(('AUTOMOTIVE_DESIGN'));\nENDSEC;\nDATA;\nENDSEC;\nEND-ISO-10303-21;\n";
  (void)posedb::geometry::ReadMeshFromMemory(kStep, {});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kHints[] = {"stl", "obj", "ply", "off", "gltf", "glb", "3mf", ""};
  if (size < 1) return 0;
  posedb::geometry::LoadOptions options;
  options.format_hint = kHints[data[0] % (sizeof kHints / sizeof kHints[0])];
  options.readers = (data[0] & 8) != 0 ? posedb::geometry::MeshReaders::kAssimpOnly
                                       : posedb::geometry::MeshReaders::kBuiltInFirst;
  options.max_triangles = 200'000;
  const std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  CheckSoup(posedb::geometry::ReadStlSoup(bytes, options.max_triangles));
  CheckSoup(posedb::geometry::ReadObjSoup(bytes, options.max_triangles));
  CheckSoup(posedb::geometry::ReadPlySoup(bytes, options.max_triangles));
  const auto loaded = posedb::geometry::ReadMeshFromMemory(bytes, options);
  // Every outcome is a mesh with valid indices or an error with a reason.
  if (loaded.ok()) {
    for (const auto& t : loaded->mesh.triangles) {
      for (int v : t) {
        if (v < 0 || v >= static_cast<int>(loaded->mesh.vertices.size())) __builtin_trap();
      }
    }
  } else if (loaded.status().reason().empty()) {
    __builtin_trap();
  }
  return 0;
}
