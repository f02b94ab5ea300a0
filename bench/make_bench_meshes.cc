// make_bench_meshes OUT_DIR: the meshes bench/RESULTS.md is measured on: each as binary STL
// (`NAME.stl`), and the text formats users have (the original file where it is OBJ, and
// `NAME.ascii.stl`, `NAME.obj`, `NAME.ply`, `NAME.binary.ply` written from the welded mesh).
#include <cstdio>
#include <string>

#include "geometry/mesh_io.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/test_paths.h"

namespace {

using posedb::geometry::TriangleMesh;
namespace testing = posedb::testing;

int Write(const std::string& path, const TriangleMesh& mesh) {
  testing::WriteBinaryStl(path, mesh);
  std::printf("%-48s %8zu vertices %8zu triangles\n", path.c_str(), mesh.vertices.size(),
              mesh.triangles.size());
  return 0;
}

// The text formats of `mesh` beside `stem`.stl: ASCII STL, OBJ, PLY ascii and binary.
void WriteTextFormats(const std::string& stem, const TriangleMesh& mesh) {
  testing::WriteAsciiStl(stem + ".ascii.stl", mesh);
  testing::WriteFileBytes(stem + ".obj", testing::EncodeObj(mesh));
  testing::WriteFileBytes(stem + ".ply", testing::EncodePly(mesh, testing::PlyEncoding::kAscii));
  testing::WriteFileBytes(stem + ".binary.ply",
                          testing::EncodePly(mesh, testing::PlyEncoding::kBinaryLittleEndian));
  std::printf("%-48s as .ascii.stl .obj .ply .binary.ply\n", stem.c_str());
}

TriangleMesh Load(const std::string& shared_mesh, int& failures) {
  const auto loaded = posedb::geometry::ReadMeshFile(testing::CorpusMesh(shared_mesh), {});
  if (!loaded.ok()) {
    std::fprintf(stderr, "%s: %s\n", shared_mesh.c_str(), loaded.status().ToString().c_str());
    ++failures;
    return {};
  }
  return loaded->mesh;
}

int Convert(const std::string& out, const std::string& shared_mesh) {
  int failures = 0;
  const TriangleMesh mesh = Load(shared_mesh, failures);
  return failures > 0 ? failures : Write(out, mesh);
}

// An OBJ scan as users have it: the original file next to its binary STL.
int ConvertKeepingObj(const std::string& stem, const std::string& shared_mesh) {
  const int failures = Convert(stem + ".stl", shared_mesh);
  testing::WriteFileBytes(stem + ".original.obj",
                          testing::ReadFileBytes(testing::CorpusMesh(shared_mesh)));
  return failures;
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
  failures += ConvertKeepingObj(dir + "/drill_scan_7866v", "ycb-scanned/YcbPowerDrill.obj");
  failures += Convert(dir + "/heartgears_15184v.stl", "3mf-consortium-samples/core_heartgears.3mf");
  failures += ConvertKeepingObj(dir + "/hammer_scan_30082v", "odedstein-meshes/hammer.obj");
  int hammer_failures = 0;
  const TriangleMesh hammer = Load("odedstein-meshes/hammer.obj", hammer_failures);
  failures += hammer_failures;
  if (hammer_failures == 0) WriteTextFormats(dir + "/hammer_scan_30082v", hammer);
  // A turned part, nearly every vertex on the hull: issue 18's OpenSCAD pulley.
  const TriangleMesh pulley = posedb::testing::Pulley(730);
  failures += Write(dir + "/pulley_27010v.stl", pulley);
  WriteTextFormats(dir + "/pulley_27010v", pulley);
  // A finely meshed scanned box: about 200,000 vertices, every face jittered by 0.02 mm.
  failures +=
      Write(dir + "/scanned_box_200k.stl", posedb::testing::ScannedBox(60, 40, 20, 0.21, 0.02, 11));
  return failures == 0 ? 0 : 1;
}
