// Placeholder until the mesh-loading work lands (issue 2).
#include "jobs/mesh_parse_sandbox.h"

namespace posedb::jobs {

core::Result<geometry::LoadedMesh> LoadMeshIsolated(std::string_view bytes,
                                                    const geometry::LoadOptions& options,
                                                    const SandboxOptions& sandbox) {
  (void)sandbox;
  return geometry::ReadMeshFromMemory(bytes, options);
}

int RunMeshParseChild() { return 1; }

}  // namespace posedb::jobs
