#include "geometry/stable_poses.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "geometry/convex_hull.h"
#include "geometry/mass_properties.h"
#include "tests/support/shapes.h"

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;

PoseAnalysis Analyze(const TriangleMesh& mesh, const PoseOptions& options = {}) {
  const auto hull = ConvexHullOf(mesh.vertices);
  EXPECT_TRUE(hull.ok()) << hull.status();
  const auto mass = SolidMassProperties(mesh, kDefaultDensityKgPerM3);
  EXPECT_TRUE(mass.ok()) << mass.status();
  const auto poses = StablePoses(*hull, *mass, options);
  EXPECT_TRUE(poses.ok()) << poses.status();
  return poses.ok() ? *poses : PoseAnalysis{};
}

double SumOfProbabilities(const PoseAnalysis& analysis) {
  double sum = 0;
  for (const Pose& pose : analysis.poses) sum += pose.probability;
  return sum;
}

const Pose* PoseWithNormal(const PoseAnalysis& analysis, const Vector3d& normal) {
  for (const Pose& pose : analysis.poses) {
    for (const Vector3d& member : pose.family_normals_M) {
      if (member.dot(normal.normalized()) > std::cos(0.1 * std::numbers::pi / 180)) return &pose;
    }
  }
  return nullptr;
}

TEST(StablePosesTest, CubeHasSixEquallyLikelyPosesInOneSymmetryClass) {
  const PoseAnalysis cube = Analyze(testing::Box(10, 10, 10));
  ASSERT_EQ(cube.poses.size(), 6u);
  for (const Pose& pose : cube.poses) {
    EXPECT_NEAR(pose.probability, 1.0 / 6, 1e-9);
    EXPECT_EQ(pose.symmetry_class, 0);
    EXPECT_NEAR(pose.com_height_mm, 5, 1e-9);
    EXPECT_NEAR(pose.tilt_deg, 45, 1e-9);
    EXPECT_NEAR(pose.support_area_mm2, 100, 1e-9);
  }
  EXPECT_TRUE(cube.equilibria.PoincareHopfHolds());
  EXPECT_EQ(cube.equilibria.saddle, 12);
  EXPECT_EQ(cube.equilibria.unstable, 8);
}

TEST(StablePosesTest, BoxProbabilitiesAreOrderedByFaceArea) {
  const PoseAnalysis box = Analyze(testing::Box(30, 20, 10));
  ASSERT_EQ(box.poses.size(), 6u);
  // Sorted by probability: the two 30x20 faces, then 30x10, then 20x10.
  const double areas[6] = {600, 600, 300, 300, 200, 200};
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(box.poses[i].support_area_mm2, areas[i], 1e-9) << "pose " << i;
    EXPECT_EQ(box.poses[i].index, i);
  }
  EXPECT_GT(box.poses[1].probability, box.poses[2].probability + 0.1);
  EXPECT_GT(box.poses[3].probability, box.poses[4].probability + 0.03);
  EXPECT_DOUBLE_EQ(box.poses[0].probability, box.poses[1].probability);
  EXPECT_NEAR(SumOfProbabilities(box), 1.0, 1e-12);
  EXPECT_EQ(box.poses[0].symmetry_class, box.poses[1].symmetry_class);
  EXPECT_NE(box.poses[1].symmetry_class, box.poses[2].symmetry_class);
}

TEST(StablePosesTest, RegularTetrahedronLandsOnEachFaceAQuarterOfTheTime) {
  const PoseAnalysis tetra = Analyze(testing::RegularTetrahedron(20));
  ASSERT_EQ(tetra.poses.size(), 4u);
  for (const Pose& pose : tetra.poses) EXPECT_NEAR(pose.probability, 0.25, 1e-9);
  EXPECT_EQ(tetra.equilibria.saddle, 6);
  EXPECT_EQ(tetra.equilibria.unstable, 4);
}

TEST(StablePosesTest, LBracketRestsOnItsSlantedHullFace) {
  const TriangleMesh bracket = testing::LBracket(40, 40, 5, 30);
  const PoseAnalysis analysis = Analyze(bracket);
  ASSERT_EQ(analysis.poses.size(), 5u);
  const Pose* slanted = PoseWithNormal(analysis, Vector3d(0, 1, 1));
  ASSERT_NE(slanted, nullptr);
  // The slanted hull face runs from (y, z) = (40, 5) to (5, 40): the line y + z = 45.
  const auto mass = SolidMassProperties(bracket, kDefaultDensityKgPerM3);
  const Vector3d& c = mass->center_of_mass_mm;
  EXPECT_NEAR(slanted->com_height_mm, (45 - c.y() - c.z()) / std::sqrt(2.0), 1e-9);
  EXPECT_NE(PoseWithNormal(analysis, Vector3d(0, 0, -1)), nullptr);
  EXPECT_NE(PoseWithNormal(analysis, Vector3d(0, -1, 0)), nullptr);
  EXPECT_NE(PoseWithNormal(analysis, Vector3d(1, 0, 0)), nullptr);
  EXPECT_NE(PoseWithNormal(analysis, Vector3d(-1, 0, 0)), nullptr);
  // The 5 mm end faces topple: the COM projects beyond them.
  EXPECT_EQ(PoseWithNormal(analysis, Vector3d(0, 1, 0)), nullptr);
  EXPECT_EQ(PoseWithNormal(analysis, Vector3d(0, 0, 1)), nullptr);
  // Equal legs: a half turn maps the two plates' poses and the two ends onto each other.
  EXPECT_EQ(PoseWithNormal(analysis, Vector3d(0, 0, -1))->symmetry_class,
            PoseWithNormal(analysis, Vector3d(0, -1, 0))->symmetry_class);
  EXPECT_NEAR(SumOfProbabilities(analysis), 1.0, 1e-12);
}

TEST(StablePosesTest, HexNutHasSixSidesAndTwoFaces) {
  const PoseAnalysis nut = Analyze(testing::HexNut(13, 6.5, 8));
  ASSERT_EQ(nut.poses.size(), 8u);
  EXPECT_NEAR(nut.poses[0].probability, nut.poses[1].probability, 1e-12);
  for (int i = 2; i < 8; ++i) {
    EXPECT_NEAR(nut.poses[i].probability, nut.poses[2].probability, 1e-12);
    EXPECT_EQ(nut.poses[i].symmetry_class, nut.poses[2].symmetry_class);
    EXPECT_NEAR(nut.poses[i].com_height_mm, 6.5, 1e-9);
    EXPECT_NEAR(nut.poses[i].tilt_deg, 30, 5);  // sides 60 degrees apart, less the height
  }
  EXPECT_EQ(nut.poses[0].symmetry_class, nut.poses[1].symmetry_class);
  EXPECT_NE(nut.poses[0].symmetry_class, nut.poses[2].symmetry_class);
  EXPECT_TRUE(nut.equilibria.PoincareHopfHolds());
}

TEST(StablePosesTest, CylinderSideIsOneFamilyWhateverTheTessellation) {
  const PoseAnalysis coarse = Analyze(testing::Cylinder(10, 20, 64));
  const PoseAnalysis fine = Analyze(testing::Cylinder(10, 20, 256));
  for (const PoseAnalysis* cylinder : {&coarse, &fine}) {
    ASSERT_EQ(cylinder->poses.size(), 3u);
    const Pose& side = cylinder->poses[0];
    EXPECT_GT(side.family_normals_M.size(), 50u);
    for (const Vector3d& n : side.family_normals_M) EXPECT_NEAR(n.z(), 0, 1e-9);
    EXPECT_NEAR(std::abs(cylinder->poses[1].normal_M.z()), 1, 1e-12);
    EXPECT_NEAR(cylinder->poses[1].probability, cylinder->poses[2].probability, 1e-12);
    EXPECT_EQ(cylinder->poses[1].symmetry_class, cylinder->poses[2].symmetry_class);
  }
  EXPECT_EQ(coarse.poses[0].family_normals_M.size(), 64u);
  EXPECT_NEAR(coarse.poses[1].probability, fine.poses[1].probability, 0.005);
  EXPECT_NEAR(coarse.poses[0].probability, fine.poses[0].probability, 0.005);
}

// A cone's mantle rolls about the cone's axis at a level COM height: its 128 facets are one
// family, every normal at the half angle from the plane normal to the axis.
TEST(StablePosesTest, ConeMantleIsOneFamily) {
  // A cone of radius 12 and height 40 (a 1 mm bore along its axis, which the hull ignores).
  const PoseAnalysis cone = Analyze(testing::RevolvedProfile({{1, 0}, {12, 0}, {1, 40}}, 128));
  // The mantle's outward normals: a facet's mid-line runs at the apothem, cos(pi / 128) r.
  const double elevation = std::atan2(11.0 * std::cos(std::numbers::pi / 128), 40.0);
  int mantles = 0;
  for (const Pose& pose : cone.poses) {
    if (pose.family_normals_M.size() == 1) continue;
    ++mantles;
    EXPECT_EQ(pose.family_normals_M.size(), 128u);
    for (const Vector3d& n : pose.family_normals_M) EXPECT_NEAR(n.z(), std::sin(elevation), 1e-9);
  }
  EXPECT_EQ(mantles, 1);
  EXPECT_NEAR(SumOfProbabilities(cone), 1.0, 1e-12);
}

// Two faces meeting at a shallow ridge under a symmetric prism, `apart_deg` apart: both are
// stable, with equal COM heights, and the tilt from one to the other (half the angle) is below
// family_tilt_deg. Two faces are no rolling surface: they are two poses, each with its own top
// view, mirror images with one probability.
TEST(StablePosesTest, TwoLevelFacesAFewDegreesApartAreTwoPoses) {
  for (const double apart_deg : {10.0, 15.0}) {
    SCOPED_TRACE(apart_deg);
    const double half = apart_deg / 2 * std::numbers::pi / 180, w = 20, h = 40;
    const PoseAnalysis ridge = Analyze(testing::ExtrudedProfile(
        {{0, 0}, {w, w * std::tan(half)}, {w, h}, {-w, h}, {-w, w * std::tan(half)}}, 30));
    const Pose* right = PoseWithNormal(ridge, Vector3d(0, std::sin(half), -std::cos(half)));
    const Pose* left = PoseWithNormal(ridge, Vector3d(0, -std::sin(half), -std::cos(half)));
    ASSERT_NE(right, nullptr);
    ASSERT_NE(left, nullptr);
    EXPECT_NE(right, left);
    EXPECT_EQ(right->family_normals_M.size(), 1u);
    EXPECT_EQ(left->family_normals_M.size(), 1u);
    EXPECT_NEAR(right->com_height_mm, left->com_height_mm, 1e-9);
    EXPECT_NEAR(right->tilt_deg, apart_deg / 2, 0.01);
    EXPECT_NEAR(right->probability, left->probability, 1e-12);
    EXPECT_NEAR(SumOfProbabilities(ridge), 1.0, 1e-12);
  }
}

TEST(StablePosesTest, ScannedBoxStillHasSixPosesWithTheBoxProbabilities) {
  const PoseAnalysis clean = Analyze(testing::Box(30, 20, 10));
  const PoseAnalysis scan = Analyze(testing::ScannedBox(30, 20, 10, 1.0, 0.02, 42));
  ASSERT_EQ(scan.poses.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(scan.poses[i].probability, clean.poses[i].probability, 0.005) << i;
    EXPECT_NEAR(scan.poses[i].support_area_mm2, clean.poses[i].support_area_mm2,
                0.03 * clean.poses[i].support_area_mm2);
  }
}

TEST(StablePosesTest, RigidMotionOfThePartMovesEveryPoseWithIt) {
  const TriangleMesh part = testing::LBracket(50, 30, 5, 20);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(1.1, Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  X.translation() = Vector3d(120, -45, 7.5);
  const PoseAnalysis original = Analyze(part);
  const PoseAnalysis moved = Analyze(testing::Transformed(part, X));
  ASSERT_EQ(original.poses.size(), moved.poses.size());
  for (size_t i = 0; i < original.poses.size(); ++i) {
    const Pose& a = original.poses[i];
    const Pose& b = moved.poses[i];
    EXPECT_NEAR(a.probability, b.probability, 1e-9);
    EXPECT_TRUE((X.linear() * a.normal_M).isApprox(b.normal_M, 1e-9));
    // The same rest configuration: X'_RM * X == X_RM.
    EXPECT_TRUE((b.X_RM * X).matrix().isApprox(a.X_RM.matrix(), 1e-9)) << "pose " << i;
  }
}

TEST(StablePosesTest, MaxPosesKeepsTheMostProbableAndHandsOnTheRest) {
  PoseOptions options;
  options.max_poses = 2;
  const PoseAnalysis box = Analyze(testing::Box(30, 20, 10), options);
  ASSERT_EQ(box.poses.size(), 2u);
  EXPECT_NEAR(box.poses[0].support_area_mm2, 600, 1e-9);
  EXPECT_NEAR(box.poses[0].probability, 0.5, 1e-9);
  EXPECT_EQ(box.removed_poses, 4);
}

TEST(StablePosesTest, MinTiltRemovesPosesThatToppleEasily) {
  PoseOptions options;
  options.min_tilt_deg = 20;  // the 20 x 10 ends topple at 18.4 degrees
  const PoseAnalysis box = Analyze(testing::Box(30, 20, 10), options);
  ASSERT_EQ(box.poses.size(), 4u);
  for (const Pose& pose : box.poses) EXPECT_GT(pose.tilt_deg, 20);
  EXPECT_NEAR(SumOfProbabilities(box), 1.0, 1e-12);
}

TEST(StablePosesTest, MinProbabilityRemovesRarePoses) {
  PoseOptions options;
  options.min_probability = 0.1;
  const PoseAnalysis box = Analyze(testing::Box(30, 20, 10), options);
  EXPECT_EQ(box.poses.size(), 4u);
  EXPECT_NEAR(SumOfProbabilities(box), 1.0, 1e-12);
}

TEST(StablePosesTest, CentreOfMassOutsideTheHullIsAnError) {
  const TriangleMesh box = testing::Box(10, 10, 10);
  const auto hull = ConvexHullOf(box.vertices);
  MassProperties mass = *SolidMassProperties(box, kDefaultDensityKgPerM3);
  mass.center_of_mass_mm = Vector3d(5, 5, 25);
  const auto outside = StablePoses(*hull, mass, {});
  EXPECT_EQ(outside.status().code(), core::StatusCode::kInvalidContent);
  EXPECT_EQ(outside.status().reason(), "com_outside_hull");
  mass.center_of_mass_mm = Vector3d(5, 5, 10);  // on the top face
  EXPECT_EQ(StablePoses(*hull, mass, {}).status().reason(), "com_outside_hull");
}

TEST(StablePosesTest, InvalidOptionsNameTheOption) {
  PoseOptions options;
  options.normal_tol_deg = -1;
  EXPECT_EQ(ValidatePoseOptions(options).reason(), "normal_tol_deg");
  options = {};
  options.min_probability = 1.5;
  EXPECT_EQ(ValidatePoseOptions(options).reason(), "min_probability");
  options = {};
  options.max_poses = -3;
  EXPECT_EQ(ValidatePoseOptions(options).reason(), "max_poses");
  EXPECT_TRUE(ValidatePoseOptions(PoseOptions{}).ok());
}

TEST(StablePosesTest, SameInputGivesIdenticalOutput) {
  const TriangleMesh part = testing::ScannedBox(30, 20, 10, 2.0, 0.05, 3);
  const PoseAnalysis a = Analyze(part), b = Analyze(part);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  for (size_t i = 0; i < a.poses.size(); ++i) {
    EXPECT_EQ(a.poses[i].probability, b.poses[i].probability);
    EXPECT_EQ(a.poses[i].X_RM.matrix(), b.poses[i].X_RM.matrix());
  }
}

}  // namespace
}  // namespace posedb::geometry
