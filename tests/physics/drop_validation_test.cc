// The drop test as a validation of the geometry core (issue 5, "What it must show"): real
// simulations of analytic parts, a few thousand drops each.
#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "geometry/mesh_io.h"
#include "physics/drop_statistics.h"
#include "tests/physics/drop_fixtures.h"
#include "tests/support/shapes.h"
#include "tests/support/test_paths.h"

namespace posedb::physics {
namespace {

using Eigen::Vector3d;
using testing::Analyzed;
using testing::Dropped;
using testing::Params;
using testing::TotalCount;

double AngleDeg(const Vector3d& a, const Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / std::numbers::pi;
}

TEST(DropValidationTest, BoxLandsOnlyInItsSixPosesTheLargestFaceMostOften) {
  const geometry::PartAnalysis box = Analyzed(posedb::testing::Box(30, 20, 10));
  ASSERT_EQ(box.poses.poses.size(), 6u);
  const DropResult r = Dropped(box, Params(2000));
  EXPECT_EQ(r.not_at_rest, 0);
  EXPECT_EQ(r.type_ii, 0);
  EXPECT_TRUE(r.unmatched.empty());
  EXPECT_EQ(r.type_i, 0);
  EXPECT_EQ(TotalCount(r), 2000);
  // The two 30 x 20 faces (normals -z, +z) each beat every other face.
  int largest_min = 1 << 30;
  int others_max = 0;
  for (const PoseCount& p : r.poses) {
    if (std::abs(p.normal_M.z()) > 0.99) {
      largest_min = std::min(largest_min, p.count);
    } else {
      others_max = std::max(others_max, p.count);
    }
  }
  EXPECT_GT(largest_min, others_max);
  EXPECT_GT(largest_min, 2000 / 4);
}

TEST(DropValidationTest, CubeFrequenciesAreWithinTheir99PercentIntervalsOfOneSixth) {
  const geometry::PartAnalysis cube = Analyzed(posedb::testing::Box(20, 20, 20));
  ASSERT_EQ(cube.poses.poses.size(), 6u);
  const DropResult r = Dropped(cube, Params(2000));
  EXPECT_EQ(r.at_rest, 2000);
  EXPECT_EQ(r.type_ii, 0);
  for (const PoseCount& p : r.poses) {
    const auto [lo, hi] = WilsonInterval(p.count, r.at_rest, 2.5758293035489);
    EXPECT_LE(lo, 1.0 / 6) << "pose " << p.pose_index << " count " << p.count;
    EXPECT_GE(hi, 1.0 / 6) << "pose " << p.pose_index << " count " << p.count;
  }
}

TEST(DropValidationTest, LBracketHasNoTypeTwoErrorsInelasticOrBouncy) {
  const geometry::PartAnalysis bracket = Analyzed(posedb::testing::LBracket(40, 40, 5, 30));
  for (double restitution : {0.0, 0.25}) {
    const DropResult r = Dropped(bracket, Params(2000, restitution));
    EXPECT_EQ(r.type_ii, 0) << "restitution " << restitution;
    EXPECT_EQ(r.not_at_rest, 0) << "restitution " << restitution;
    EXPECT_EQ(r.matched, 2000) << "restitution " << restitution;
    // Every computed pose of this bracket occurs, near its quasi-static probability.
    EXPECT_EQ(r.type_i, 0) << "restitution " << restitution;
    EXPECT_LT(r.tv_distance, 0.1) << "restitution " << restitution;
  }
}

TEST(DropValidationTest, CylinderLandsOnItsSideFamilyFarMoreOftenThanOnItsCaps) {
  const geometry::PartAnalysis cylinder = Analyzed(posedb::testing::Cylinder(10, 20, 64));
  ASSERT_EQ(cylinder.poses.poses.size(), 3u);
  const DropResult r = Dropped(cylinder, Params(2000));
  EXPECT_EQ(r.type_ii, 0);
  EXPECT_EQ(r.not_at_rest, 0);
  int side = 0;
  int caps = 0;
  for (const PoseCount& p : r.poses) {
    const geometry::Pose& pose = cylinder.poses.poses[p.pose_index];
    if (pose.family_normals_M.size() > 1) {
      side += p.count;
    } else {
      caps += p.count;
      EXPECT_GT(p.count, 0) << "cap " << p.pose_index;
    }
  }
  EXPECT_EQ(side + caps, 2000);
  EXPECT_GT(side, 3 * caps);
}

TEST(DropValidationTest, SameSeedGivesIdenticalCountsWithOneAndTwoThreads) {
  const geometry::PartAnalysis box = Analyzed(posedb::testing::Box(30, 20, 10));
  const DropResult one = Dropped(box, Params(400, 0.25, 7), 1);
  const DropResult two = Dropped(box, Params(400, 0.25, 7), 2);
  ASSERT_EQ(one.poses.size(), two.poses.size());
  for (size_t i = 0; i < one.poses.size(); ++i) {
    EXPECT_EQ(one.poses[i].count, two.poses[i].count) << "pose " << i;
  }
  EXPECT_EQ(one.unmatched.size(), two.unmatched.size());
  EXPECT_EQ(one.mean_simulated_s, two.mean_simulated_s);
  // Another seed lands differently.
  const DropResult other = Dropped(box, Params(400, 0.25, 8), 2);
  bool differs = false;
  for (size_t i = 0; i < one.poses.size(); ++i) {
    differs |= one.poses[i].count != other.poses[i].count;
  }
  EXPECT_TRUE(differs);
}

TEST(DropValidationTest, PoseRemovedFromTheListShowsUpAsTypeTwoWithItsNormal) {
  const geometry::PartAnalysis box = Analyzed(posedb::testing::Box(30, 20, 10));
  const DropResult full = Dropped(box, Params(1000));
  // Remove the pose resting on the +z face.
  std::vector<geometry::Pose> missing;
  int removed_count = -1;
  for (size_t i = 0; i < box.poses.poses.size(); ++i) {
    if (box.poses.poses[i].normal_M.z() > 0.99) {
      removed_count = full.poses[i].count;
    } else {
      missing.push_back(box.poses.poses[i]);
    }
  }
  ASSERT_EQ(missing.size(), 5u);
  ASSERT_GT(removed_count, 0);
  const DropResult r = Dropped(box, Params(1000), 2, &missing);
  EXPECT_EQ(r.type_ii, 1);
  ASSERT_EQ(r.unmatched.size(), 1u);
  EXPECT_LT(AngleDeg(r.unmatched[0].normal_M, Vector3d(0, 0, 1)), 1.0);
  EXPECT_EQ(r.unmatched[0].count, removed_count);
  EXPECT_EQ(r.type_i, 0);
}

TEST(DropValidationTest, RemovedRollingFamilyIsOneTypeTwoCluster) {
  const geometry::PartAnalysis cylinder = Analyzed(posedb::testing::Cylinder(10, 20, 64));
  std::vector<geometry::Pose> caps;
  for (const geometry::Pose& pose : cylinder.poses.poses) {
    if (pose.family_normals_M.size() == 1) caps.push_back(pose);
  }
  ASSERT_EQ(caps.size(), 2u);
  const DropResult r = Dropped(cylinder, Params(500), 2, &caps);
  EXPECT_EQ(r.type_ii, 1);
  ASSERT_EQ(r.unmatched.size(), 1u);
  EXPECT_GT(r.unmatched[0].count, 300);
  EXPECT_NEAR(r.unmatched[0].normal_M.z(), 0, 1e-9);  // a side facet
  EXPECT_GT(r.unmatched[0].spread_deg, 90);           // all around the side
}

TEST(DropValidationTest, WasherAndLongProfileBothSettleInComputedPoses) {
  // A 10 mm washer 1 mm thick and a 500 mm profile: margins and steps scale with the part.
  for (const geometry::TriangleMesh& mesh :
       {posedb::testing::Cylinder(5, 1, 32), posedb::testing::Box(500, 20, 20)}) {
    const geometry::PartAnalysis part = Analyzed(mesh);
    const DropResult r = Dropped(part, Params(300));
    EXPECT_EQ(r.not_at_rest, 0);
    EXPECT_EQ(r.type_ii, 0);
    EXPECT_EQ(r.matched, 300);
    // Lands on its large faces (washer: flat; profile: the four long sides) most of the time.
    int big = 0;
    for (const PoseCount& p : r.poses) big += p.probability > 0.05 ? p.count : 0;
    EXPECT_GT(big, 270);
  }
}

TEST(DropValidationTest, RealLBracketMeshHasNoTypeTwoErrors) {
  auto loaded =
      geometry::ReadMeshFile(posedb::testing::CorpusMesh("diy8bit-openbeam/lbracket.stl"), {});
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  auto part = geometry::AnalyzePart(std::move(*loaded), {});
  ASSERT_TRUE(part.ok()) << part.status();
  const DropResult r = Dropped(*part, Params(1000));
  EXPECT_EQ(r.type_ii, 0);
  EXPECT_EQ(r.not_at_rest, 0);
  EXPECT_GE(r.poses_seen, 5);
}

}  // namespace
}  // namespace posedb::physics
