// ConvexHullOf's own quickhull (issue 18) against the CGAL hull it replaced
// (internal::ConvexHullOfByCgal): the same corners, triangles and source indices, bit for bit,
// on every STL, OBJ and PLY of tests/data and on generated point sets built to be hard for a
// hull: exact coplanar caps, cospherical, collinear and duplicate points.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "geometry/convex_hull.h"
#include "geometry/mesh_io.h"
#include "tests/support/shapes.h"
#include "tests/support/stl_writer.h"
#include "tests/support/test_paths.h"

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;

void ExpectSameAnswer(const core::Result<ConvexHull>& own, const core::Result<ConvexHull>& cgal) {
  ASSERT_EQ(own.ok(), cgal.ok()) << own.status() << " / " << cgal.status();
  if (!own.ok()) {
    EXPECT_EQ(own.status().reason(), cgal.status().reason());
    return;
  }
  ASSERT_EQ(own->vertices.size(), cgal->vertices.size());
  for (size_t i = 0; i < own->vertices.size(); ++i) {
    ASSERT_EQ(own->vertices[i], cgal->vertices[i]) << "vertex " << i;
  }
  EXPECT_EQ(own->source_index, cgal->source_index);
  EXPECT_EQ(own->triangles, cgal->triangles);
}

// ConvexHullOf gives CGAL's answer (the same hull, or the same error): the answer before the
// own quickhull, and that of CGAL's surface under the same corner rule.
void ExpectSameHull(const std::vector<Vector3d>& points, const std::string& label) {
  SCOPED_TRACE(label);
  const auto own = ConvexHullOf(points);
  {
    SCOPED_TRACE("against the CGAL path as it was");
    ExpectSameAnswer(own, internal::ConvexHullOfByCgal(points));
  }
  SCOPED_TRACE("against CGAL's surface judged by planar faces");
  ExpectSameAnswer(own, internal::ConvexHullOfByCgalWithPlanarFaces(points));
}

bool IsStlObjOrPly(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return extension == ".stl" || extension == ".obj" || extension == ".ply";
}

// Every STL, OBJ and PLY under tests/data, and every corpus file of the manifest that assimp
// reads (3MF, OFF, glTF, ...: the heart gears are a 3MF).
std::set<std::string> CorpusFiles() {
  std::set<std::string> files;
  for (const auto& entry :
       std::filesystem::recursive_directory_iterator(testing::MeshCorpusDir())) {
    if (entry.is_regular_file() && IsStlObjOrPly(entry.path())) files.insert(entry.path().string());
  }
  for (const testing::ManifestRow& row : testing::ReadManifest()) {
    if (row.assimp == "ok" && row.status == "OK") {
      files.insert(testing::MeshCorpusDir() + "/" + row.path);
    }
  }
  return files;
}

TEST(ConvexHullEqualityTest, EveryCorpusMeshHasTheSameHullAsByCgal) {
  int compared = 0;
  for (const std::string& path : CorpusFiles()) {
    const auto loaded = ReadMeshFile(path, LoadOptions{});
    if (!loaded.ok()) continue;  // unreadable or flat files: mesh_io_test.cc
    ExpectSameHull(loaded->mesh.vertices, path);
    ++compared;
  }
  EXPECT_GE(compared, 115);  // 120 load
  std::printf("compared the hulls of %d corpus meshes\n", compared);
}

std::vector<Vector3d> RotatedAboutAnOddAxis(std::vector<Vector3d> points) {
  const Eigen::AngleAxisd rotation(0.7, Vector3d(1, 2, 3).normalized());
  for (Vector3d& p : points) p = rotation * p;
  return points;
}

// A cone: apex, a base circle of `segments` points and rings inside the (exactly planar) base.
std::vector<Vector3d> Cone(int segments) {
  std::vector<Vector3d> points{Vector3d(0, 0, 30)};
  for (double r : {15.0, 10.0, 5.0}) {
    for (int k = 0; k < segments; ++k) {
      const double angle = 2 * std::numbers::pi * k / segments;
      points.emplace_back(r * std::cos(angle), r * std::sin(angle), 0);
    }
  }
  points.emplace_back(0, 0, 0);
  return points;
}

// Every lattice point on the surface of an n x n x n cube: exactly coplanar faces, collinear
// edges, points inside faces and edges.
std::vector<Vector3d> CubeLatticeSurface(int n) {
  std::vector<Vector3d> points;
  for (int x = 0; x < n; ++x) {
    for (int y = 0; y < n; ++y) {
      for (int z = 0; z < n; ++z) {
        const auto on_face = [n](int c) { return c == 0 || c == n - 1; };
        if (on_face(x) || on_face(y) || on_face(z)) points.emplace_back(x, y, z);
      }
    }
  }
  return points;
}

// Integer points exactly on the sphere of radius^2 = 325 (many cospherical, and many
// coplanar on each circle of constant coordinate), plus the centre.
std::vector<Vector3d> IntegerSpherePoints() {
  std::vector<Vector3d> points{Vector3d::Zero()};
  for (int x = -18; x <= 18; ++x) {
    for (int y = -18; y <= 18; ++y) {
      for (int z = -18; z <= 18; ++z) {
        if (x * x + y * y + z * z == 325) points.emplace_back(x, y, z);
      }
    }
  }
  return points;
}

// Points on the twelve edges of a box, many collinear on each, and its centre.
std::vector<Vector3d> BoxEdgePoints(int per_edge) {
  std::vector<Vector3d> points{Vector3d(5, 4, 3)};
  for (int i = 0; i <= per_edge; ++i) {
    const double t = static_cast<double>(i) / per_edge;
    for (int a : {0, 1}) {
      for (int b : {0, 1}) {
        points.emplace_back(10 * t, 8 * a, 6 * b);
        points.emplace_back(10 * a, 8 * t, 6 * b);
        points.emplace_back(10 * a, 8 * b, 6 * t);
      }
    }
  }
  return points;
}

std::vector<Vector3d> RandomInCube(int count, std::uint32_t seed) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> coordinate(-10, 10);
  std::vector<Vector3d> points;
  for (int i = 0; i < count; ++i) {
    points.emplace_back(coordinate(random), coordinate(random), coordinate(random));
  }
  return points;
}

std::vector<Vector3d> RandomOnSphere(int count, std::uint32_t seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> normal;
  std::vector<Vector3d> points;
  for (int i = 0; i < count; ++i) {
    points.push_back(10 * Vector3d(normal(random), normal(random), normal(random)).normalized());
  }
  return points;
}

// The mesh's vertices as a binary STL file gives them back (float32, welded), through the real
// reader: the benchmark's meshes are such files.
std::vector<Vector3d> ThroughBinaryStl(const TriangleMesh& mesh) {
  const auto loaded = ReadMeshFromMemory(testing::EncodeBinaryStl(mesh), LoadOptions{});
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  return loaded.ok() ? loaded->mesh.vertices : std::vector<Vector3d>{};
}

struct HardCase {
  std::string name;
  std::vector<Vector3d> points;
};

std::vector<HardCase> HardCases() {
  return {
      {"cylinder256", testing::Cylinder(10, 20, 256).vertices},
      {"cylinder1024", testing::Cylinder(10, 20, 1024).vertices},
      {"cylinder1024_rotated", RotatedAboutAnOddAxis(testing::Cylinder(10, 20, 1024).vertices)},
      {"cone512", Cone(512)},
      {"sphere", testing::UvSphere(10, 48, 96).vertices},
      {"pulley730", testing::Pulley(730).vertices},
      // make_bench_meshes's pulley_27010v.stl and scanned_box_200k.stl: in float32, the scanned
      // box has corners within the tolerance of being flat next to exactly planar faces.
      {"pulley730_stl", ThroughBinaryStl(testing::Pulley(730))},
      {"scanned_box_stl", ThroughBinaryStl(testing::ScannedBox(60, 40, 20, 0.21, 0.02, 11))},
      {"pulley64_rotated", RotatedAboutAnOddAxis(testing::Pulley(64).vertices)},
      {"cube_lattice20", CubeLatticeSurface(20)},
      {"integer_sphere", IntegerSpherePoints()},
      {"box_edges", BoxEdgePoints(50)},
      {"hex_nut", testing::HexNut(13, 6.5, 8).vertices},
      {"random_cube", RandomInCube(5000, 7)},
      {"random_sphere", RandomOnSphere(3000, 8)},
  };
}

TEST(ConvexHullEqualityTest, HardPointSetsHaveTheSameHullAsByCgal) {
  for (const HardCase& hard : HardCases()) ExpectSameHull(hard.points, hard.name);
}

// Random subsets of the hard cases, shuffled, with duplicates: the quickhull gives CGAL's
// hull whichever points are there twice and in whatever order they come. Against CGAL's
// surface under the same corner rule: the old rule drops real corners of some of these (see
// OldCornerRuleDroppedRealCornersNextToSlivers).
TEST(ConvexHullEqualityTest, RandomSubsetsWithDuplicatesHaveTheSameHullAsByCgal) {
  std::mt19937 random(18);
  for (const HardCase& hard : HardCases()) {
    for (int round = 0; round < 4; ++round) {
      std::vector<Vector3d> subset;
      std::bernoulli_distribution keep(round == 0 ? 0.9 : 0.3);
      for (const Vector3d& p : hard.points) {
        if (keep(random)) subset.push_back(p);
      }
      const std::size_t kept = subset.size();
      std::uniform_int_distribution<std::size_t> pick(0, std::max<std::size_t>(kept, 1) - 1);
      for (std::size_t i = 0; i < kept / 4 && kept > 0; ++i) subset.push_back(subset[pick(random)]);
      std::shuffle(subset.begin(), subset.end(), random);
      SCOPED_TRACE(hard.name + " subset " + std::to_string(round));
      ExpectSameAnswer(ConvexHullOf(subset), internal::ConvexHullOfByCgalWithPlanarFaces(subset));
    }
  }
}

// A hex nut's points without some of them (the subset above that showed it): CGAL's surface
// put sliver triangles, whose rounded normal is zero, inside the flat top, and the old corner
// rule took them for the plane of every neighbour, so two real corners of the top hexagon were
// dropped and input points lay outside the hull. The planar-face rule keeps them.
TEST(ConvexHullEqualityTest, OldCornerRuleDroppedRealCornersNextToSlivers) {
  const std::vector<Vector3d> nut = testing::HexNut(13, 6.5, 8).vertices;
  std::mt19937 random(18);
  std::vector<Vector3d> subset;
  std::bernoulli_distribution keep(0.9);
  for (const Vector3d& p : nut) {
    if (keep(random)) subset.push_back(p);
  }
  std::shuffle(subset.begin(), subset.end(), random);
  const auto hull_outside = [&subset](const ConvexHull& hull) {
    int outside = 0;
    for (const Triangle& t : hull.triangles) {
      const Vector3d& a = hull.vertices[t[0]];
      const Vector3d n = (hull.vertices[t[1]] - a).cross(hull.vertices[t[2]] - a).normalized();
      for (const Vector3d& p : subset) outside += n.dot(p - a) > 1e-6 ? 1 : 0;
    }
    return outside;
  };
  const auto old = internal::ConvexHullOfByCgal(subset);
  const auto own = ConvexHullOf(subset);
  ASSERT_TRUE(old.ok() && own.ok());
  EXPECT_GT(hull_outside(*old), 0) << "the old rule kept every corner here after all";
  EXPECT_EQ(hull_outside(*own), 0);
  EXPECT_EQ(own->vertices.size(), old->vertices.size() + 2);
}

}  // namespace
}  // namespace posedb::geometry
