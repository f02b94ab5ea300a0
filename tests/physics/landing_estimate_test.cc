// The landing estimate (physics/landing_estimate.h): batches that continue one drop sequence,
// determinism, symmetric classes, the stops, and the measured cuboid series of The
// Mathematical Gazette note 97.16 (tests/data/landing/cuboid_rolls.csv) at the default
// protocol.
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "physics/landing_estimate.h"
#include "tests/physics/drop_fixtures.h"
#include "tests/support/shapes.h"
#include "tests/support/test_paths.h"

namespace posedb::physics {
namespace {

using testing::Analyzed;

EstimateOptions Fixed(int drops, int batch) {
  EstimateOptions options;
  options.max_drops = drops;
  options.batch_drops = batch;
  options.target_half_width = 1e-6;  // never: the drop count decides
  options.budget_s = 0;
  options.threads = 2;
  return options;
}

TEST(LandingEstimate, BatchesContinueOneDropSequence) {
  // Drops 0..599 in one batch or in batches of 100 are the same drops.
  const geometry::PartAnalysis part = Analyzed(posedb::testing::Box(30, 20, 10));
  const DropParams protocol = DefaultProtocol();
  auto one =
      EstimateLandingFrequencies(part.hull, part.mass, part.poses.poses, protocol, Fixed(600, 600));
  auto many =
      EstimateLandingFrequencies(part.hull, part.mass, part.poses.poses, protocol, Fixed(600, 100));
  ASSERT_TRUE(one.ok()) << one.status();
  ASSERT_TRUE(many.ok()) << many.status();
  EXPECT_EQ(one->drops, 600);
  EXPECT_EQ(many->drops, 600);
  EXPECT_EQ(one->stop, EstimateStop::kMaxDrops);
  ASSERT_EQ(one->poses.size(), many->poses.size());
  for (std::size_t i = 0; i < one->poses.size(); ++i) {
    EXPECT_EQ(one->poses[i].count, many->poses[i].count) << i;
    EXPECT_EQ(one->poses[i].probability, many->poses[i].probability) << i;
  }
}

TEST(LandingEstimate, StopsAtTheHalfWidthDeterministicallyWithSymmetricNumbers) {
  const geometry::PartAnalysis part = Analyzed(posedb::testing::Box(30, 20, 10));
  EstimateOptions options;
  options.budget_s = 0;  // only the deterministic stops
  options.target_half_width = 0.02;
  auto a = EstimateLandingFrequencies(part.hull, part.mass, part.poses.poses, DefaultProtocol(),
                                      options);
  options.threads = 1;
  auto b = EstimateLandingFrequencies(part.hull, part.mass, part.poses.poses, DefaultProtocol(),
                                      options);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(a->stop, EstimateStop::kHalfWidth);
  EXPECT_LE(a->max_half_width, 0.02);
  // Stops fall between batches of 8, 16, 32, ... up to batch_drops (500) drops.
  bool on_schedule = false;
  for (int done = 0, batch = 8; done <= a->drops; batch = std::min(2 * batch, 500)) {
    done += batch;
    on_schedule = on_schedule || done == a->drops;
  }
  EXPECT_TRUE(on_schedule) << a->drops;
  EXPECT_EQ(a->drops, b->drops);
  double sum = 0;
  for (std::size_t i = 0; i < a->poses.size(); ++i) {
    EXPECT_EQ(a->poses[i].probability, b->poses[i].probability) << i;
    EXPECT_LE(a->poses[i].ci95_lo, a->poses[i].probability);
    EXPECT_GE(a->poses[i].ci95_hi, a->poses[i].probability);
    sum += a->poses[i].probability;
    // The box's opposite faces are one symmetry class: one number.
    for (std::size_t j = 0; j < a->poses.size(); ++j) {
      if (part.poses.poses[i].symmetry_class == part.poses.poses[j].symmetry_class) {
        EXPECT_EQ(a->poses[i].probability, a->poses[j].probability);
      }
    }
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
}

TEST(LandingEstimate, AppliedPosesAreSortedByTheEstimateAndKeepTheQuasiStaticValue) {
  // A flat box lands on its large faces more often than their capture regions say (README,
  // drop tests: 0.44 against 0.32 each).
  const geometry::PartAnalysis part = Analyzed(posedb::testing::Box(30, 20, 10));
  auto estimate = EstimateLandingFrequencies(part.hull, part.mass, part.poses.poses,
                                             DefaultProtocol(), Fixed(1000, 500));
  ASSERT_TRUE(estimate.ok()) << estimate.status();
  std::vector<geometry::Pose> poses = part.poses.poses;
  ApplyLandingEstimate(*estimate, poses);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(poses[i].index, static_cast<int>(i));
    if (i > 0) {
      EXPECT_GE(poses[i - 1].probability, poses[i].probability);
    }
    const auto original = std::find_if(
        part.poses.poses.begin(), part.poses.poses.end(),
        [&](const geometry::Pose& p) { return p.normal_M.isApprox(poses[i].normal_M); });
    ASSERT_NE(original, part.poses.poses.end());
    EXPECT_EQ(poses[i].probability_quasi_static, original->probability);
  }
  EXPECT_NEAR(std::abs(poses[0].normal_M.z()), 1.0, 1e-9);  // a 30 x 20 face
  EXPECT_GT(poses[0].probability, poses[0].probability_quasi_static + 0.05);
  EXPECT_EQ(poses[0].symmetry_class, 0);
}

TEST(LandingEstimate, RejectsBadOptions) {
  EstimateOptions options;
  options.target_half_width = 0;
  EXPECT_EQ(ValidateEstimateOptions(options).reason(), "target_half_width");
  options = {};
  options.budget_s = -1;
  EXPECT_EQ(ValidateEstimateOptions(options).reason(), "budget_s");
  options = {};
  options.batch_drops = 0;
  EXPECT_EQ(ValidateEstimateOptions(options).reason(), "batch_drops");
}

TEST(LandingEstimate, LaunchKindsHaveNamesAndDocumentedValidProtocols) {
  for (LaunchKind kind : {LaunchKind::kDrop, LaunchKind::kToss, LaunchKind::kRoll}) {
    EXPECT_EQ(LaunchKindFromName(LaunchKindName(kind)), kind);
    const DropParams protocol = DefaultProtocol(kind);
    EXPECT_EQ(protocol.kind, kind);
    EXPECT_TRUE(ValidateDropParams(protocol).ok()) << LaunchKindName(kind);
  }
  EXPECT_FALSE(LaunchKindFromName("throw").has_value());
  // The drop is DropParams' own defaults (posedb drop's); toss and roll move sideways.
  EXPECT_EQ(DefaultProtocol().height_mm, DropParams{}.height_mm);
  EXPECT_EQ(DefaultProtocol().horizontal_speed_mm_s, 0);
  EXPECT_GT(DefaultProtocol(LaunchKind::kToss).horizontal_speed_mm_s, 0);
  EXPECT_GT(DefaultProtocol(LaunchKind::kRoll).horizontal_speed_mm_s, 0);
  EXPECT_LT(DefaultProtocol(LaunchKind::kRoll).height_mm, DefaultProtocol().height_mm);
}

// The summed estimate and 95% half-width of the poses whose normal lies along the z axis.
std::pair<double, double> AlongZ(const LandingEstimate& estimate,
                                 const std::vector<geometry::Pose>& poses) {
  double p = 0, half_width = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (std::abs(poses[i].normal_M.z()) < 0.99) continue;
    p += estimate.poses[i].probability;
    half_width += 0.5 * (estimate.poses[i].ci95_hi - estimate.poses[i].ci95_lo);
  }
  return {p, half_width};
}

TEST(LandingEstimate, ARolledThickCoinEndsOnItsRimMoreOftenThanADroppedOne) {
  // A coin 20 mm across and 14 mm thick: rolled forwards across the table it runs on its rim
  // like a wheel, and more rolls than drops end on the rim (measured with 2,000 of each:
  // faces 0.42 dropped, 0.18 rolled; quasi-static 0.43). The difference must exceed both
  // estimates' 95% half-widths together (Wilson, pooled over the two faces).
  const geometry::PartAnalysis part = Analyzed(posedb::testing::Cylinder(10, 14, 36));
  const auto& poses = part.poses.poses;
  auto dropped = EstimateLandingFrequencies(part.hull, part.mass, poses,
                                            DefaultProtocol(LaunchKind::kDrop), Fixed(400, 400));
  auto rolled = EstimateLandingFrequencies(part.hull, part.mass, poses,
                                           DefaultProtocol(LaunchKind::kRoll), Fixed(400, 400));
  ASSERT_TRUE(dropped.ok()) << dropped.status();
  ASSERT_TRUE(rolled.ok()) << rolled.status();
  const auto [drop_faces, drop_half_width] = AlongZ(*dropped, poses);
  const auto [roll_faces, roll_half_width] = AlongZ(*rolled, poses);
  EXPECT_GT(drop_faces - roll_faces, drop_half_width + roll_half_width)
      << "faces dropped " << drop_faces << ", rolled " << roll_faces;
}

// posedb's P(square face) for the 15 cuboids of the series under `protocol` against the
// measurements: the mean and worst |error|, and their sampling slack. 15 steel square cuboids,
// square face 16 x 16 mm, length x (the note's dice were cut from a bar; their absolute size
// does not change the dynamics' outcome much, gravity scales). 800 drops per cuboid keep a
// test to seconds. Sampling error: P(square) has a standard deviation sigma_i <= sqrt(p (1 -
// p) / 800) per cuboid, so the mean of the 15 |errors| may move by up to 2 sqrt(sum
// sigma_i^2) / 15 and the worst by 2 max sigma_i (two standard deviations) from their
// converged values (bench/RESULTS.md, "Landing frequencies").
struct SeriesMiss {
  double mean = 0, worst = 0;
  double mean_slack = 0, worst_slack = 0;
  double quasi_static_mean = 0;
};

SeriesMiss MissOfTheCuboidSeries(const DropParams& protocol) {
  constexpr int kDrops = 800;
  constexpr double kY = 16;
  const std::vector<posedb::testing::CuboidRollRow> rows = posedb::testing::ReadCuboidRollSeries();
  EXPECT_EQ(rows.size(), 15u);
  SeriesMiss miss;
  double variance = 0;
  for (const posedb::testing::CuboidRollRow& row : rows) {
    const geometry::PartAnalysis part = Analyzed(posedb::testing::Box(kY, kY, row.x_over_y * kY));
    auto estimate = EstimateLandingFrequencies(part.hull, part.mass, part.poses.poses, protocol,
                                               Fixed(kDrops, kDrops));
    EXPECT_TRUE(estimate.ok()) << estimate.status();
    if (!estimate.ok()) return miss;
    const double square = AlongZ(*estimate, part.poses.poses).first;
    double quasi_static = 0;
    for (const geometry::Pose& pose : part.poses.poses) {
      if (std::abs(pose.normal_M.z()) > 0.99) quasi_static += pose.probability;
    }
    const double error = std::abs(square - row.measured);
    miss.mean += error / rows.size();
    miss.worst = std::max(miss.worst, error);
    miss.quasi_static_mean += std::abs(quasi_static - row.measured) / rows.size();
    const double var = square * (1 - square) / estimate->matched;
    variance += var;
    miss.worst_slack = std::max(miss.worst_slack, 2 * std::sqrt(var));
  }
  miss.mean_slack = 2 * std::sqrt(variance) / rows.size();
  return miss;
}

TEST(LandingEstimate, MatchesTheMeasuredSquareCuboidSeries) {
  // The bounds (mean 0.03, worst 0.08) at the default protocol, plus the slack.
  const SeriesMiss miss = MissOfTheCuboidSeries(DefaultProtocol());
  EXPECT_LE(miss.mean, 0.03 + miss.mean_slack);
  EXPECT_LE(miss.worst, 0.08 + miss.worst_slack);
  // The quasi-static capture regions miss by far more (0.131 on average).
  EXPECT_GT(miss.quasi_static_mean, 0.12);
}

TEST(LandingEstimate, TheRollProtocolMatchesTheHandRolledSeriesToo) {
  // The documented roll was chosen on the same series (bench/RESULTS.md, "Toss and roll":
  // mean 0.023 to 0.028, worst 0.066 to 0.070 converged); the same bounds hold.
  const SeriesMiss miss = MissOfTheCuboidSeries(DefaultProtocol(LaunchKind::kRoll));
  EXPECT_LE(miss.mean, 0.03 + miss.mean_slack);
  EXPECT_LE(miss.worst, 0.08 + miss.worst_slack);
}

}  // namespace
}  // namespace posedb::physics
