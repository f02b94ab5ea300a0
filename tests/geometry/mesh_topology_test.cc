#include "geometry/mesh_topology.h"

#include <cmath>
#include <utility>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "tests/support/shapes.h"

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;
using testing::Box;
using testing::Concatenated;
using testing::Inverted;
using testing::Transformed;

// Every triangle with its own three vertices, as an STL file stores them.
TriangleMesh Soup(const TriangleMesh& mesh) {
  TriangleMesh soup;
  for (const Triangle& t : mesh.triangles) {
    const int base = static_cast<int>(soup.vertices.size());
    for (int v : t) soup.vertices.push_back(mesh.vertices[v]);
    soup.triangles.push_back({base, base + 1, base + 2});
  }
  return soup;
}

TriangleMesh Moved(const TriangleMesh& mesh, const Vector3d& offset) {
  return Transformed(mesh, Eigen::Isometry3d(Eigen::Translation3d(offset)));
}

Triangle Flipped(const Triangle& t) { return {t[0], t[2], t[1]}; }

// ---------------------------------------------------------------------------------------------
// WeldVertices

TEST(MeshTopologyTest, WeldsABoxSoupToEightVertices) {
  const TriangleMesh soup = Soup(Box(10, 20, 30));
  ASSERT_EQ(soup.vertices.size(), 36u);
  int dropped = -1;
  const TriangleMesh welded = WeldVertices(soup, &dropped);
  EXPECT_EQ(welded.vertices.size(), 8u);
  EXPECT_EQ(welded.triangles.size(), 12u);
  EXPECT_EQ(dropped, 0);
  EXPECT_TRUE(AnalyzeTopology(welded).watertight);
}

TEST(MeshTopologyTest, WeldTreatsNegativeZeroAsZero) {
  TriangleMesh mesh;
  mesh.vertices = {{0.0, 0.0, 0.0}, {1, 0, 0}, {0, 1, 0}, {-0.0, 0.0, -0.0}, {0, 0, 1}};
  mesh.triangles = {{0, 1, 2}, {3, 2, 4}};
  const TriangleMesh welded = WeldVertices(mesh);
  ASSERT_EQ(welded.vertices.size(), 4u);
  EXPECT_EQ(welded.triangles[1][0], 0);
  // The kept coordinate is +0, whichever zero came first.
  EXPECT_FALSE(std::signbit(welded.vertices[0].x()));
}

TEST(MeshTopologyTest, WeldKeepsFirstSeenOrderAndDropsUnusedVertices) {
  TriangleMesh mesh;
  mesh.vertices = {{5, 5, 5}, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {9, 9, 9}};
  mesh.triangles = {{1, 4, 3}, {2, 1, 5}, {5, 5, 0}};
  int dropped = -1;
  const TriangleMesh welded = WeldVertices(mesh, &dropped);
  // (5,5,5) is used only by the dropped triangle: it would otherwise widen the hull.
  EXPECT_EQ(dropped, 1);
  ASSERT_EQ(welded.vertices.size(), 4u);
  EXPECT_EQ(welded.vertices[0], Vector3d(0, 0, 0));
  EXPECT_EQ(welded.vertices[1], Vector3d(1, 0, 0));
  EXPECT_EQ(welded.vertices[2], Vector3d(0, 1, 0));
  EXPECT_EQ(welded.vertices[3], Vector3d(9, 9, 9));
  ASSERT_EQ(welded.triangles.size(), 2u);
  EXPECT_EQ(welded.triangles[0], (Triangle{0, 1, 2}));
  EXPECT_EQ(welded.triangles[1], (Triangle{1, 0, 3}));
}

TEST(MeshTopologyTest, WeldDropsTrianglesThatCollapseAndOutOfRangeIndices) {
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}};
  mesh.triangles = {{0, 1, 2}, {0, 1, 3}, {0, 1, 7}, {0, -1, 2}};
  int dropped = -1;
  const TriangleMesh welded = WeldVertices(mesh, &dropped);
  EXPECT_EQ(dropped, 3);
  EXPECT_EQ(welded.triangles.size(), 1u);
  EXPECT_EQ(welded.vertices.size(), 3u);
}

TEST(MeshTopologyTest, WeldHandlesManyDistinctPositions) {
  // A large soup of distinct points exercises the table's growth.
  TriangleMesh mesh;
  for (int i = 0; i < 30000; ++i) {
    const double x = i;
    mesh.vertices.push_back({x, 0, 0});
    mesh.vertices.push_back({x, 1, 0});
    mesh.vertices.push_back({x, 0, 1});
    mesh.triangles.push_back({3 * i, 3 * i + 1, 3 * i + 2});
  }
  const TriangleMesh welded = WeldVertices(Concatenated(mesh, mesh));
  EXPECT_EQ(welded.vertices.size(), 90000u);
  EXPECT_EQ(welded.triangles.size(), 60000u);
}

TEST(MeshTopologyTest, PositionWelderNumbersPositionsAsTheyCome) {
  PositionWelder welder;
  EXPECT_EQ(welder.Add({1, 2, 3}), 0);
  EXPECT_EQ(welder.Add({0, -0.0, 0}), 1);
  EXPECT_EQ(welder.Add({1, 2, 3}), 0);
  EXPECT_EQ(welder.Add({0, 0, 0}), 1);
  EXPECT_EQ(welder.Add({1, 2, 3.0000000000000004}), 2);
  // Grows past its first table without losing anything.
  for (int i = 0; i < 1000; ++i) EXPECT_EQ(welder.Add({i + 0.5, 0, 0}), 3 + i);
  EXPECT_EQ(welder.Add({10.5, 0, 0}), 13);
  EXPECT_EQ(welder.size(), 1003);
  const std::vector<Vector3d> positions = welder.TakePositions();
  ASSERT_EQ(positions.size(), 1003u);
  EXPECT_EQ(positions[2], Vector3d(1, 2, 3.0000000000000004));
  EXPECT_EQ(welder.size(), 0);
  EXPECT_EQ(welder.Add({1, 2, 3}), 0);
}

TEST(MeshTopologyTest, WithoutUnusedVerticesKeepsTheOrder) {
  TriangleMesh mesh;
  mesh.vertices = {{9, 9, 9}, {0, 0, 0}, {8, 8, 8}, {1, 0, 0}, {0, 1, 0}};
  mesh.triangles = {{4, 1, 3}};
  const TriangleMesh compact = WithoutUnusedVertices(mesh);
  ASSERT_EQ(compact.vertices.size(), 3u);
  EXPECT_EQ(compact.vertices[0], Vector3d(0, 0, 0));
  EXPECT_EQ(compact.vertices[2], Vector3d(0, 1, 0));
  EXPECT_EQ(compact.triangles[0], (Triangle{2, 0, 1}));
}

// ---------------------------------------------------------------------------------------------
// AnalyzeTopology

TEST(MeshTopologyTest, ClosedBoxIsWatertight) {
  const MeshReport report = AnalyzeTopology(Box(10, 20, 30));
  EXPECT_EQ(report.vertices, 8);
  EXPECT_EQ(report.triangles, 12);
  EXPECT_EQ(report.boundary_edges, 0);
  EXPECT_EQ(report.nonmanifold_edges, 0);
  EXPECT_EQ(report.misoriented_edges, 0);
  EXPECT_EQ(report.degenerate_triangles, 0);
  EXPECT_EQ(report.bodies, 1);
  EXPECT_TRUE(report.closed);
  EXPECT_TRUE(report.oriented);
  EXPECT_TRUE(report.watertight);
  EXPECT_DOUBLE_EQ(SignedVolume(Box(10, 20, 30)), 6000.0);
}

TEST(MeshTopologyTest, OpenBoxHasFourBoundaryEdges) {
  TriangleMesh box = Box(1, 1, 1);
  box.triangles.resize(10);  // the last face's two triangles removed
  const MeshReport report = AnalyzeTopology(box);
  EXPECT_EQ(report.boundary_edges, 4);
  EXPECT_EQ(report.nonmanifold_edges, 0);
  EXPECT_FALSE(report.closed);
  EXPECT_FALSE(report.watertight);
}

TEST(MeshTopologyTest, TwoBoxesSharingAnEdgeHaveOneNonManifoldEdge) {
  // The second box's edge x = y = 1 coincides with the first one's.
  const TriangleMesh mesh =
      WeldVertices(Concatenated(Box(1, 1, 1), Moved(Box(1, 1, 1), Vector3d(1, 1, 0))));
  const MeshReport report = AnalyzeTopology(mesh);
  EXPECT_EQ(report.vertices, 14);
  EXPECT_EQ(report.nonmanifold_edges, 1);
  EXPECT_EQ(report.boundary_edges, 0);
  EXPECT_EQ(report.bodies, 1);
  EXPECT_FALSE(report.closed);
}

TEST(MeshTopologyTest, OneFlippedTriangleGivesThreeMisorientedEdges) {
  TriangleMesh box = Box(1, 1, 1);
  box.triangles[4] = Flipped(box.triangles[4]);
  const MeshReport report = AnalyzeTopology(box);
  EXPECT_EQ(report.misoriented_edges, 3);
  EXPECT_TRUE(report.closed);
  EXPECT_FALSE(report.oriented);
}

TEST(MeshTopologyTest, InvertedBoxIsClosedButNotOriented) {
  const MeshReport report = AnalyzeTopology(Inverted(Box(1, 2, 3)));
  EXPECT_TRUE(report.closed);
  EXPECT_EQ(report.misoriented_edges, 0);
  EXPECT_FALSE(report.oriented);
  EXPECT_DOUBLE_EQ(SignedVolume(Inverted(Box(1, 2, 3))), -6.0);
}

TEST(MeshTopologyTest, CountsBodiesAndZeroAreaTriangles) {
  TriangleMesh mesh = Concatenated(Box(1, 1, 1), Moved(Box(1, 1, 1), Vector3d(5, 0, 0)));
  // A sliver whose corners are distinct but collinear.
  const int base = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back({20, 0, 0});
  mesh.vertices.push_back({21, 0, 0});
  mesh.vertices.push_back({22, 0, 0});
  mesh.triangles.push_back({base, base + 1, base + 2});
  const MeshReport report = AnalyzeTopology(mesh);
  EXPECT_EQ(report.bodies, 3);
  EXPECT_EQ(report.degenerate_triangles, 1);
  EXPECT_EQ(report.boundary_edges, 3);
}

// ---------------------------------------------------------------------------------------------
// OrientOutward

TEST(MeshTopologyTest, OrientOutwardFlipsAllTwelveTrianglesOfAnInvertedBox) {
  TriangleMesh box = Inverted(Box(2, 3, 4));
  EXPECT_LT(SignedVolume(box), 0);
  EXPECT_EQ(OrientOutward(box), 12);
  EXPECT_DOUBLE_EQ(SignedVolume(box), 24.0);
  EXPECT_TRUE(AnalyzeTopology(box).watertight);
}

TEST(MeshTopologyTest, OrientOutwardRepairsOneFlippedTriangle) {
  for (int flipped : {0, 4, 11}) {
    TriangleMesh box = Box(1, 1, 1);
    box.triangles[flipped] = Flipped(box.triangles[flipped]);
    EXPECT_EQ(OrientOutward(box), 1) << "triangle " << flipped;
    const MeshReport report = AnalyzeTopology(box);
    EXPECT_EQ(report.misoriented_edges, 0);
    EXPECT_TRUE(report.watertight);
    EXPECT_EQ(box.triangles, Box(1, 1, 1).triangles);
  }
}

TEST(MeshTopologyTest, OrientOutwardLeavesAnOutwardMeshAlone) {
  TriangleMesh box = Box(1, 2, 3);
  EXPECT_EQ(OrientOutward(box), 0);
  EXPECT_EQ(box.triangles, Box(1, 2, 3).triangles);
}

TEST(MeshTopologyTest, VoidInsideABoxStaysInward) {
  const TriangleMesh inner = Moved(Box(2, 2, 2), Vector3d(4, 4, 4));
  TriangleMesh with_void = Concatenated(Box(10, 10, 10), Inverted(inner));
  EXPECT_EQ(OrientOutward(with_void), 0);
  EXPECT_DOUBLE_EQ(SignedVolume(with_void), 1000.0 - 8.0);
  EXPECT_TRUE(AnalyzeTopology(with_void).watertight);

  // A void written outward is turned inward.
  TriangleMesh wrong_void = Concatenated(Box(10, 10, 10), inner);
  EXPECT_EQ(OrientOutward(wrong_void), 12);
  EXPECT_DOUBLE_EQ(SignedVolume(wrong_void), 1000.0 - 8.0);
}

TEST(MeshTopologyTest, IslandInsideAVoidIsASolidAgain) {
  // Box, void, and a small solid inside the void: +1000 - 216 + 8.
  TriangleMesh nested =
      Concatenated(Concatenated(Inverted(Box(10, 10, 10)), Moved(Box(6, 6, 6), Vector3d(2, 2, 2))),
                   Inverted(Moved(Box(2, 2, 2), Vector3d(4, 4, 4))));
  EXPECT_EQ(OrientOutward(nested), 12 + 12 + 12);
  EXPECT_DOUBLE_EQ(SignedVolume(nested), 1000.0 - 216.0 + 8.0);
}

TEST(MeshTopologyTest, SeparateInvertedBodyIsTurnedOutward) {
  TriangleMesh two = Concatenated(Box(1, 1, 1), Inverted(Moved(Box(1, 1, 1), Vector3d(3, 0, 0))));
  EXPECT_EQ(OrientOutward(two), 12);
  EXPECT_DOUBLE_EQ(SignedVolume(two), 2.0);
}

TEST(MeshTopologyTest, OrientOutwardLeavesOpenShellsAsTheyAre) {
  TriangleMesh open = Inverted(Box(1, 1, 1));
  open.triangles.resize(10);
  const TriangleMesh before = open;
  EXPECT_EQ(OrientOutward(open), 0);
  EXPECT_EQ(open.triangles, before.triangles);
}

TEST(MeshTopologyTest, OrientOutwardAndAnalyzeMatchesTheTwoCalls) {
  TriangleMesh mesh = Concatenated(Inverted(Box(1, 1, 1)), Moved(Box(1, 1, 1), Vector3d(3, 0, 0)));
  mesh.triangles[20] = Flipped(mesh.triangles[20]);
  TriangleMesh copy = mesh;
  const MeshReport combined = OrientOutwardAndAnalyze(mesh);
  const int flips = OrientOutward(copy);
  const MeshReport separate = AnalyzeTopology(copy);
  EXPECT_EQ(mesh.triangles, copy.triangles);
  EXPECT_EQ(combined.flipped_triangles, flips);
  EXPECT_EQ(flips, 13);
  EXPECT_EQ(combined.misoriented_edges, separate.misoriented_edges);
  EXPECT_EQ(combined.misoriented_edges, 0);
  EXPECT_EQ(combined.bodies, 2);
  EXPECT_TRUE(combined.watertight);
}

// The combined call counts bodies through its shells and skips the misoriented recount where
// every shell was oriented: both must agree with AnalyzeTopology of the oriented mesh.
TEST(MeshTopologyTest, OrientOutwardAndAnalyzeCountsLikeAnalyzeTopology) {
  // Two closed boxes meeting at one corner: two shells (no shared edge), one body.
  const TriangleMesh corner =
      WeldVertices(Concatenated(Inverted(Box(1, 1, 1)), Moved(Box(1, 1, 1), Vector3d(1, 1, 1))));
  // An open box (its face x = 1 removed) with one triangle of the face y = 1 flipped, beside a
  // closed inverted box: the open shell keeps the file's winding, so the flipped triangle's two
  // edges shared with kept triangles stay misoriented (its third, on the removed face, is a
  // boundary edge now).
  TriangleMesh open = Box(1, 1, 1);
  open.triangles.resize(10);
  open.triangles[4] = Flipped(open.triangles[4]);
  const TriangleMesh mixed = Concatenated(open, Inverted(Moved(Box(1, 1, 1), Vector3d(3, 0, 0))));
  // Two boxes sharing an edge (non-manifold), and three separate bodies with a sliver.
  const TriangleMesh edge =
      WeldVertices(Concatenated(Box(1, 1, 1), Moved(Box(1, 1, 1), Vector3d(1, 1, 0))));
  TriangleMesh sliver = Concatenated(Box(1, 1, 1), Moved(Box(1, 1, 1), Vector3d(5, 0, 0)));
  const int base = static_cast<int>(sliver.vertices.size());
  for (double x : {20.0, 21.0, 22.0}) sliver.vertices.push_back({x, 0, 0});
  sliver.triangles.push_back({base, base + 1, base + 2});

  struct Case {
    const char* name;
    TriangleMesh mesh;
    int bodies;
    int misoriented;
  };
  for (Case c : {Case{"corner", corner, 1, 0}, Case{"mixed", mixed, 2, 2}, Case{"edge", edge, 1, 0},
                 Case{"sliver", sliver, 3, 0}}) {
    TriangleMesh oriented = c.mesh;
    const MeshReport combined = OrientOutwardAndAnalyze(oriented);
    const MeshReport separate = AnalyzeTopology(oriented);
    EXPECT_EQ(combined.bodies, c.bodies) << c.name;
    EXPECT_EQ(separate.bodies, c.bodies) << c.name;
    EXPECT_EQ(combined.misoriented_edges, c.misoriented) << c.name;
    EXPECT_EQ(separate.misoriented_edges, c.misoriented) << c.name;
    EXPECT_EQ(combined.boundary_edges, separate.boundary_edges) << c.name;
    EXPECT_EQ(combined.nonmanifold_edges, separate.nonmanifold_edges) << c.name;
    EXPECT_EQ(combined.degenerate_triangles, separate.degenerate_triangles) << c.name;
    EXPECT_EQ(combined.watertight, separate.watertight) << c.name;
  }
}

}  // namespace
}  // namespace posedb::geometry
