#include "geometry/convex_hull.h"

#include <algorithm>
#include <cstdint>
#include <map>
#include <random>
#include <set>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "tests/support/shapes.h"

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;

// Every input point lies on the inner side of every hull triangle (within round-off), each
// triangle is non-degenerate, and the surface is a closed sphere: V - E + F = 2.
void ExpectValidHull(const ConvexHull& hull, const std::vector<Vector3d>& points) {
  double extent = 0;
  for (const Vector3d& p : points) extent = std::max(extent, p.norm());
  std::set<std::pair<int, int>> edges;
  for (const Triangle& t : hull.triangles) {
    const Vector3d& a = hull.vertices[t[0]];
    const Vector3d n = (hull.vertices[t[1]] - a).cross(hull.vertices[t[2]] - a);
    ASSERT_GT(n.norm(), 0);
    for (const Vector3d& p : points) EXPECT_LE(n.normalized().dot(p - a), 1e-9 * extent);
    for (int k = 0; k < 3; ++k) edges.emplace(t[k], t[(k + 1) % 3]);
  }
  for (const auto& [a, b] : edges) EXPECT_TRUE(edges.count({b, a})) << "edge without twin";
  const long euler = static_cast<long>(hull.vertices.size()) -
                     static_cast<long>(edges.size() / 2) +
                     static_cast<long>(hull.triangles.size());
  EXPECT_EQ(euler, 2);
  for (size_t i = 0; i < hull.vertices.size(); ++i) {
    ASSERT_GE(hull.source_index[i], 0);
    EXPECT_EQ(points[hull.source_index[i]], hull.vertices[i]);
  }
}

TEST(ConvexHullTest, CubeWithDuplicatesAndInteriorPointsHasEightCorners) {
  std::vector<Vector3d> points = testing::Box(10, 10, 10).vertices;
  const std::vector<Vector3d> corners = points;
  points.insert(points.end(), corners.begin(), corners.end());  // duplicates
  std::mt19937 random(1);
  std::uniform_real_distribution<double> inside(0.5, 9.5);
  for (int i = 0; i < 500; ++i) points.emplace_back(inside(random), inside(random), inside(random));
  const auto hull = ConvexHullOf(points);
  ASSERT_TRUE(hull.ok()) << hull.status();
  EXPECT_EQ(hull->vertices.size(), 8u);
  EXPECT_EQ(hull->triangles.size(), 12u);
  ExpectValidHull(*hull, points);
}

TEST(ConvexHullTest, PointsInsideFacesAndEdgesAreNotCorners) {
  // An unjittered subdivided box: lattice points on every face and edge.
  const TriangleMesh grid = testing::ScannedBox(30, 20, 10, 1.0, 0.0, 1);
  const auto hull = ConvexHullOf(grid.vertices);
  ASSERT_TRUE(hull.ok()) << hull.status();
  EXPECT_EQ(hull->vertices.size(), 8u);
  ExpectValidHull(*hull, grid.vertices);
}

TEST(ConvexHullTest, FineCylinderKeepsEveryRimPointAndDropsTheCapCentres) {
  const TriangleMesh cylinder = testing::Cylinder(10, 30, 1024);
  const auto hull = ConvexHullOf(cylinder.vertices);
  ASSERT_TRUE(hull.ok()) << hull.status();
  EXPECT_EQ(hull->vertices.size(), 2048u);
  ExpectValidHull(*hull, cylinder.vertices);
}

TEST(ConvexHullTest, RandomCloudHullContainsEveryPoint) {
  std::vector<Vector3d> points;
  std::mt19937 random(7);
  std::normal_distribution<double> gauss(0, 10);
  for (int i = 0; i < 5000; ++i) points.emplace_back(gauss(random), gauss(random), gauss(random));
  const auto hull = ConvexHullOf(points);
  ASSERT_TRUE(hull.ok());
  EXPECT_GT(hull->vertices.size(), 20u);
  ExpectValidHull(*hull, points);
}

TEST(ConvexHullTest, DegenerateInputsAreClearErrors) {
  const std::vector<Vector3d> three = {Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0, 1, 0)};
  EXPECT_EQ(ConvexHullOf(three).status().reason(), "zero_volume");

  std::vector<Vector3d> same(10, Vector3d(1, 2, 3));
  EXPECT_EQ(ConvexHullOf(same).status().message(), "all points coincide: the part has no volume");

  std::vector<Vector3d> line;
  for (int i = 0; i < 10; ++i) line.emplace_back(i, 2 * i, 3 * i);
  EXPECT_EQ(ConvexHullOf(line).status().message(),
            "all points are collinear: the part has no volume");

  std::vector<Vector3d> plane;
  for (int i = 0; i < 10; ++i) plane.emplace_back(i, (i * i) % 7, 5);
  const auto flat = ConvexHullOf(plane);
  EXPECT_EQ(flat.status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_EQ(flat.status().message(), "all points are coplanar: the part has no volume");

  std::vector<Vector3d> bad = testing::Box(1, 1, 1).vertices;
  bad[3].x() = std::nan("");
  EXPECT_EQ(ConvexHullOf(bad).status().reason(), "non_finite");
}

TEST(ConvexHullTest, ThinPlateIsNotFlat) {
  // 100 x 100 x 0.01 mm: thin but solid; the flatness test is relative but not that loose.
  const auto hull = ConvexHullOf(testing::Box(100, 100, 0.01).vertices);
  ASSERT_TRUE(hull.ok()) << hull.status();
  EXPECT_EQ(hull->vertices.size(), 8u);
}

TEST(ConvexHullTest, SurfaceModeMayKeepCoplanarPointsButIsStillAHull) {
  const TriangleMesh grid = testing::ScannedBox(30, 20, 10, 5.0, 0.0, 1);
  const auto hull = ConvexHullOf(grid.vertices, HullPoints::kSurface);
  ASSERT_TRUE(hull.ok());
  EXPECT_GE(hull->vertices.size(), 8u);
  ExpectValidHull(*hull, grid.vertices);
}

// Large inputs: the hull is the one hull of all the points, whatever their order, and a flat
// subset (the first half of a plate's points) does not upset it.
TEST(ConvexHullTest, LargeSphereCloudKeepsEveryPointInAnyOrder) {
  std::vector<Vector3d> points;
  std::mt19937 random(11);
  std::normal_distribution<double> gauss(0, 1);
  std::uniform_real_distribution<double> radius(0, 0.9);
  for (int i = 0; i < 9000; ++i) {
    points.push_back(50 * Vector3d(gauss(random), gauss(random), gauss(random)).normalized());
  }
  for (int i = 0; i < 3000; ++i) {
    points.push_back(50 * radius(random) *
                     Vector3d(gauss(random), gauss(random), gauss(random)).normalized());
  }
  const auto hull = ConvexHullOf(points);
  ASSERT_TRUE(hull.ok()) << hull.status();
  EXPECT_EQ(hull->vertices.size(), 9000u);
  ExpectValidHull(*hull, points);

  std::vector<Vector3d> shuffled = points;
  std::shuffle(shuffled.begin(), shuffled.end(), random);
  const auto again = ConvexHullOf(shuffled);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->vertices, hull->vertices);
  EXPECT_EQ(again->triangles, hull->triangles);
}

TEST(ConvexHullTest, LargeInputWhoseFirstHalfIsFlat) {
  // A plate's points listed face by face: the first half all on its bottom face.
  std::vector<Vector3d> points;
  for (int i = 0; i < 100; ++i) {
    for (int j = 0; j < 100; ++j) points.emplace_back(i, j, 0);
  }
  for (int i = 0; i < 100; ++i) {
    for (int j = 0; j < 100; ++j) points.emplace_back(i, j, 2);
  }
  const auto hull = ConvexHullOf(points);
  ASSERT_TRUE(hull.ok()) << hull.status();
  EXPECT_EQ(hull->vertices.size(), 8u);
  EXPECT_EQ(hull->triangles.size(), 12u);
  ExpectValidHull(*hull, points);
}

}  // namespace
}  // namespace posedb::geometry
