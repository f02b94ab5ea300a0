// Properties every pose of every part must have (docs/STYLE.md rule 21): over generated solids and
// over every loadable mesh of the shared test set.
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "geometry/convex_hull.h"
#include "geometry/mass_properties.h"
#include "geometry/mesh_io.h"
#include "geometry/part_analysis.h"
#include "tests/support/shapes.h"
#include "tests/support/test_paths.h"

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;

// Checks docs/DESIGN.md section 3's frame conventions and the probability sum for one analysis.
void ExpectPoseProperties(const ConvexHull& hull, const MassProperties& mass,
                          const PoseAnalysis& analysis, const std::string& name) {
  double size = 0;
  for (const Vector3d& p : hull.vertices)
    size = std::max(size, (p - mass.center_of_mass_mm).norm());
  const double tol = 1e-9 * size;
  double sum = 0;
  ASSERT_FALSE(analysis.poses.empty()) << name;
  for (const Pose& pose : analysis.poses) {
    SCOPED_TRACE(name + " pose " + std::to_string(pose.index));
    const Eigen::Matrix3d R = pose.X_RM.linear();
    EXPECT_TRUE((R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-12));
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    EXPECT_TRUE((R * pose.normal_M).isApprox(Vector3d(0, 0, -1), 1e-9));
    double lowest = 1e300;
    for (const Vector3d& p : hull.vertices) lowest = std::min(lowest, (pose.X_RM * p).z());
    EXPECT_NEAR(lowest, 0.0, tol);
    const Vector3d com_R = pose.X_RM * mass.center_of_mass_mm;
    EXPECT_NEAR(com_R.x(), 0.0, tol);
    EXPECT_NEAR(com_R.y(), 0.0, tol);
    EXPECT_NEAR(com_R.z(), pose.com_height_mm, 1e-6 * size);
    for (const Vector3d& corner : pose.support_polygon_M) {
      EXPECT_NEAR((pose.X_RM * corner).z(), 0.0, 1e-6 * size);
    }
    EXPECT_GT(pose.probability, 0.0);
    EXPECT_LE(pose.probability, 1.0);
    EXPECT_GT(pose.support_area_mm2, 0.0);
    EXPECT_GE(pose.family_normals_M.size(), 1u);
    sum += pose.probability;
  }
  EXPECT_NEAR(sum, 1.0, 1e-9) << name;
}

struct NamedShape {
  std::string name;
  TriangleMesh mesh;
};

std::vector<NamedShape> GeneratedShapes() {
  Eigen::Isometry3d tilted = Eigen::Isometry3d::Identity();
  tilted.linear() = Eigen::AngleAxisd(0.4, Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  tilted.translation() = Vector3d(-300, 12, 4000);
  return {
      {"cube", testing::Box(10, 10, 10)},
      {"box", testing::Box(30, 20, 10)},
      {"tetrahedron", testing::RegularTetrahedron(20)},
      {"l_bracket", testing::LBracket(40, 40, 5, 30)},
      {"l_bracket_asymmetric", testing::LBracket(50, 30, 5, 20)},
      {"hex_nut", testing::HexNut(13, 6.5, 8)},
      {"cylinder_64", testing::Cylinder(10, 20, 64)},
      {"cylinder_256", testing::Cylinder(10, 20, 256)},
      {"cylinder_12", testing::Cylinder(5, 40, 12)},
      {"scanned_box", testing::ScannedBox(30, 20, 10, 1.0, 0.02, 42)},
      {"sphere", testing::UvSphere(10, 16, 32)},
      {"tilted_far_box", testing::Transformed(testing::Box(30, 20, 10), tilted)},
  };
}

class GeneratedShapePropertiesTest : public ::testing::TestWithParam<NamedShape> {};

TEST_P(GeneratedShapePropertiesTest, PosesFollowTheFrameConventions) {
  const NamedShape& shape = GetParam();
  const auto hull = ConvexHullOf(shape.mesh.vertices);
  ASSERT_TRUE(hull.ok());
  const auto mass = SolidMassProperties(shape.mesh, kDefaultDensityKgPerM3);
  ASSERT_TRUE(mass.ok());
  const auto analysis = StablePoses(*hull, *mass, {});
  ASSERT_TRUE(analysis.ok()) << analysis.status();
  ExpectPoseProperties(*hull, *mass, *analysis, shape.name);
  EXPECT_TRUE(analysis->equilibria.PoincareHopfHolds())
      << shape.name << ": " << analysis->equilibria.stable << " - " << analysis->equilibria.saddle
      << " + " << analysis->equilibria.unstable;
}

INSTANTIATE_TEST_SUITE_P(Shapes, GeneratedShapePropertiesTest,
                         ::testing::ValuesIn(GeneratedShapes()),
                         [](const auto& info) { return info.param.name; });

// Every mesh of the corpus (tests/data/meshes) that loads must give poses with the same properties.
TEST(CorpusMeshPropertiesTest, EveryLoadableMeshGivesConsistentPoses) {
  int analysed = 0, poincare_ok = 0;
  for (const testing::ManifestRow& row : testing::ReadManifest()) {
    if (row.assimp != "ok" || row.status != "OK" || row.hull_vertices < 4) continue;
    const std::string path = testing::MeshCorpusDir() + "/" + row.path;
    LoadOptions options;
    const auto loaded = ReadMeshFile(path, options);
    if (!loaded.ok()) {
      // Flat or otherwise unusable files have their own tests in mesh_io_test.cc.
      EXPECT_EQ(loaded.status().code(), core::StatusCode::kInvalidContent) << row.path;
      continue;
    }
    const auto analysis = AnalyzePart(*loaded, PartOptions{});
    ASSERT_TRUE(analysis.ok()) << row.path << ": " << analysis.status();
    ExpectPoseProperties(analysis->hull, analysis->mass, analysis->poses, row.path);
    ++analysed;
    poincare_ok += analysis->poses.equilibria.PoincareHopfHolds() ? 1 : 0;
  }
  EXPECT_GE(analysed, 110);
  // Degenerate equilibria (a COM exactly above an edge) can break the count on real parts;
  // they must stay rare.
  EXPECT_GE(poincare_ok, analysed * 9 / 10);
  std::printf("analysed %d meshes, Poincare-Hopf held for %d\n", analysed, poincare_ok);
}

// A stop request is heard between the steps; the count shows it was polled, not ignored.
TEST(PartAnalysisTest, StopsAtTheFirstPollThatSaysCancelled) {
  for (int stop_at : {1, 2, 3}) {
    SCOPED_TRACE(stop_at);
    LoadedMesh loaded;
    loaded.mesh = testing::Box(30, 20, 10);
    PartOptions options;
    int polls = 0;
    options.cancelled = [&] { return ++polls >= stop_at; };
    const auto analysis = AnalyzePart(std::move(loaded), options);
    ASSERT_FALSE(analysis.ok());
    EXPECT_EQ(analysis.status().code(), core::StatusCode::kCancelled);
    EXPECT_EQ(analysis.status().reason(), "cancelled");
    EXPECT_EQ(polls, stop_at);
  }
  LoadedMesh loaded;
  loaded.mesh = testing::Box(30, 20, 10);
  PartOptions options;
  int polls = 0;
  options.cancelled = [&] { return ++polls < 0; };
  const auto analysis = AnalyzePart(std::move(loaded), options);
  ASSERT_TRUE(analysis.ok()) << analysis.status();
  EXPECT_EQ(analysis->poses.poses.size(), 6u);  // one per face
  EXPECT_EQ(polls, 3);
}

}  // namespace
}  // namespace posedb::geometry
