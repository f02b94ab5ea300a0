#include "physics/drop_statistics.h"

#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace posedb::physics {
namespace {

using Eigen::Vector3d;

Vector3d Tilted(const Vector3d& n, double deg, const Vector3d& axis) {
  return Eigen::AngleAxisd(deg * std::numbers::pi / 180, axis.normalized()) * n;
}

geometry::Pose PoseOf(int index, const Vector3d& normal, double probability,
                      std::vector<Vector3d> family = {}) {
  geometry::Pose pose;
  pose.index = index;
  pose.normal_M = normal;
  pose.probability = probability;
  pose.family_normals_M = family.empty() ? std::vector<Vector3d>{normal} : family;
  return pose;
}

DropOutcome RestingOn(const Vector3d& down) {
  DropOutcome outcome;
  outcome.end = DropEnd::kAtRest;
  outcome.down_M = outcome.raw_down_M = down.normalized();
  outcome.simulated_s = 1;
  outcome.steps = 100;
  return outcome;
}

TEST(WilsonIntervalTest, MatchesTabulatedValues) {
  const double z = 1.959963984540054;
  auto [lo0, hi0] = WilsonInterval(0, 10, z);
  EXPECT_EQ(lo0, 0);
  EXPECT_NEAR(hi0, 0.27753, 1e-5);
  auto [lo5, hi5] = WilsonInterval(5, 10, z);
  EXPECT_NEAR(lo5, 0.23659, 1e-5);
  EXPECT_NEAR(hi5, 0.76341, 1e-5);
  auto [lo10, hi10] = WilsonInterval(10, 10, z);
  EXPECT_NEAR(lo10, 0.72247, 1e-5);
  EXPECT_EQ(hi10, 1);
  auto [lo_none, hi_none] = WilsonInterval(0, 0, z);
  EXPECT_EQ(lo_none, 0);
  EXPECT_EQ(hi_none, 0);
}

TEST(MatchPoseTest, MatchesTheClosestNormalOrFamilyMemberWithinTolerance) {
  const Vector3d side0(1, 0, 0);
  const Vector3d side1 = Tilted(side0, 6, Vector3d::UnitZ());
  const std::vector<geometry::Pose> poses = {
      PoseOf(0, Vector3d(0, 0, -1), 0.4),
      PoseOf(1, side0, 0.6, {side0, side1}),
  };
  EXPECT_EQ(MatchPose(poses, Vector3d(0, 0, -1), 3), 0);
  EXPECT_EQ(MatchPose(poses, Tilted(Vector3d(0, 0, -1), 2.5, Vector3d::UnitX()), 3), 0);
  EXPECT_EQ(MatchPose(poses, Tilted(Vector3d(0, 0, -1), 3.5, Vector3d::UnitX()), 3), -1);
  // A family member counts like the representative normal.
  EXPECT_EQ(MatchPose(poses, Tilted(side1, 1, Vector3d::UnitY()), 3), 1);
  EXPECT_EQ(MatchPose(poses, Vector3d(0, 0, 1), 3), -1);
}

TEST(DropStatisticsTest, CountsFrequenciesTypesAndDistance) {
  const std::vector<geometry::Pose> poses = {
      PoseOf(0, Vector3d(0, 0, -1), 0.5),
      PoseOf(1, Vector3d(0, 0, 1), 0.3),
      PoseOf(2, Vector3d(0, -1, 0), 0.2),
  };
  std::vector<DropOutcome> outcomes;
  for (int i = 0; i < 6; ++i) outcomes.push_back(RestingOn(Vector3d(0, 0, -1)));
  for (int i = 0; i < 4; ++i) outcomes.push_back(RestingOn(Tilted({0, 0, 1}, 1, {1, 0, 0})));
  // Two landings near +x (2 degrees apart), one on +y: two missed poses.
  outcomes.push_back(RestingOn(Tilted({1, 0, 0}, 1, {0, 0, 1})));
  outcomes.push_back(RestingOn(Tilted({1, 0, 0}, -1, {0, 0, 1})));
  outcomes.push_back(RestingOn(Vector3d(0, 1, 0)));
  DropOutcome moving = RestingOn(Vector3d(0, 0, -1));
  moving.end = DropEnd::kNotAtRest;
  outcomes.push_back(moving);

  const DropResult r = DropStatistics(outcomes, poses, DropParams{});
  EXPECT_EQ(r.drops, 14);
  EXPECT_EQ(r.at_rest, 13);
  EXPECT_EQ(r.not_at_rest, 1);
  EXPECT_EQ(r.matched, 10);
  ASSERT_EQ(r.poses.size(), 3u);
  EXPECT_EQ(r.poses[0].count, 6);
  EXPECT_EQ(r.poses[1].count, 4);
  EXPECT_EQ(r.poses[2].count, 0);
  EXPECT_DOUBLE_EQ(r.poses[0].frequency, 6.0 / 13);
  EXPECT_DOUBLE_EQ(r.poses[1].probability, 0.3);
  EXPECT_LT(r.poses[0].ci95_lo, 6.0 / 13);
  EXPECT_GT(r.poses[0].ci95_hi, 6.0 / 13);
  EXPECT_EQ(r.type_i, 1);
  EXPECT_EQ(r.type_ii, 2);
  EXPECT_EQ(r.poses_seen, 4);
  ASSERT_EQ(r.unmatched.size(), 2u);
  EXPECT_EQ(r.unmatched[0].count, 2);  // most frequent first
  // Its normal is its most frequent direction, the first of the tie here.
  EXPECT_LT((r.unmatched[0].normal_M - Tilted({1, 0, 0}, 1, {0, 0, 1})).norm(), 1e-12);
  EXPECT_NEAR(r.unmatched[0].spread_deg, 2, 1e-9);
  EXPECT_EQ(r.unmatched[1].count, 1);
  EXPECT_LT((r.unmatched[1].normal_M - Vector3d(0, 1, 0)).norm(), 1e-12);
  const double tv =
      0.5 * (std::abs(6.0 / 13 - 0.5) + std::abs(4.0 / 13 - 0.3) + 0.2 + 2.0 / 13 + 1.0 / 13);
  EXPECT_NEAR(r.tv_distance, tv, 1e-12);
  EXPECT_DOUBLE_EQ(r.mean_simulated_s, 1.0);
  EXPECT_DOUBLE_EQ(r.mean_steps, 100.0);
}

TEST(DropStatisticsTest, ChainedDirectionsAreOneClusterNamedByTheirMode) {
  // A missed rolling family: facets 6 degrees apart around +x..+y, landed on unevenly.
  const std::vector<geometry::Pose> poses = {PoseOf(0, Vector3d(0, 0, -1), 1)};
  std::vector<DropOutcome> outcomes;
  for (int k = 0; k <= 15; ++k) {
    const Vector3d facet = Tilted({1, 0, 0}, 6.0 * k, {0, 0, 1});
    for (int i = 0; i < (k == 7 ? 5 : 1); ++i) outcomes.push_back(RestingOn(facet));
  }
  outcomes.push_back(RestingOn(Vector3d(-1, 0, 0)));  // 90 degrees from the chain's ends
  const DropResult r = DropStatistics(outcomes, poses, DropParams{});
  ASSERT_EQ(r.type_ii, 2);
  EXPECT_EQ(r.unmatched[0].count, 20);
  EXPECT_LT((r.unmatched[0].normal_M - Tilted({1, 0, 0}, 42, {0, 0, 1})).norm(), 1e-12);
  EXPECT_NEAR(r.unmatched[0].spread_deg, 48, 1e-9);
  EXPECT_EQ(r.unmatched[1].count, 1);
  // With steps wider than cluster_deg the chain falls apart.
  DropParams narrow;
  narrow.cluster_deg = 5;
  EXPECT_EQ(DropStatistics(outcomes, poses, narrow).type_ii, 17);
}

TEST(DropStatisticsTest, PerfectAgreementHasZeroDistance) {
  const std::vector<geometry::Pose> poses = {PoseOf(0, Vector3d(0, 0, -1), 0.75),
                                             PoseOf(1, Vector3d(0, 0, 1), 0.25)};
  std::vector<DropOutcome> outcomes(3, RestingOn(Vector3d(0, 0, -1)));
  outcomes.push_back(RestingOn(Vector3d(0, 0, 1)));
  const DropResult r = DropStatistics(outcomes, poses, DropParams{});
  EXPECT_NEAR(r.tv_distance, 0, 1e-15);
  EXPECT_EQ(r.type_i, 0);
  EXPECT_EQ(r.type_ii, 0);
}

TEST(DropStatisticsTest, NothingAtRestGivesZeroFrequencies) {
  const std::vector<geometry::Pose> poses = {PoseOf(0, Vector3d(0, 0, -1), 1)};
  DropOutcome moving;
  const DropResult r = DropStatistics({moving, moving}, poses, DropParams{});
  EXPECT_EQ(r.not_at_rest, 2);
  EXPECT_EQ(r.poses[0].frequency, 0);
  EXPECT_EQ(r.tv_distance, 0);
  EXPECT_EQ(r.type_i, 1);
}

}  // namespace
}  // namespace posedb::physics
