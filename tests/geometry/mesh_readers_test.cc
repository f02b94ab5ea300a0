#include "geometry/mesh_readers.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "geometry/mesh_io.h"
#include "geometry/mesh_topology.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/test_paths.h"

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;
using testing::CorpusMesh;
using testing::ReadFileBytes;

constexpr std::size_t kNoLimit = 20'000'000;

LoadOptions WithReaders(MeshReaders readers, std::string hint = "") {
  LoadOptions options;
  options.readers = readers;
  options.format_hint = std::move(hint);
  options.external_files = ExternalFiles::kAllowBesideFile;
  return options;
}

std::string Lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

// The extension of a corpus path, lower case, without the dot.
std::string ExtensionOf(const std::string& path) {
  const std::size_t dot = path.rfind('.');
  const std::size_t slash = path.rfind('/');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  return Lower(path.substr(dot + 1));
}

// Whether posedb's own reader takes these bytes (as ReadMeshFromMemory chooses it).
bool BuiltInReaderTakes(std::string_view bytes, const std::string& extension) {
  if (extension == "stl") return ReadStlSoup(bytes, kNoLimit).has_value();
  if (extension == "ply") return ReadPlySoup(bytes, kNoLimit).has_value();
  if (extension == "obj") return ReadObjSoup(bytes, kNoLimit).has_value();
  return false;
}

double MaxAbsCoordinate(const TriangleMesh& mesh) {
  double m = 0;
  for (const Vector3d& p : mesh.vertices) m = std::max(m, p.cwiseAbs().maxCoeff());
  return m;
}

// Files whose triangles differ on purpose, and why (their vertices and counts still agree).
const std::map<std::string, std::string>& OtherTriangulation() {
  static const std::map<std::string, std::string> files = {
      {"meshes/trimesh-models/polygonfaces.obj",
       "one non-planar pentagon of an open surface: the fan and assimp's ear clipping choose "
       "other diagonals, so the surface and its (open) volume differ"}};
  return files;
}

enum class Triangles { kSame, kOtherTriangulation };

// The two loads give the same welded mesh: counts, the vertices in the same order within
// float rounding, the same triangles, volume and topology.
void ExpectSameMesh(const LoadedMesh& built_in, const LoadedMesh& assimp,
                    Triangles triangles = Triangles::kSame) {
  ASSERT_EQ(built_in.mesh.vertices.size(), assimp.mesh.vertices.size());
  ASSERT_EQ(built_in.mesh.triangles.size(), assimp.mesh.triangles.size());
  // Both round the file's decimals to float; assimp's own conversion may be an ulp off.
  const double tolerance = 4 * 1.2e-7 * std::max(1.0, MaxAbsCoordinate(assimp.mesh));
  int far = 0;
  for (std::size_t i = 0; i < assimp.mesh.vertices.size(); ++i) {
    if ((built_in.mesh.vertices[i] - assimp.mesh.vertices[i]).cwiseAbs().maxCoeff() > tolerance) {
      ++far;
    }
  }
  EXPECT_EQ(far, 0) << "vertices apart by more than " << tolerance;
  if (triangles == Triangles::kOtherTriangulation) return;
  int different_triangles = 0;
  for (std::size_t t = 0; t < assimp.mesh.triangles.size(); ++t) {
    if (built_in.mesh.triangles[t] != assimp.mesh.triangles[t]) ++different_triangles;
  }
  EXPECT_EQ(different_triangles, 0);
  const double volume = SignedVolume(assimp.mesh);
  EXPECT_NEAR(SignedVolume(built_in.mesh), volume, 1e-6 * std::abs(volume) + 1e-12);
  const MeshReport& a = built_in.report;
  const MeshReport& b = assimp.report;
  EXPECT_EQ(a.format, b.format);
  EXPECT_EQ(a.input_triangles, b.input_triangles);
  EXPECT_EQ(a.degenerate_triangles, b.degenerate_triangles);
  EXPECT_EQ(a.bodies, b.bodies);
  EXPECT_EQ(a.boundary_edges, b.boundary_edges);
  EXPECT_EQ(a.nonmanifold_edges, b.nonmanifold_edges);
  EXPECT_EQ(a.misoriented_edges, b.misoriented_edges);
  EXPECT_EQ(a.flipped_triangles, b.flipped_triangles);
  EXPECT_EQ(a.watertight, b.watertight);
  EXPECT_EQ(a.warnings, b.warnings);
}

// ---------------------------------------------------------------------------------------------
// The corpus: posedb's readers against assimp on every STL, OBJ and PLY file.

TEST(MeshReadersTest, EveryCorpusFileGivesAssimpsWeldedMeshOrAssimpsError) {
  std::map<std::string, int> taken;  // per extension, files the built-in reader read
  int both_loaded = 0;
  for (const testing::ManifestRow& row : testing::ReadManifest()) {
    const std::string extension = ExtensionOf(row.path);
    if (extension != "stl" && extension != "obj" && extension != "ply") continue;
    SCOPED_TRACE(row.path);
    const std::string path = testing::MeshCorpusDir() + "/" + row.path;
    const auto built_in = ReadMeshFile(path, WithReaders(MeshReaders::kBuiltInFirst));
    const auto assimp = ReadMeshFile(path, WithReaders(MeshReaders::kAssimpOnly));
    ASSERT_EQ(built_in.ok(), assimp.ok())
        << (built_in.ok() ? assimp.status() : built_in.status()).ToString();
    const bool built_in_took = BuiltInReaderTakes(ReadFileBytes(path), extension);
    if (built_in_took) ++taken[extension];
    if (!assimp.ok()) {
      EXPECT_EQ(built_in.status().code(), assimp.status().code()) << built_in.status();
      EXPECT_EQ(built_in.status().reason(), assimp.status().reason()) << built_in.status();
      continue;
    }
    ++both_loaded;
    ExpectSameMesh(*built_in, *assimp,
                   OtherTriangulation().count(row.path) > 0 ? Triangles::kOtherTriangulation
                                                            : Triangles::kSame);
  }
  // The readers must really have been used, not handed everything to assimp.
  EXPECT_GE(both_loaded, 60);
  EXPECT_GE(taken["stl"], 50);
  EXPECT_GE(taken["obj"], 12);
  EXPECT_GE(taken["ply"], 4);
}

// The malformed files assimp 5.2.5 gets wrong or reads silently are not the readers' to take.
TEST(MeshReadersTest, MalformedStlIsLeftToTheCheckedPath) {
  for (const char* path : {"debian-openscad-testdata/stl/toomanyvertices.stl",
                           "debian-openscad-testdata/stl/invalidvertex.stl",
                           "debian-openscad-testdata/stl/unparseable.stl",
                           "debian-openscad-testdata/stl/empty2.stl"}) {
    SCOPED_TRACE(path);
    EXPECT_FALSE(ReadStlSoup(ReadFileBytes(CorpusMesh(path)), kNoLimit).has_value());
  }
  const auto four = ReadMeshFile(CorpusMesh("debian-openscad-testdata/stl/toomanyvertices.stl"),
                                 WithReaders(MeshReaders::kBuiltInFirst));
  ASSERT_FALSE(four.ok());
  EXPECT_EQ(four.status().reason(), "unreadable");
  EXPECT_NE(four.status().message().find("4 vertices"), std::string::npos) << four.status();
}

// ---------------------------------------------------------------------------------------------
// Generated files: the pulley of issue 18 in every format the readers take.

TEST(MeshReadersTest, ThePulleyIsTheSameMeshInEveryFormat) {
  const TriangleMesh pulley = testing::Pulley(90);
  ASSERT_EQ(pulley.vertices.size(), 37u * 90u);
  const std::vector<std::pair<std::string, std::string>> files = {
      {testing::EncodeBinaryStl(pulley), "stl"},
      {testing::EncodeAsciiStl(pulley), "stl"},
      {testing::EncodeObj(pulley), "obj"},
      {testing::EncodePly(pulley, testing::PlyEncoding::kAscii), "ply"},
      {testing::EncodePly(pulley, testing::PlyEncoding::kBinaryLittleEndian), "ply"}};
  for (const auto& [bytes, hint] : files) {
    SCOPED_TRACE(hint + " of " + std::to_string(bytes.size()) + " bytes");
    EXPECT_TRUE(BuiltInReaderTakes(bytes, hint));
    const auto built_in = ReadMeshFromMemory(bytes, WithReaders(MeshReaders::kBuiltInFirst, hint));
    const auto assimp = ReadMeshFromMemory(bytes, WithReaders(MeshReaders::kAssimpOnly, hint));
    ASSERT_TRUE(built_in.ok()) << built_in.status();
    ASSERT_TRUE(assimp.ok()) << assimp.status();
    ExpectSameMesh(*built_in, *assimp);
    EXPECT_EQ(built_in->report.vertices, 37 * 90);
    EXPECT_EQ(built_in->report.triangles, 2 * 37 * 90);
    EXPECT_TRUE(built_in->report.watertight);
    EXPECT_EQ(built_in->report.bodies, 1);
  }
}

// ---------------------------------------------------------------------------------------------
// Features of each format.

TEST(MeshReadersTest, ObjPolygonsNegativeIndicesAndIgnoredStatements) {
  // A unit cube: quads, one face as a triangle pair with negative indices, texture and normal
  // indices, and the statements a CAD export adds.
  const std::string obj =
      "# cube\nmtllib cube.mtl\no Cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
      "v 0 0 1\nv 1 0 1\nv 1 1 1\r\nv 0 1 1 0.5 0.5 0.5\nvt 0 0\nvn 0 0 1\ng side\n"
      "usemtl steel\ns off\nf 1 4 3 2\nf 5/1 6/1 7/1 8/1\nf 1//1 2//1 6//1 5//1\n"
      "f 2/1/1 3/1/1 7/1/1 6/1/1\nf -6 -5 -1\nf -6 -1 -2  # a comment\nf 4 1 5 8\n";
  const std::optional<MeshSoup> soup = ReadObjSoup(obj, kNoLimit);
  ASSERT_TRUE(soup.has_value());
  EXPECT_EQ(soup->positions.size(), 8u);
  ASSERT_EQ(soup->triangles.size(), 12u);
  // The fan of `f 1 4 3 2` and the negative indices resolved against 8 vertices.
  EXPECT_EQ(soup->triangles[0], (std::array<std::uint32_t, 3>{0, 3, 2}));
  EXPECT_EQ(soup->triangles[1], (std::array<std::uint32_t, 3>{0, 2, 1}));
  EXPECT_EQ(soup->triangles[8], (std::array<std::uint32_t, 3>{2, 3, 7}));
  const auto loaded = ReadMeshFromMemory(obj, WithReaders(MeshReaders::kBuiltInFirst, "obj"));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->report.format, "obj");
  EXPECT_EQ(loaded->report.vertices, 8);
  EXPECT_EQ(loaded->report.triangles, 12);
  EXPECT_TRUE(loaded->report.watertight);
  EXPECT_NEAR(SignedVolume(loaded->mesh), 1.0, 1e-12);
}

TEST(MeshReadersTest, ObjItDoesNotReadGoesToAssimp) {
  const std::string tetrahedron = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n";
  for (const std::string& tail : {std::string("f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 5\n"),  // range
                                  std::string("f 1 3 2\nl 1 2\n"),                      // line
                                  std::string("f 1 3\n"),                               // 2 corners
                                  std::string("f 1 3 x\n"),                             // number
                                  std::string("f 0 1 2\n"),                             // zero
                                  std::string("f -5 1 2\n"),            // before the first vertex
                                  std::string("f 1 3 2\nv 1 1 1 1\n"),  // w
                                  std::string("f 1 3 2\ncurv 0 1 1 2\n")}) {
    SCOPED_TRACE(tail);
    EXPECT_FALSE(ReadObjSoup(tetrahedron + tail, kNoLimit).has_value());
  }
  // Without a hint OBJ content is not taken (it has no signature); assimp detects it.
  const std::string obj = tetrahedron + "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  const auto loaded = ReadMeshFromMemory(obj, WithReaders(MeshReaders::kBuiltInFirst));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->report.format, "obj");
  EXPECT_EQ(loaded->report.vertices, 4);
}

// A tetrahedron as PLY with double coordinates, extra properties and an extra element, in
// each encoding.
std::string TetrahedronPly(const std::string& format, bool big_endian) {
  std::string ply = "ply\r\nformat " + format +
                    " 1.0\r\ncomment made by hand\r\nelement vertex 4\r\nproperty uchar red\r\n"
                    "property double x\r\nproperty double y\r\nproperty double z\r\n"
                    "property float confidence\r\nelement face 3\r\n"
                    "property list uchar int vertex_indices\r\nproperty short flags\r\n"
                    "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\n"
                    "end_header\r\n";
  const double xyz[4][3] = {{0, 0, 0}, {1.5, 0, 0}, {0, 2.25, 0}, {0, 0, 3}};
  // One quad (fanned into two) and two triangles: the four faces of the tetrahedron.
  if (format == "ascii") {
    for (const auto& p : xyz) {
      ply += "7 " + std::to_string(p[0]) + " " + std::to_string(p[1]) + " " + std::to_string(p[2]) +
             " 0.5\n";
    }
    ply += "4 0 2 1 3 9\n3 0 3 2 0\n3 1 2 3 -1\n0 1\n";
    return ply;
  }
  const auto put = [&](const void* value, std::size_t size) {
    char bytes[8];
    std::memcpy(bytes, value, size);
    if (big_endian) std::reverse(bytes, bytes + size);
    ply.append(bytes, size);
  };
  for (const auto& p : xyz) {
    const std::uint8_t red = 7;
    put(&red, 1);
    for (double c : p) put(&c, 8);
    const float confidence = 0.5f;
    put(&confidence, 4);
  }
  const std::vector<std::vector<int>> written = {{0, 2, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  for (const auto& face : written) {
    const std::uint8_t n = static_cast<std::uint8_t>(face.size());
    put(&n, 1);
    for (int index : face) put(&index, 4);
    const std::int16_t flags = -1;
    put(&flags, 2);
  }
  const std::int32_t edge[2] = {0, 1};
  put(&edge[0], 4);
  put(&edge[1], 4);
  return ply;
}

TEST(MeshReadersTest, PlyInEachEncodingWithOtherPropertiesAndElements) {
  for (const auto& [format, big_endian] : {std::pair{std::string("ascii"), false},
                                           std::pair{std::string("binary_little_endian"), false},
                                           std::pair{std::string("binary_big_endian"), true}}) {
    SCOPED_TRACE(format);
    const std::string ply = TetrahedronPly(format, big_endian);
    const std::optional<MeshSoup> soup = ReadPlySoup(ply, kNoLimit);
    ASSERT_TRUE(soup.has_value());
    ASSERT_EQ(soup->positions.size(), 4u);
    EXPECT_EQ(soup->positions[2][1], 2.25f);
    EXPECT_EQ(soup->positions[3][2], 3.0f);
    ASSERT_EQ(soup->triangles.size(), 4u);  // the quad fanned into two
    EXPECT_EQ(soup->triangles[1], (std::array<std::uint32_t, 3>{0, 1, 3}));
    const auto loaded = ReadMeshFromMemory(ply, WithReaders(MeshReaders::kBuiltInFirst, "ply"));
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    EXPECT_EQ(loaded->report.format, "ply");
    EXPECT_EQ(loaded->report.vertices, 4);
    EXPECT_TRUE(loaded->report.watertight);
    EXPECT_NEAR(SignedVolume(loaded->mesh), 1.5 * 2.25 * 3 / 6, 1e-12);
    const auto assimp = ReadMeshFromMemory(ply, WithReaders(MeshReaders::kAssimpOnly, "ply"));
    if (assimp.ok()) {
      EXPECT_EQ(assimp->report.vertices, 4);
      EXPECT_NEAR(SignedVolume(assimp->mesh), SignedVolume(loaded->mesh), 1e-9);
    }
  }
}

TEST(MeshReadersTest, TruncatedOrLyingPlyIsNotTaken) {
  const std::string ply = TetrahedronPly("binary_little_endian", false);
  for (std::size_t cut : {1, 9, 30, 60}) {
    SCOPED_TRACE(cut);
    EXPECT_FALSE(ReadPlySoup(ply.substr(0, ply.size() - cut), kNoLimit).has_value());
  }
  std::string lying = ply;
  lying.replace(lying.find("vertex 4"), 8, "vertex 9");
  EXPECT_FALSE(ReadPlySoup(lying, kNoLimit).has_value());
  std::string out_of_range = TetrahedronPly("ascii", false);
  out_of_range.replace(out_of_range.find("3 1 2 3 -1"), 10, "3 1 2 4 -1");
  EXPECT_FALSE(ReadPlySoup(out_of_range, kNoLimit).has_value());
  EXPECT_FALSE(ReadPlySoup("ply\nformat ascii 1.0\nelement vertex 1\n", kNoLimit).has_value());
}

// The readers' own decimal conversion (Clinger's fast path) against std::from_chars, which
// rounds correctly: every float bit-identical, in the formats exporters write and beyond.
TEST(MeshReadersTest, DecimalsRoundToTheNearestFloat) {
  std::mt19937_64 random(18);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<std::string> numbers = {"0",
                                      "-0",
                                      "1.",
                                      ".5",
                                      "+2.5",
                                      "16777217",
                                      "0.1",
                                      "3.4e38",
                                      "1e-38",
                                      "1.17549435e-38",
                                      "123456789012345678",
                                      "1e22",
                                      "1e23",
                                      "33554431",
                                      "0.30000001192092896"};
  char text[64];
  for (int i = 0; i < 30000; ++i) {
    const double value = unit(random) * std::pow(10.0, static_cast<int>(random() % 13) - 6);
    const char* format = i % 4 == 0 ? "%.9g" : i % 4 == 1 ? "%.6f" : i % 4 == 2 ? "%e" : "%.17g";
    std::snprintf(text, sizeof text, format, value);
    numbers.emplace_back(text);
  }
  while (numbers.size() % 9 != 0) numbers.emplace_back("7");
  std::string stl = "solid numbers\n";
  for (std::size_t i = 0; i < numbers.size(); i += 9) {
    stl += "facet normal 0 0 1\nouter loop\n";
    for (int k = 0; k < 9; k += 3) {
      stl +=
          "vertex " + numbers[i + k] + " " + numbers[i + k + 1] + " " + numbers[i + k + 2] + "\n";
    }
    stl += "endloop\nendfacet\n";
  }
  stl += "endsolid numbers\n";
  const std::optional<MeshSoup> soup = ReadStlSoup(stl, kNoLimit);
  ASSERT_TRUE(soup.has_value());
  ASSERT_EQ(soup->positions.size() * 3, numbers.size());
  int wrong = 0;
  for (std::size_t i = 0; i < numbers.size(); ++i) {
    const std::string& n = numbers[i];
    const char* first = n.data() + (n[0] == '+' ? 1 : 0);
    float expected = 0;
    std::from_chars(first, n.data() + n.size(), expected);
    const float got = soup->positions[i / 3][i % 3];
    if (std::memcmp(&got, &expected, sizeof got) != 0) {
      ++wrong;
      ADD_FAILURE() << n << ": " << got << " instead of " << expected;
      if (wrong > 5) break;
    }
  }
  EXPECT_EQ(wrong, 0);
}

// The decimal parser takes up to eight digits in one step: runs of every length on both sides
// of the point, a number that ends the file (fewer than eight bytes left), and a digit run
// ended by a byte just outside '0' to '9' or above 0xF9 (where the step's + 6 carries).
TEST(MeshReadersTest, DigitRunsOfEveryLengthAndAtTheFileEnd) {
  std::mt19937 random(8);
  std::vector<std::string> numbers;
  for (int whole = 1; whole <= 18; ++whole) {
    for (int fraction = 0; fraction <= 12; ++fraction) {
      std::string n = whole % 3 == 0 ? "-" : "";
      for (int k = 0; k < whole + fraction; ++k) {
        if (k == whole) n += '.';
        n += static_cast<char>('0' + random() % 10);
      }
      numbers.push_back(n);
    }
  }
  while (numbers.size() % 3 != 0) numbers.emplace_back("9");
  // OBJ: the face first, so that the file can end in the last coordinate, without a newline.
  std::string obj = "f 1 2 3\n";
  for (std::size_t i = 0; i < numbers.size(); i += 3) {
    obj += "\nv " + numbers[i] + " " + numbers[i + 1] + " " + numbers[i + 2];
  }
  const std::optional<MeshSoup> soup = ReadObjSoup(obj, kNoLimit);
  ASSERT_TRUE(soup.has_value());
  ASSERT_EQ(soup->positions.size() * 3, numbers.size());
  for (std::size_t i = 0; i < numbers.size(); ++i) {
    float expected = 0;
    std::from_chars(numbers[i].data(), numbers[i].data() + numbers[i].size(), expected);
    EXPECT_EQ(std::bit_cast<std::uint32_t>(soup->positions[i / 3][i % 3]),
              std::bit_cast<std::uint32_t>(expected))
        << numbers[i];
  }
  for (const char* stop : {":", "/", "\xfa", "\xff"}) {
    const std::string line = std::string("12345") + stop + "6";
    EXPECT_FALSE(ReadObjSoup("v " + line + " 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", kNoLimit))
        << "a coordinate " << line;
  }
}

TEST(MeshReadersTest, BinaryStlLimitAndSolidHeader) {
  const TriangleMesh box = testing::Box(1, 2, 3);
  std::string stl = testing::EncodeBinaryStl(box);
  stl.replace(0, 5, "solid");  // a binary header may say "solid"; the size decides
  const std::optional<MeshSoup> soup = ReadStlSoup(stl, kNoLimit);
  ASSERT_TRUE(soup.has_value());
  EXPECT_EQ(soup->TriangleCount(), 12u);
  EXPECT_FALSE(ReadStlSoup(stl, 11).has_value());
  LoadOptions few;
  few.max_triangles = 11;
  const auto loaded = ReadMeshFromMemory(stl, few);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().reason(), "too_large");
}

TEST(MeshReadersTest, AsciiStlKeywordsInAnyCaseAndSeveralSolids) {
  const TriangleMesh box = testing::Box(1, 2, 3);
  std::string text = testing::EncodeAsciiStl(box, "upper");
  for (const char* word : {"facet", "normal", "outer", "loop", "vertex"}) {
    std::string upper(word);
    for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    for (std::size_t at = text.find(word); at != std::string::npos; at = text.find(word, at)) {
      text.replace(at, upper.size(), upper);
    }
  }
  ASSERT_NE(text.find("endFACET"), std::string::npos);
  const Eigen::Isometry3d X(Eigen::Translation3d(5, 0, 0));
  const std::string two =
      text + testing::EncodeAsciiStl(testing::Transformed(testing::Box(1, 1, 1), X), "second");
  const std::optional<MeshSoup> soup = ReadStlSoup(two, kNoLimit);
  ASSERT_TRUE(soup.has_value());
  EXPECT_EQ(soup->TriangleCount(), 24u);
  const auto loaded = ReadMeshFromMemory(two, WithReaders(MeshReaders::kBuiltInFirst, "stl"));
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->report.input_triangles, 24);
  EXPECT_EQ(loaded->report.bodies, 2);
}

}  // namespace
}  // namespace posedb::geometry
