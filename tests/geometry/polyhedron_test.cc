#include "geometry/polyhedron.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "geometry/convex_hull.h"
#include "tests/support/shapes.h"

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;

// The six planes of a cube of half-width 1 around the origin: |x|, |y|, |z| <= 1.
void CubePlanes(std::vector<Vector3d>& normals, std::vector<double>& heights) {
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {1.0, -1.0}) {
      Vector3d n = Vector3d::Zero();
      n[axis] = sign;
      normals.push_back(n);
      heights.push_back(1.0);
    }
  }
}

core::Result<ConvexPolyhedron> Cube() {
  std::vector<Vector3d> normals;
  std::vector<double> heights;
  CubePlanes(normals, heights);
  return PolyhedronFromPlanes(normals, heights, 1e-9);
}

TEST(PolyhedronTest, CubeFromItsSixPlanes) {
  const auto cube = Cube();
  ASSERT_TRUE(cube.ok()) << cube.status();
  EXPECT_EQ(cube->vertices.size(), 8u);
  ASSERT_EQ(cube->faces.size(), 6u);
  for (const Vector3d& v : cube->vertices) {
    EXPECT_NEAR(v.cwiseAbs().minCoeff(), 1.0, 1e-12);  // every corner is (+-1, +-1, +-1)
  }
  for (size_t f = 0; f < cube->faces.size(); ++f) {
    EXPECT_EQ(cube->faces[f].size(), 4u);
    for (int v : cube->faces[f]) {
      EXPECT_NEAR(cube->normals[f].dot(cube->vertices[v]), cube->heights[f], 1e-12);
    }
  }
  const auto topology = BuildTopology(*cube);
  ASSERT_TRUE(topology.ok()) << topology.status();
  EXPECT_EQ(topology->edge_count, 12);
  for (size_t f = 0; f < cube->faces.size(); ++f) {
    for (int g : topology->neighbor[f]) {
      // Neighbouring faces of a cube are perpendicular, never opposite.
      EXPECT_NEAR(cube->normals[f].dot(cube->normals[g]), 0.0, 1e-12);
    }
  }
  for (size_t v = 0; v < cube->vertices.size(); ++v) {
    EXPECT_EQ(topology->vertex_faces[v].size(), 3u);
    EXPECT_EQ(topology->vertex_neighbors[v].size(), 3u);
  }
}

TEST(PolyhedronTest, PlaneThroughACornerIsLeftOutAndACuttingPlaneAddsAFace) {
  std::vector<Vector3d> normals;
  std::vector<double> heights;
  CubePlanes(normals, heights);
  const Vector3d diagonal = Vector3d(1, 1, 1).normalized();
  normals.push_back(diagonal);
  heights.push_back(std::sqrt(3.0));  // touches the corner (1, 1, 1) only
  const auto touching = PolyhedronFromPlanes(normals, heights, 1e-9);
  ASSERT_TRUE(touching.ok()) << touching.status();
  EXPECT_EQ(touching->faces.size(), 6u);
  EXPECT_EQ(touching->vertices.size(), 8u);

  heights.back() = std::sqrt(3.0) - 0.5;  // cuts the corner off: a triangle
  const auto cut = PolyhedronFromPlanes(normals, heights, 1e-9);
  ASSERT_TRUE(cut.ok()) << cut.status();
  EXPECT_EQ(cut->faces.size(), 7u);
  EXPECT_EQ(cut->vertices.size(), 10u);
  const auto it = std::find(cut->source.begin(), cut->source.end(), 6);
  ASSERT_NE(it, cut->source.end());
  EXPECT_EQ(cut->faces[static_cast<size_t>(it - cut->source.begin())].size(), 3u);
  const auto topology = BuildTopology(*cut);
  ASSERT_TRUE(topology.ok()) << topology.status();
  EXPECT_EQ(topology->edge_count, 15);
}

TEST(PolyhedronTest, ACentreOnAPlaneIsAnError) {
  std::vector<Vector3d> normals;
  std::vector<double> heights;
  CubePlanes(normals, heights);
  heights[2] = 0;
  EXPECT_EQ(PolyhedronFromPlanes(normals, heights, 1e-9).status().reason(), "com_outside_hull");
}

TEST(PolyhedronTest, BrokenFaceListsAreClearErrors) {
  const auto cube = Cube();
  ASSERT_TRUE(cube.ok()) << cube.status();

  ConvexPolyhedron open = *cube;  // one face missing: its four edges have no twin
  open.faces.pop_back();
  EXPECT_EQ(BuildTopology(open).status().message(), "an edge has no twin");

  ConvexPolyhedron twice = *cube;  // a face listed twice: its edges repeat in one direction
  twice.faces.push_back(twice.faces[0]);
  EXPECT_EQ(BuildTopology(twice).status().message(), "an edge is used twice in the same direction");

  ConvexPolyhedron dangling = *cube;
  dangling.faces[0][0] = 8;
  EXPECT_EQ(BuildTopology(dangling).status().message(),
            "a face refers to a vertex that does not exist");
}

TEST(MergeHullTrianglesTest, BoxHullGivesSixFacesOfTwoTriangles) {
  const auto hull = ConvexHullOf(testing::Box(30, 20, 10).vertices);
  ASSERT_TRUE(hull.ok()) << hull.status();
  const std::vector<MergedFace> faces = MergeHullTriangles(*hull, 2.0);
  ASSERT_EQ(faces.size(), 6u);
  std::set<int> seen;
  for (const MergedFace& face : faces) {
    EXPECT_EQ(face.triangles.size(), 2u);
    for (int t : face.triangles) EXPECT_TRUE(seen.insert(t).second) << "triangle in two faces";
    EXPECT_NEAR(face.normal.cwiseAbs().maxCoeff(), 1.0, 1e-12);
  }
  // Largest first: the two 30 x 20 faces.
  EXPECT_NEAR(faces[0].area_mm2, 600, 1e-9);
  EXPECT_NEAR(faces[1].area_mm2, 600, 1e-9);
  EXPECT_NEAR(faces[5].area_mm2, 200, 1e-9);
}

}  // namespace
}  // namespace posedb::geometry
