#include "geometry/mass_properties.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "tests/support/shapes.h"

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;
using testing::Box;

constexpr double kSteel = 7850.0;
constexpr double kSteelPerMm3 = kSteel * 1e-9;

TEST(MassPropertiesTest, BoxHasAnalyticVolumeCentreAndInertia) {
  const auto mass = SolidMassProperties(Box(30, 20, 10), kSteel);
  ASSERT_TRUE(mass.ok()) << mass.status();
  const double m = 6000 * kSteelPerMm3;
  EXPECT_NEAR(mass->volume_mm3, 6000, 1e-9);
  EXPECT_NEAR(mass->mass_kg, m, 1e-12);
  EXPECT_TRUE(mass->center_of_mass_mm.isApprox(Vector3d(15, 10, 5), 1e-12));
  EXPECT_NEAR(mass->inertia_kg_mm2(0, 0), m * (20 * 20 + 10 * 10) / 12, 1e-9);
  EXPECT_NEAR(mass->inertia_kg_mm2(1, 1), m * (30 * 30 + 10 * 10) / 12, 1e-9);
  EXPECT_NEAR(mass->inertia_kg_mm2(2, 2), m * (30 * 30 + 20 * 20) / 12, 1e-9);
  EXPECT_NEAR(mass->inertia_kg_mm2(0, 1), 0, 1e-9);
  EXPECT_NEAR(mass->inertia_kg_mm2(1, 2), 0, 1e-9);
  EXPECT_NEAR(mass->inertia_kg_mm2(0, 2), 0, 1e-9);
  EXPECT_EQ(mass->source, MassSource::kMesh);
}

TEST(MassPropertiesTest, FarFromTheOriginKeepsFullPrecision) {
  const Eigen::Isometry3d far(Eigen::Translation3d(1e6, -2e6, 3e6));
  const auto near_mass = SolidMassProperties(Box(30, 20, 10), kSteel);
  const auto far_mass = SolidMassProperties(testing::Transformed(Box(30, 20, 10), far), kSteel);
  ASSERT_TRUE(far_mass.ok());
  EXPECT_NEAR(far_mass->volume_mm3, 6000, 1e-6);
  EXPECT_TRUE(far_mass->center_of_mass_mm.isApprox(Vector3d(1e6 + 15, -2e6 + 10, 3e6 + 5), 1e-12));
  EXPECT_TRUE(far_mass->inertia_kg_mm2.isApprox(near_mass->inertia_kg_mm2, 1e-7));
}

TEST(MassPropertiesTest, RotatedBoxInertiaRotatesAsATensor) {
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  const auto mass = SolidMassProperties(Box(30, 20, 10), kSteel);
  const auto rotated = SolidMassProperties(testing::Transformed(Box(30, 20, 10), X), kSteel);
  ASSERT_TRUE(rotated.ok());
  EXPECT_TRUE(rotated->inertia_kg_mm2.isApprox(R * mass->inertia_kg_mm2 * R.transpose(), 1e-9));
  EXPECT_TRUE(rotated->center_of_mass_mm.isApprox(R * Vector3d(15, 10, 5), 1e-12));
}

TEST(MassPropertiesTest, PrismVolumesMatchTheirFormulas) {
  const int n = 64;
  const auto cylinder = SolidMassProperties(testing::Cylinder(10, 20, n), kSteel);
  ASSERT_TRUE(cylinder.ok());
  EXPECT_NEAR(cylinder->volume_mm3, n / 2.0 * 100 * std::sin(2 * std::numbers::pi / n) * 20, 1e-8);
  EXPECT_NEAR(cylinder->center_of_mass_mm.z(), 10, 1e-12);

  const auto tetra = SolidMassProperties(testing::RegularTetrahedron(20), kSteel);
  ASSERT_TRUE(tetra.ok());
  EXPECT_NEAR(tetra->volume_mm3, 8000 / (6 * std::sqrt(2.0)), 1e-9);
  EXPECT_NEAR(tetra->center_of_mass_mm.norm(), 0, 1e-12);
}

TEST(MassPropertiesTest, LBracketCentreIsTheSolidsNotTheHulls) {
  // Horizontal plate 40 x 5 plus vertical plate 5 x 35 above it, 30 long.
  const auto mass = SolidMassProperties(testing::LBracket(40, 40, 5, 30), kSteel);
  ASSERT_TRUE(mass.ok());
  const double a1 = 40 * 5, a2 = 5 * 35;
  EXPECT_NEAR(mass->volume_mm3, (a1 + a2) * 30, 1e-8);
  const double y = (a1 * 20 + a2 * 2.5) / (a1 + a2);
  const double z = (a1 * 2.5 + a2 * 22.5) / (a1 + a2);
  EXPECT_TRUE(mass->center_of_mass_mm.isApprox(Vector3d(15, y, z), 1e-12));
}

TEST(MassPropertiesTest, DensityScalesMassAndInertiaOnly) {
  const auto steel = SolidMassProperties(Box(30, 20, 10), kSteel);
  const auto aluminium = SolidMassProperties(Box(30, 20, 10), 2700);
  ASSERT_TRUE(aluminium.ok());
  EXPECT_NEAR(aluminium->mass_kg / steel->mass_kg, 2700 / kSteel, 1e-12);
  EXPECT_TRUE(aluminium->inertia_kg_mm2.isApprox(steel->inertia_kg_mm2 * 2700 / kSteel, 1e-12));
  EXPECT_TRUE(aluminium->center_of_mass_mm.isApprox(steel->center_of_mass_mm));
}

TEST(MassPropertiesTest, InsideOutMeshIsReportedSoItCanBeFlipped) {
  const auto mass = SolidMassProperties(testing::Inverted(Box(30, 20, 10)), kSteel);
  ASSERT_FALSE(mass.ok());
  EXPECT_EQ(mass.status().code(), core::StatusCode::kFailedPrecondition);
  EXPECT_EQ(mass.status().reason(), "inside_out");
}

TEST(MassPropertiesTest, VoidInsideABodySubtractsItsVolume) {
  const Eigen::Isometry3d inset(Eigen::Translation3d(5, 5, 2));
  const auto hollow = testing::Concatenated(
      Box(30, 20, 10), testing::Inverted(testing::Transformed(Box(10, 5, 4), inset)));
  const auto mass = SolidMassProperties(hollow, kSteel);
  ASSERT_TRUE(mass.ok());
  EXPECT_NEAR(mass->volume_mm3, 6000 - 200, 1e-9);
}

TEST(MassPropertiesTest, FlatOrEmptyMeshHasNoVolume) {
  TriangleMesh flat;
  flat.vertices = {Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0, 1, 0)};
  flat.triangles = {{0, 1, 2}, {0, 2, 1}};
  EXPECT_EQ(SolidMassProperties(flat, kSteel).status().reason(), "zero_volume");
  EXPECT_EQ(SolidMassProperties(TriangleMesh{}, kSteel).status().reason(), "zero_volume");
  EXPECT_EQ(SolidMassProperties(Box(1, 1, 1), -1).status().reason(), "density");
}

}  // namespace
}  // namespace posedb::geometry
