// make_bench_meshes OUT_DIR: the meshes bench/RESULTS.md is measured on, as binary STL.
#include <cstdio>
#include <string>

#include "geometry/mesh_io.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/test_paths.h"

namespace {

using posedb::geometry::TriangleMesh;

int Write(const std::string& path, const TriangleMesh& mesh) {
  posedb::testing::WriteBinaryStl(path, mesh);
  std::printf("%-40s %8zu vertices %8zu triangles\n", path.c_str(), mesh.vertices.size(),
              mesh.triangles.size());
  return 0;
}

int Convert(const std::string& out, const std::string& shared_mesh) {
  const auto loaded = posedb::geometry::ReadMeshFile(posedb::testing::CorpusMesh(shared_mesh), {});
  if (!loaded.ok()) {
    std::fprintf(stderr, "%s: %s\n", shared_mesh.c_str(), loaded.status().ToString().c_str());
    return 1;
  }
  return Write(out, loaded->mesh);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_bench_meshes OUT_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  int failures = 0;
  failures += Convert(dir + "/batten_1418v.stl", "diy8bit-openbeam/CardGuide.stl");
  failures += Convert(dir + "/lbracket_360v.stl", "diy8bit-openbeam/lbracket.stl");
  failures += Convert(dir + "/bracket_2956v.stl", "prusa-i3-mk3s/x-end-idler.stl");
  failures += Convert(dir + "/screw_7768v.stl", "debian-prusaslicer-shapes/M3x10_screw.stl");
  failures += Convert(dir + "/drill_scan_7866v.stl", "ycb-scanned/YcbPowerDrill.obj");
  failures += Convert(dir + "/heartgears_15184v.stl", "3mf-consortium-samples/core_heartgears.3mf");
  failures += Convert(dir + "/hammer_scan_30082v.stl", "odedstein-meshes/hammer.obj");
  // A finely meshed scanned box: about 200,000 vertices, every face jittered by 0.02 mm.
  failures +=
      Write(dir + "/scanned_box_200k.stl", posedb::testing::ScannedBox(60, 40, 20, 0.21, 0.02, 11));
  return failures == 0 ? 0 : 1;
}
