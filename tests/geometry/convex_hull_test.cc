#include "geometry/convex_hull.h"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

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
  const long euler = static_cast<long>(hull.vertices.size()) - static_cast<long>(edges.size() / 2) +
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
  EXPECT_EQ(flat.status().code(), core::StatusCode::kInvalidContent);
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

// Points a hair outside a face or an edge of a hull (float round-off on a flat, 1e-10 of the
// size) are on the first surface but are not corners: whether a few (removed one by one) or
// many (the corners hulled again), the hull equals the hull of the corners alone.
TEST(ConvexHullTest, PointsJustOutsideFacesAndEdgesAreNotCorners) {
  std::vector<Vector3d> sphere;
  std::mt19937 random(3);
  std::normal_distribution<double> gauss(0, 1);
  for (int i = 0; i < 500; ++i) {
    sphere.push_back(40 * Vector3d(gauss(random), gauss(random), gauss(random)).normalized());
  }
  const auto corners_only = ConvexHullOf(sphere);
  ASSERT_TRUE(corners_only.ok()) << corners_only.status();
  ASSERT_EQ(corners_only->vertices.size(), 500u);
  for (const int extra : {6, 60}) {
    std::vector<Vector3d> points = sphere;
    for (int i = 0; i < extra; ++i) {
      const Triangle& t = corners_only->triangles[7 * i % corners_only->triangles.size()];
      const Vector3d& a = corners_only->vertices[t[0]];
      const Vector3d& b = corners_only->vertices[t[1]];
      const Vector3d& c = corners_only->vertices[t[2]];
      const Vector3d out = (b - a).cross(c - a).normalized();
      // Alternately inside the face and on its first edge, just outside the hull.
      const Vector3d on = i % 2 == 0 ? Vector3d((a + b + c) / 3) : Vector3d((a + b) / 2);
      points.push_back(on + 4e-9 * out);
    }
    const auto hull = ConvexHullOf(points);
    ASSERT_TRUE(hull.ok()) << hull.status();
    EXPECT_EQ(hull->vertices, corners_only->vertices) << extra << " points off the corners";
    EXPECT_EQ(hull->triangles, corners_only->triangles) << extra << " points off the corners";
    for (size_t v = 0; v < hull->vertices.size(); ++v) {
      EXPECT_EQ(points[hull->source_index[v]], hull->vertices[v]);
    }
  }
}

// The triangulated surface alone, as the polar dual uses it: indices into the input, outward,
// closed, on every extreme point, the first of equal points, and no interior point.
TEST(HullSurfaceTrianglesTest, SphereCloudWithDuplicatesAndInteriorPoints) {
  std::vector<Vector3d> points;
  std::mt19937 random(5);
  std::normal_distribution<double> gauss(0, 1);
  for (int i = 0; i < 1000; ++i) {
    points.push_back(20 * Vector3d(gauss(random), gauss(random), gauss(random)).normalized());
  }
  for (int i = 0; i < 200; ++i) points.push_back(0.5 * points[i]);  // inside
  for (int i = 0; i < 100; ++i) points.push_back(points[i]);        // equal to an earlier one
  const auto triangles = HullSurfaceTriangles(points);
  ASSERT_TRUE(triangles.ok()) << triangles.status();
  std::set<int> used;
  std::set<std::pair<int, int>> edges;
  for (const Triangle& t : *triangles) {
    const Vector3d& a = points[t[0]];
    const Vector3d n = (points[t[1]] - a).cross(points[t[2]] - a);
    ASSERT_GT(n.norm(), 0);
    for (const Vector3d& p : points) EXPECT_LE(n.normalized().dot(p - a), 1e-9 * 20);
    for (int k = 0; k < 3; ++k) {
      used.insert(t[k]);
      EXPECT_TRUE(edges.emplace(t[k], t[(k + 1) % 3]).second) << "edge used twice";
    }
  }
  for (const auto& [a, b] : edges) EXPECT_TRUE(edges.count({b, a})) << "edge without twin";
  EXPECT_EQ(used.size(), 1000u);
  EXPECT_EQ(*used.rbegin(), 999);  // no interior point, no later duplicate
  EXPECT_EQ(static_cast<long>(used.size()) - static_cast<long>(edges.size() / 2) +
                static_cast<long>(triangles->size()),
            2);
}

TEST(HullSurfaceTrianglesTest, OctahedronAndDegenerateInputs) {
  const std::vector<Vector3d> axes = {Vector3d(1, 0, 0),  Vector3d(-1, 0, 0), Vector3d(0, 1, 0),
                                      Vector3d(0, -1, 0), Vector3d(0, 0, 1),  Vector3d(0, 0, -1)};
  const auto octahedron = HullSurfaceTriangles(axes);
  ASSERT_TRUE(octahedron.ok()) << octahedron.status();
  EXPECT_EQ(octahedron->size(), 8u);

  std::vector<Vector3d> plane;
  for (int i = 0; i < 10; ++i) plane.emplace_back(i, (i * i) % 7, 5);
  EXPECT_EQ(HullSurfaceTriangles(plane).status().reason(), "zero_volume");
  const std::vector<Vector3d> three = {Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0, 1, 0)};
  EXPECT_EQ(HullSurfaceTriangles(three).status().reason(), "zero_volume");
  std::vector<Vector3d> bad = axes;
  bad[2].y() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(HullSurfaceTriangles(bad).status().reason(), "non_finite");
}

}  // namespace
}  // namespace posedb::geometry
