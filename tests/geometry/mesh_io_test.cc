#include "geometry/mesh_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "geometry/mesh_topology.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/test_paths.h"

namespace posedb::geometry {
namespace {

using core::StatusCode;
using Eigen::Vector3d;
using testing::Box;
using testing::CorpusMesh;
using testing::EncodeAsciiStl;
using testing::EncodeBinaryStl;
using testing::ReadFileBytes;
using testing::TempDir;

LoadOptions BesideFile() {
  LoadOptions options;
  options.external_files = ExternalFiles::kAllowBesideFile;
  return options;
}

core::Result<LoadedMesh> LoadShared(std::string_view path, LoadOptions options = BesideFile()) {
  return ReadMeshFile(CorpusMesh(path), std::move(options));
}

core::Result<LoadedMesh> LoadBytes(std::string_view bytes, std::string hint = "") {
  LoadOptions options;
  options.format_hint = std::move(hint);
  return ReadMeshFromMemory(bytes, options);
}

Vector3d Extent(const TriangleMesh& mesh) {
  Vector3d lo = mesh.vertices[0], hi = mesh.vertices[0];
  for (const Vector3d& p : mesh.vertices) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return hi - lo;
}

// The reasons ReadMeshFromMemory documents; every error must carry one of them.
const std::set<std::string>& DocumentedReasons() {
  static const std::set<std::string> reasons = {
      "empty_file",  "unsupported_format", "unreadable",    "no_triangles",  "non_finite",
      "zero_volume", "too_large",          "out_of_memory", "file_not_found"};
  return reasons;
}

// ---------------------------------------------------------------------------------------------
// Units

TEST(MeshIoTest, ParsesLengthUnits) {
  EXPECT_EQ(*ParseLengthUnit("mm"), LengthUnit::kMillimetre);
  EXPECT_EQ(*ParseLengthUnit("cm"), LengthUnit::kCentimetre);
  EXPECT_EQ(*ParseLengthUnit("m"), LengthUnit::kMetre);
  EXPECT_EQ(*ParseLengthUnit("in"), LengthUnit::kInch);
  EXPECT_EQ(*ParseLengthUnit("inch"), LengthUnit::kInch);
  EXPECT_EQ(*ParseLengthUnit("MM"), LengthUnit::kMillimetre);
  const auto bad = ParseLengthUnit("furlong");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.status().reason(), "unit");
  for (LengthUnit unit :
       {LengthUnit::kMillimetre, LengthUnit::kCentimetre, LengthUnit::kMetre, LengthUnit::kInch}) {
    EXPECT_EQ(*ParseLengthUnit(LengthUnitName(unit)), unit);
  }
  EXPECT_DOUBLE_EQ(MillimetresPerUnit(LengthUnit::kInch), 25.4);
}

TEST(MeshIoTest, ScalesTheSameBoxByItsUnit) {
  const std::string stl = EncodeBinaryStl(Box(10, 20, 30));
  const std::vector<std::pair<LengthUnit, double>> cases = {{LengthUnit::kMillimetre, 1},
                                                            {LengthUnit::kCentimetre, 10},
                                                            {LengthUnit::kMetre, 1000},
                                                            {LengthUnit::kInch, 25.4}};
  for (const auto& [unit, factor] : cases) {
    LoadOptions options;
    options.unit = unit;
    const auto loaded = ReadMeshFromMemory(stl, options);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    const Vector3d extent = Extent(loaded->mesh);
    EXPECT_NEAR(extent.x(), 10 * factor, 1e-9 * factor) << LengthUnitName(unit);
    EXPECT_NEAR(extent.y(), 20 * factor, 1e-9 * factor) << LengthUnitName(unit);
    EXPECT_NEAR(extent.z(), 30 * factor, 1e-9 * factor) << LengthUnitName(unit);
    EXPECT_NEAR(SignedVolume(loaded->mesh), 6000 * factor * factor * factor,
                1e-9 * 6000 * factor * factor * factor);
  }
}

// ---------------------------------------------------------------------------------------------
// Formats

struct FormatCase {
  std::string path;
  std::string format;
  int vertices;
  int triangles;
};

TEST(MeshIoTest, LoadsEachFormat) {
  const std::vector<FormatCase> cases = {
      {"diy8bit-openbeam/lbracket.stl", "stl", 360, 724},              // STL ascii
      {"debian-prusaslicer-shapes/M3_hex_nut.stl", "stl", 312, 620},   // STL binary
      {"debian-assimp-testmodels/OBJ/box.obj", "obj", 8, 12},          // OBJ quads
      {"debian-assimp-testmodels/PLY/cube.ply", "ply", 8, 12},         // PLY ascii
      {"debian-assimp-testmodels/PLY/cube_binary.ply", "ply", 8, 12},  // PLY binary
      {"debian-assimp-testmodels/OFF/Cube.off", "off", 8, 12},         // OFF
      {"3mf-consortium-samples/core_box.3mf", "3mf", 8, 12},           // 3MF
      {"debian-assimp-testmodels/3MF/box.3mf", "3mf", 8, 12},          // 3MF
      {"3mf-consortium-samples/core_torus.3mf", "3mf", 1100, 2200},    // 3MF
      {"debian-assimp-testmodels/glTF2/BoxTextured-glTF/BoxTextured.gltf", "gltf", 8, 12},
      {"debian-assimp-testmodels/glTF2/BoxTextured-glTF-Binary/BoxTextured.glb", "glb", 8, 12},
      {"debian-assimp-testmodels/AMF/test1.amf", "amf", 4, 4},
  };
  for (const FormatCase& c : cases) {
    SCOPED_TRACE(c.path);
    const auto loaded = LoadShared(c.path);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_EQ(loaded->report.format, c.format);
    EXPECT_EQ(loaded->report.vertices, c.vertices);
    EXPECT_EQ(loaded->report.triangles, c.triangles);
    EXPECT_EQ(static_cast<int>(loaded->mesh.vertices.size()), c.vertices);
    EXPECT_EQ(static_cast<int>(loaded->mesh.triangles.size()), c.triangles);
    EXPECT_TRUE(loaded->report.watertight);
    EXPECT_GT(SignedVolume(loaded->mesh), 0);
  }
}

TEST(MeshIoTest, TheLBracketIsTheSameInEveryFormat) {
  const std::vector<std::string> paths = {
      "diy8bit-openbeam/lbracket.stl",  "converted-formats/lbracket.ascii.stl",
      "converted-formats/lbracket.obj", "converted-formats/lbracket.ply",
      "converted-formats/lbracket.glb", "converted-formats/lbracket.3mf"};
  const auto reference = LoadShared(paths[0]);
  ASSERT_TRUE(reference.ok()) << reference.status();
  for (const std::string& path : paths) {
    SCOPED_TRACE(path);
    const auto loaded = LoadShared(path);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_EQ(loaded->report.vertices, 360);
    EXPECT_EQ(loaded->report.triangles, 724);
    EXPECT_EQ(loaded->report.bodies, 1);
    EXPECT_TRUE(loaded->report.watertight);
    EXPECT_NEAR(SignedVolume(loaded->mesh), 2352.2, 0.1);
    EXPECT_TRUE(Extent(loaded->mesh).isApprox(Extent(reference->mesh), 1e-6));
  }
}

TEST(MeshIoTest, BinaryStlWhoseHeaderSaysSolidLoadsAsBinary) {
  const auto loaded = LoadShared("debian-openscad-testdata/scad/3D/features/import_bin_solid.stl");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->report.vertices, 25);
  EXPECT_EQ(loaded->report.triangles, 46);
  EXPECT_TRUE(loaded->report.watertight);
}

TEST(MeshIoTest, DetectsTheFormatFromTheContent) {
  // No extension: the content decides. formatDetection is a single (flat) triangle, so it
  // parses and then fails the volume check, not the format check.
  const auto no_extension = LoadShared("debian-assimp-testmodels/STL/formatDetection");
  ASSERT_FALSE(no_extension.ok());
  EXPECT_EQ(no_extension.status().reason(), "zero_volume");

  const std::vector<std::pair<std::string, std::string>> files = {
      {"diy8bit-openbeam/lbracket.stl", "stl"},  {"converted-formats/lbracket.ply", "ply"},
      {"converted-formats/lbracket.obj", "obj"}, {"converted-formats/lbracket.glb", "glb"},
      {"converted-formats/lbracket.3mf", "3mf"}, {"debian-cgal-data/corner.off", "off"}};
  for (const auto& [path, format] : files) {
    const std::string bytes = ReadFileBytes(CorpusMesh(path));
    for (const char* hint : {"", "xyz", "stl", "obj", "ply", "3mf", "glb"}) {
      SCOPED_TRACE(path + " hinted '" + hint + "'");
      const auto loaded = LoadBytes(bytes, hint);
      ASSERT_TRUE(loaded.ok()) << loaded.status();
      EXPECT_EQ(loaded->report.format, format);
      // A wrong extension that assimp knows is worth a warning.
      const bool wrong = std::string(hint) != "" && std::string(hint) != "xyz" && hint != format;
      const bool warned =
          !loaded->report.warnings.empty() &&
          loaded->report.warnings[0].find(std::string("not ") + hint) != std::string::npos;
      EXPECT_EQ(warned, wrong);
    }
  }
}

TEST(MeshIoTest, BinaryStlWithoutSolidHeaderNeedsNoHint) {
  const std::string stl = EncodeBinaryStl(Box(1, 2, 3));
  ASSERT_NE(stl.substr(0, 5), "solid");
  const auto loaded = LoadBytes(stl);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->report.format, "stl");
  EXPECT_EQ(loaded->report.vertices, 8);
}

TEST(MeshIoTest, AsciiStlFromTheWriterLoads) {
  const auto loaded = LoadBytes(EncodeAsciiStl(Box(4, 5, 6)), "stl");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->report.vertices, 8);
  EXPECT_EQ(loaded->report.triangles, 12);
  EXPECT_DOUBLE_EQ(SignedVolume(loaded->mesh), 120.0);
}

TEST(MeshIoTest, AppliesTheSceneGraphTransforms) {
  // Two build items of one object, one of them moved: two bodies apart.
  const auto loaded = LoadShared("3mf-consortium-samples/MUSTPASS_MultipleItemsTransform.3mf");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->report.vertices, 34);
  EXPECT_EQ(loaded->report.bodies, 2);
  // glTF's BoxTextured turns its box by -90 degrees about x with a node matrix; it stays a
  // unit box, outward.
  const auto gltf = LoadShared("debian-assimp-testmodels/glTF2/BoxTextured-glTF/BoxTextured.gltf");
  ASSERT_TRUE(gltf.ok()) << gltf.status();
  EXPECT_TRUE(Extent(gltf->mesh).isApprox(Vector3d(1, 1, 1), 1e-6));
  EXPECT_NEAR(SignedVolume(gltf->mesh), 1.0, 1e-6);
}

// ---------------------------------------------------------------------------------------------
// Welding and the report

TEST(MeshIoTest, BinaryStlOfABoxWeldsToEightVertices) {
  // STL stores every corner of every facet: 36 corners.
  const auto loaded = LoadBytes(EncodeBinaryStl(Box(10, 20, 30)));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->report.input_triangles, 12);
  EXPECT_EQ(loaded->report.vertices, 8);
  EXPECT_EQ(loaded->report.triangles, 12);
  EXPECT_TRUE(loaded->report.watertight);
  EXPECT_TRUE(loaded->report.warnings.empty());
}

TEST(MeshIoTest, NegativeZeroWeldsWithZero) {
  // The same box, but the corners of half of the facets say -0 where the others say 0.
  TriangleMesh soup;
  const TriangleMesh box = Box(1, 1, 1);
  for (std::size_t i = 0; i < box.triangles.size(); ++i) {
    const int base = static_cast<int>(soup.vertices.size());
    for (int v : box.triangles[i]) {
      Vector3d p = box.vertices[v];
      if (i % 2 == 1) {
        for (int k = 0; k < 3; ++k) p[k] = p[k] == 0 ? -0.0 : p[k];
      }
      soup.vertices.push_back(p);
    }
    soup.triangles.push_back({base, base + 1, base + 2});
  }
  const std::string stl = EncodeBinaryStl(soup);
  const auto loaded = LoadBytes(stl);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->report.vertices, 8);
  EXPECT_TRUE(loaded->report.watertight);
}

TEST(MeshIoTest, ReportsWhatItChanged) {
  // Two boxes, one inside out, one open, and a facet with a repeated corner.
  TriangleMesh mesh = testing::Concatenated(
      testing::Inverted(Box(1, 1, 1)),
      testing::Transformed(Box(1, 1, 1), Eigen::Isometry3d(Eigen::Translation3d(3, 0, 0))));
  mesh.triangles.resize(22);
  mesh.triangles.push_back({0, 0, 1});
  const auto loaded = LoadBytes(EncodeBinaryStl(mesh));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const MeshReport& r = loaded->report;
  EXPECT_EQ(r.input_triangles, 23);
  EXPECT_EQ(r.triangles, 22);
  EXPECT_EQ(r.degenerate_triangles, 1);
  EXPECT_EQ(r.flipped_triangles, 12);
  EXPECT_EQ(r.boundary_edges, 4);
  EXPECT_EQ(r.bodies, 2);
  EXPECT_FALSE(r.watertight);
  const std::set<std::string> warnings(r.warnings.begin(), r.warnings.end());
  EXPECT_TRUE(warnings.count("1 triangle with a repeated vertex was dropped")) << r.warnings[0];
  EXPECT_TRUE(warnings.count("12 triangles were flipped to face outward"));
  EXPECT_TRUE(warnings.count("mesh is not watertight: 4 boundary edges"));
  EXPECT_TRUE(warnings.count("2 bodies"));
}

TEST(MeshIoTest, OrientsOutwardUnlessAskedNotTo) {
  const std::string stl = EncodeBinaryStl(testing::Inverted(Box(2, 2, 2)));
  const auto outward = LoadBytes(stl);
  ASSERT_TRUE(outward.ok()) << outward.status();
  EXPECT_EQ(outward->report.flipped_triangles, 12);
  EXPECT_TRUE(outward->report.watertight);
  EXPECT_DOUBLE_EQ(SignedVolume(outward->mesh), 8.0);

  LoadOptions as_in_file;
  as_in_file.orientation = Orientation::kAsInFile;
  const auto kept = ReadMeshFromMemory(stl, as_in_file);
  ASSERT_TRUE(kept.ok()) << kept.status();
  EXPECT_EQ(kept->report.flipped_triangles, 0);
  EXPECT_TRUE(kept->report.closed);
  EXPECT_FALSE(kept->report.oriented);
  EXPECT_DOUBLE_EQ(SignedVolume(kept->mesh), -8.0);
}

// ---------------------------------------------------------------------------------------------
// Errors: each bad input gets its own reason.

struct ErrorCase {
  std::string path;
  StatusCode code;
  std::string reason;
};

TEST(MeshIoTest, EachBadFileGetsItsOwnReason) {
  const StatusCode kInvalid = StatusCode::kInvalidContent;
  const std::vector<ErrorCase> cases = {
      {"debian-assimp-testmodels/invalid/empty.off", kInvalid, "empty_file"},
      {"debian-assimp-testmodels/invalid/empty.obj", kInvalid, "empty_file"},
      {"debian-assimp-testmodels/invalid/empty.ply", kInvalid, "empty_file"},
      {"debian-assimp-testmodels/invalid/empty.3ds", kInvalid, "empty_file"},
      {"debian-openscad-testdata/stl/empty.stl", kInvalid, "empty_file"},
      {"debian-openscad-testdata/stl/empty2.stl", kInvalid, "no_triangles"},
      {"trimesh-models/empty.stl", kInvalid, "no_triangles"},
      {"trimesh-models/empty.obj", kInvalid, "no_triangles"},
      {"trimesh-models/empty.ply", kInvalid, "no_triangles"},
      {"trimesh-models/emptyIO/stl_empty_bin.stl", kInvalid, "no_triangles"},
      {"trimesh-models/emptyIO/ply_empty_header.ply", kInvalid, "no_triangles"},
      {"trimesh-models/emptyIO/obj_wireframe.obj", kInvalid, "no_triangles"},
      {"debian-assimp-testmodels/PLY/points.ply", kInvalid, "no_triangles"},
      {"debian-assimp-testmodels/OBJ/point_cloud.obj", kInvalid, "no_triangles"},
      {"debian-assimp-testmodels/OBJ/testline.obj", kInvalid, "no_triangles"},
      {"debian-assimp-testmodels/glTF2/TestNoRootNode/SceneWithoutNodes.gltf", kInvalid,
       "no_triangles"},
      {"3mf-consortium-samples/beamlattice_pyramid.3mf", kInvalid, "no_triangles"},
      {"debian-assimp-testmodels/glTF2/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", kInvalid,
       "non_finite"},
      {"debian-assimp-testmodels/STL/triangle.stl", kInvalid, "zero_volume"},
      {"debian-assimp-testmodels/STL/triangle_with_two_solids.stl", kInvalid, "zero_volume"},
      {"debian-assimp-testmodels/OBJ/concave_polygon.obj", kInvalid, "zero_volume"},
      {"debian-cgal-data/degtri_sliding.off", kInvalid, "zero_volume"},
      {"debian-cgal-data/quads_to_stitch.off", kInvalid, "zero_volume"},
      {"debian-cgal-data/triangle.off", kInvalid, "zero_volume"},
      {"debian-openscad-testdata/stl/invalidvertex.stl", kInvalid, "unreadable"},
      {"debian-openscad-testdata/stl/unparseable.stl", kInvalid, "unreadable"},
      {"debian-openscad-testdata/stl/toomanyvertices.stl", kInvalid, "unreadable"},
      {"debian-assimp-testmodels/glTF2/wrongTypes/badArray.gltf", kInvalid, "unreadable"},
      {"debian-assimp-testmodels/glTF2/wrongTypes/badNumber.gltf", kInvalid, "unreadable"},
      {"debian-assimp-testmodels/glTF2/SchemaFailures/sceneWrongType.gltf", kInvalid, "unreadable"},
      {"debian-assimp-testmodels/glTF2/RecursiveNodes/RecursiveNodes.gltf", kInvalid, "unreadable"},
      {"debian-assimp-testmodels/glTF2/TestNoRootNode/NoScene.gltf", kInvalid, "unreadable"},
      {"debian-assimp-testmodels/glTF2/MissingBin/BoxTextured.gltf", kInvalid, "unreadable"},
      {"debian-assimp-testmodels/invalid/OutOfMemory.off", kInvalid, "unreadable"},
      {"debian-cgal-data/mesh_with_colors.off", kInvalid, "unreadable"},
      {"3mf-consortium-samples/MUSTFAIL_NonExist3DModelPart.3mf", kInvalid, "unreadable"},
  };
  for (const ErrorCase& c : cases) {
    SCOPED_TRACE(c.path);
    const auto loaded = LoadShared(c.path);
    ASSERT_FALSE(loaded.ok());
    EXPECT_EQ(loaded.status().code(), c.code) << loaded.status();
    EXPECT_EQ(loaded.status().reason(), c.reason) << loaded.status();
    EXPECT_FALSE(loaded.status().message().empty());
    EXPECT_EQ(loaded.status().message().find('\n'), std::string::npos);
  }
}

// The corpus's debian-assimp-testmodels/PLY/pond.0.ply (2 MB, not kept in tests/data): a binary
// point cloud without faces, cut short by 69 bytes. The same shape, made here.
TEST(MeshIoTest, TruncatedBinaryPointCloudHasNoTriangles) {
  const int kVertices = 1000;
  std::string ply = "ply\nformat binary_little_endian 1.0\nelement vertex " +
                    std::to_string(kVertices) +
                    "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (int i = 0; i < kVertices * 3; ++i) {
    const float coordinate = static_cast<float>(i % 97) * 0.5f;
    ply.append(reinterpret_cast<const char*>(&coordinate), sizeof coordinate);
  }
  ply.resize(ply.size() - 69);
  const auto loaded = LoadBytes(ply, "ply");
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), StatusCode::kInvalidContent) << loaded.status();
  EXPECT_EQ(loaded.status().reason(), "no_triangles") << loaded.status();
}

TEST(MeshIoTest, WhitespaceIsAnEmptyFile) {
  for (const char* bytes : {"", " \n\t\r\n  "}) {
    const auto loaded = LoadBytes(bytes, "stl");
    ASSERT_FALSE(loaded.ok());
    EXPECT_EQ(loaded.status().reason(), "empty_file");
  }
}

TEST(MeshIoTest, FourVertexStlFacetIsUnreadable) {
  // assimp 5.2.5 would silently keep three of the four corners.
  const auto loaded = LoadShared("debian-openscad-testdata/stl/toomanyvertices.stl");
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().reason(), "unreadable");
  EXPECT_NE(loaded.status().message().find("4 vertices"), std::string::npos) << loaded.status();
}

TEST(MeshIoTest, OffAllocationBombFailsAtOnce) {
  // The header claims 353,535,235,358 vertices; assimp alone allocates 16 GB for a minute.
  const auto start = std::chrono::steady_clock::now();
  const auto loaded = LoadShared("debian-assimp-testmodels/invalid/OutOfMemory.off");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().reason(), "unreadable");
  EXPECT_NE(loaded.status().message().find("353535235358"), std::string::npos);
  EXPECT_LT(seconds, 2.0);
}

TEST(MeshIoTest, NanCoordinateIsNonFinite) {
  TriangleMesh box = Box(1, 1, 1);
  box.vertices[3].y() = std::numeric_limits<double>::quiet_NaN();
  const auto loaded = LoadBytes(EncodeBinaryStl(box));
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), StatusCode::kInvalidContent);
  EXPECT_EQ(loaded.status().reason(), "non_finite");
}

TEST(MeshIoTest, InfiniteCoordinateInEveryCornerIsStillNonFinite) {
  // A facet whose three corners are all the same infinity must not vanish as "degenerate".
  TriangleMesh box = Box(1, 1, 1);
  const int base = static_cast<int>(box.vertices.size());
  const double inf = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) box.vertices.push_back({inf, inf, inf});
  box.triangles.push_back({base, base + 1, base + 2});
  const auto loaded = LoadBytes(EncodeBinaryStl(box));
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().reason(), "non_finite");
}

TEST(MeshIoTest, RandomBytesAreAnUnsupportedFormat) {
  // Bytes above 0x7f: random text could hold "v " and look like an OBJ to assimp's sniffing.
  std::mt19937 random(12345);
  std::string bytes(4096, '\0');
  for (char& c : bytes) c = static_cast<char>(0x80 | (random() & 0x7f));
  for (const char* hint : {"", "xyz"}) {
    const auto loaded = LoadBytes(bytes, hint);
    ASSERT_FALSE(loaded.ok());
    EXPECT_EQ(loaded.status().code(), StatusCode::kUnsupportedFormat);
    EXPECT_EQ(loaded.status().reason(), "unsupported_format") << loaded.status();
  }
  // A known extension with content its reader cannot make sense of is unreadable.
  const auto as_stl = LoadBytes(bytes, "stl");
  ASSERT_FALSE(as_stl.ok());
  EXPECT_EQ(as_stl.status().reason(), "unreadable") << as_stl.status();
}

TEST(MeshIoTest, LimitsGiveTooLarge) {
  const std::string nut = ReadFileBytes(CorpusMesh("debian-prusaslicer-shapes/M3_hex_nut.stl"));
  LoadOptions few_bytes;
  few_bytes.max_bytes = 1000;
  LoadOptions few_triangles;
  few_triangles.max_triangles = 100;
  LoadOptions small_world;
  small_world.max_coordinate_mm = 1.0;
  for (const LoadOptions& options : {few_bytes, few_triangles, small_world}) {
    const auto loaded = ReadMeshFromMemory(nut, options);
    ASSERT_FALSE(loaded.ok());
    EXPECT_EQ(loaded.status().code(), StatusCode::kResourceExhausted);
    EXPECT_EQ(loaded.status().reason(), "too_large") << loaded.status();
  }
  // A 20 km part in metres is 2e7 mm, beyond the default 1e7 mm.
  LoadOptions metres;
  metres.unit = LengthUnit::kMetre;
  const auto huge = ReadMeshFromMemory(EncodeBinaryStl(Box(20000, 1, 1)), metres);
  ASSERT_FALSE(huge.ok());
  EXPECT_EQ(huge.status().reason(), "too_large");
  const auto file = ReadMeshFile(CorpusMesh("debian-prusaslicer-shapes/M3_hex_nut.stl"), few_bytes);
  ASSERT_FALSE(file.ok());
  EXPECT_EQ(file.status().reason(), "too_large");
}

TEST(MeshIoTest, MissingFileIsNotFound) {
  const auto loaded = ReadMeshFile("/nonexistent/posedb/part.stl", LoadOptions());
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(loaded.status().reason(), "file_not_found");
}

// ---------------------------------------------------------------------------------------------
// External files

const char kTetrahedronObj[] =
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

TEST(MeshIoTest, ObjMtllibNeverOpensAFileOutsideItsDirectory) {
  // A FIFO blocks whoever opens it for reading until a writer comes: if the parser opened the
  // material library, the load would not finish.
  TempDir here, elsewhere;
  const std::string fifo = elsewhere.File("trap.mtl");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string sibling =
      "../" + std::filesystem::path(elsewhere.path()).filename().string() + "/trap.mtl";
  const std::vector<std::pair<std::string, ExternalFiles>> cases = {
      {fifo, ExternalFiles::kDeny},
      {fifo, ExternalFiles::kAllowBesideFile},
      {sibling, ExternalFiles::kDeny},
      {sibling, ExternalFiles::kAllowBesideFile},
      {"trap.mtl", ExternalFiles::kDeny}};
  for (const auto& [reference, access] : cases) {
    SCOPED_TRACE(reference + (access == ExternalFiles::kDeny ? " denied" : " beside"));
    const std::string obj = "mtllib " + reference + "\nusemtl Trap\n" + kTetrahedronObj;
    LoadOptions options;
    options.format_hint = "obj";
    options.external_files = access;
    // "trap.mtl" is beside the file only when the base directory is the trap's.
    options.base_directory = reference == "trap.mtl" ? elsewhere.path() : here.path();
    auto pending = std::async(std::launch::async, [&] { return ReadMeshFromMemory(obj, options); });
    if (pending.wait_for(std::chrono::seconds(20)) != std::future_status::ready) {
      ADD_FAILURE() << "the parser opened " << reference;
      // Release the parser (opening read-write never blocks on Linux), or the test would hang.
      while (pending.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
        const int writer = ::open(fifo.c_str(), O_RDWR | O_NONBLOCK);
        if (writer >= 0) ::close(writer);
      }
    }
    const auto loaded = pending.get();
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_EQ(loaded->report.vertices, 4);
    EXPECT_EQ(loaded->report.triangles, 4);
  }
}

TEST(MeshIoTest, GltfBuffersOpenOnlyBesideTheFile) {
  const std::string source = CorpusMesh("debian-assimp-testmodels/glTF2/BoxTextured-glTF");
  const std::string gltf = ReadFileBytes(source + "/BoxTextured.gltf");
  const std::string bin = ReadFileBytes(source + "/BoxTextured0.bin");
  TempDir here, elsewhere;
  testing::WriteFileBytes(here.File("BoxTextured0.bin"), bin);
  testing::WriteFileBytes(elsewhere.File("secret.bin"), bin);
  const auto with_uri = [&](const std::string& uri) {
    std::string text = gltf;
    const std::string from = "\"uri\": \"BoxTextured0.bin\"";
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos);
    return text.replace(at, from.size(), "\"uri\": \"" + uri + "\"");
  };
  LoadOptions beside;
  beside.format_hint = "gltf";
  beside.external_files = ExternalFiles::kAllowBesideFile;
  beside.base_directory = here.path();
  LoadOptions denied = beside;
  denied.external_files = ExternalFiles::kDeny;

  const auto relative = ReadMeshFromMemory(with_uri("BoxTextured0.bin"), beside);
  ASSERT_TRUE(relative.ok()) << relative.status();
  EXPECT_EQ(relative->report.vertices, 8);

  const std::vector<std::pair<std::string, LoadOptions>> refused = {
      {"BoxTextured0.bin", denied},
      {elsewhere.File("secret.bin"), denied},
      {elsewhere.File("secret.bin"), beside},
      {"../" + std::filesystem::path(elsewhere.path()).filename().string() + "/secret.bin",
       beside}};
  for (const auto& [uri, options] : refused) {
    SCOPED_TRACE(uri);
    const auto loaded = ReadMeshFromMemory(with_uri(uri), options);
    ASSERT_FALSE(loaded.ok());
    EXPECT_EQ(loaded.status().reason(), "unreadable");
  }
}

// ---------------------------------------------------------------------------------------------
// The manifest: every file that assimp reads must give the curated counts.

// Rows where the loader differs from the manifest on purpose, and why.
const std::map<std::string, std::string>& ManifestExceptions() {
  static const std::map<std::string, std::string> exceptions = {
      {"meshes/debian-cgal-data/cube-ouvert.off",
       "vertex 9 is used by no face: the loader drops unused vertices (a stray point would "
       "widen the hull), the manifest counts it"},
  };
  return exceptions;
}

TEST(MeshIoTest, AgreesWithTheManifest) {
  int checked = 0;
  int refused = 0;
  for (const testing::ManifestRow& row : testing::ReadManifest()) {
    if (row.assimp != "ok" || row.status != "OK") continue;
    SCOPED_TRACE(row.path);
    LoadOptions options = BesideFile();
    options.orientation = Orientation::kAsInFile;
    const auto loaded = ReadMeshFile(testing::MeshCorpusDir() + "/" + row.path, options);
    // Files without faces, and flat ones (the manifest has no hull for them), are refused.
    if (row.triangles == 0) {
      EXPECT_EQ(loaded.status().reason(), "no_triangles");
      ++refused;
      continue;
    }
    if (row.hull_vertices < 0) {
      EXPECT_EQ(loaded.status().reason(), "zero_volume");
      ++refused;
      continue;
    }
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    const MeshReport& r = loaded->report;
    const int unused_vertices = ManifestExceptions().count(row.path) ? 1 : 0;
    // The manifest counts facets as the file has them, before dropping collapsed ones.
    EXPECT_EQ(r.vertices, row.vertices - unused_vertices);
    EXPECT_EQ(r.input_triangles, row.triangles);
    EXPECT_EQ(r.degenerate_triangles, row.degenerate);
    EXPECT_EQ(r.boundary_edges, row.boundary);
    EXPECT_EQ(r.nonmanifold_edges, row.nonmanifold);
    EXPECT_EQ(r.misoriented_edges, row.misoriented);
    EXPECT_EQ(r.bodies, row.components);
    EXPECT_EQ(r.closed, row.closed == "yes");
    EXPECT_EQ(r.oriented, row.oriented == "yes");
    ++checked;
  }
  EXPECT_GE(checked, 120);
  EXPECT_EQ(refused, 8);
}

TEST(MeshIoTest, EveryClosedManifestMeshLoadsOutward) {
  int checked = 0;
  for (const testing::ManifestRow& row : testing::ReadManifest()) {
    if (row.assimp != "ok" || row.status != "OK" || row.closed != "yes") continue;
    ++checked;
    SCOPED_TRACE(row.path);
    const auto loaded = ReadMeshFile(testing::MeshCorpusDir() + "/" + row.path, BesideFile());
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_TRUE(loaded->report.watertight);
    EXPECT_EQ(loaded->report.misoriented_edges, 0);
    EXPECT_GT(SignedVolume(loaded->mesh), 0);
  }
  EXPECT_GE(checked, 98);
}

TEST(MeshIoTest, EveryFileAssimpRejectsGetsADocumentedError) {
  // Excluded: the rows that crash assimp (CRASH, and two that crash depending on the
  // post-processing): only the sandbox loads those (tests/jobs).
  const std::set<std::string> sandbox_only = {"meshes/trimesh-models/pyramids.3mf",
                                              "meshes/3mf-consortium-samples/"
                                              "MUSTFAIL_NonUTF_Encoding.3mf"};
  int checked = 0;
  for (const testing::ManifestRow& row : testing::ReadManifest()) {
    if (row.assimp != "fail" || sandbox_only.count(row.path)) continue;
    SCOPED_TRACE(row.path);
    const auto loaded = ReadMeshFile(testing::MeshCorpusDir() + "/" + row.path, BesideFile());
    ASSERT_FALSE(loaded.ok());
    EXPECT_TRUE(DocumentedReasons().count(loaded.status().reason())) << loaded.status();
    ++checked;
  }
  EXPECT_GE(checked, 32);
}

// ---------------------------------------------------------------------------------------------
// Threads

TEST(MeshIoTest, ConcurrentLoadsGiveTheSameMeshes) {
  const std::vector<std::string> paths = {
      "debian-prusaslicer-shapes/M3_hex_nut.stl", "converted-formats/lbracket.3mf",
      "debian-cgal-data/cube-shuffled.off", "converted-formats/lbracket.glb"};
  std::vector<std::string> bytes;
  std::vector<LoadedMesh> expected;
  for (const std::string& path : paths) {
    bytes.push_back(ReadFileBytes(CorpusMesh(path)));
    auto loaded = LoadShared(path);
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    expected.push_back(*loaded);
  }
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> threads;
  threads.reserve(4);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int round = 0; round < 5; ++round) {
        const std::size_t i = (t + round) % paths.size();
        LoadOptions options;
        options.format_hint = std::filesystem::path(paths[i]).extension().string();
        const auto loaded = ReadMeshFromMemory(bytes[i], options);
        if (!loaded.ok() || loaded->mesh.vertices != expected[i].mesh.vertices ||
            loaded->mesh.triangles != expected[i].mesh.triangles) {
          ++mismatches[t];
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(mismatches[t], 0) << "thread " << t;
}

}  // namespace
}  // namespace posedb::geometry

namespace posedb::geometry {
namespace {

// Found by fuzz/fuzz_mesh_parse: Debian's assimp 5.2.5 loops for ever on this PLY (a header
// without end_header); posedb refuses it before assimp sees it.
TEST(MeshIoFuzzFindingsTest, PlyWithoutEndHeaderIsUnreadableAtOnce) {
  const auto loaded = ReadMeshFile(testing::TestDataFile("fuzz-ply-no-end-header.ply"), {});
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().reason(), "unreadable");
  EXPECT_NE(loaded.status().message().find("end_header"), std::string::npos);
}

}  // namespace
}  // namespace posedb::geometry
