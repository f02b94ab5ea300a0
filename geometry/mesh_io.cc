// Placeholder until the mesh-loading work lands (issue 2).
#include "geometry/mesh_io.h"

namespace posedb::geometry {

core::Result<LoadedMesh> ReadMeshFromMemory(std::string_view bytes, const LoadOptions& options) {
  (void)bytes;
  (void)options;
  return core::UnimplementedError("not_built", "mesh loading is not built yet");
}

}  // namespace posedb::geometry
