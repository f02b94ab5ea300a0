// libFuzzer target: the mesh-parse path as the sandbox's child runs it (ReadMeshFromMemory:
// posedb's pre-checks, assimp, welding, topology), one format hint per input.
// The first byte picks the hint; the rest is the file.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "geometry/mesh_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const char* const kHints[] = {"stl", "obj", "ply", "off", "gltf", "glb", "3mf", ""};
  if (size < 1) return 0;
  posedb::geometry::LoadOptions options;
  options.format_hint = kHints[data[0] % (sizeof kHints / sizeof kHints[0])];
  options.max_triangles = 200'000;
  const std::string_view bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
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
