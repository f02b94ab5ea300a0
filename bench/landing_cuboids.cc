// The measured cuboid series (tests/data/landing/cuboid_rolls.csv) against posedb: for each of
// the 15 square cuboids (square face y x y, length x), the quasi-static P(square face) and the
// landing estimate (physics::EstimateLandingFrequencies) under a drop protocol, with a fixed
// number of drops per cuboid; then the mean and worst |P - measured| of both.
//
// Usage: landing_cuboids [--kind drop|toss|roll] [--size-mm Y] [--drops N] [--height-mm H]
//                        [--restitution E]
//                        [--friction MU] [--spin RAD_S] [--speed-mm-s V] [--seed S]
//                        [--threads T]
// --kind starts from that kind's documented protocol (physics::DefaultProtocol); the other
// flags change its values. Prints one CSV row per cuboid, then the summary lines.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "geometry/part_analysis.h"
#include "physics/landing_estimate.h"
#include "tests/support/shapes.h"
#include "tests/support/test_paths.h"

namespace {

// The summed probability of the poses whose normal lies along the cuboid's length (z).
template <typename Get>
double SquareShare(const std::vector<posedb::geometry::Pose>& poses, Get get) {
  double sum = 0;
  for (const posedb::geometry::Pose& pose : poses) {
    if (std::abs(pose.normal_M.z()) > 0.99) sum += get(pose);
  }
  return sum;
}

}  // namespace

int main(int argc, char** argv) {
  double size_mm = 16;
  int drops = 4000;
  int threads = 2;
  posedb::physics::DropParams protocol = posedb::physics::DefaultProtocol();
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::string(argv[i]) != "--kind") continue;
    const auto kind = posedb::physics::LaunchKindFromName(argv[i + 1]);
    if (!kind) {
      std::fprintf(stderr, "landing_cuboids: --kind must be drop, toss or roll\n");
      return 2;
    }
    protocol = posedb::physics::DefaultProtocol(*kind);
  }
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const double value = std::atof(argv[i + 1]);
    if (flag == "--size-mm") size_mm = value;
    if (flag == "--drops") drops = static_cast<int>(value);
    if (flag == "--threads") threads = static_cast<int>(value);
    if (flag == "--height-mm") protocol.height_mm = value;
    if (flag == "--restitution") protocol.restitution = value;
    if (flag == "--friction") protocol.friction = value;
    if (flag == "--spin") protocol.max_spin_rad_s = value;
    if (flag == "--speed-mm-s") protocol.horizontal_speed_mm_s = value;
    if (flag == "--seed") protocol.seed = static_cast<std::uint64_t>(value);
  }
  posedb::physics::EstimateOptions options;
  options.max_drops = drops;
  options.batch_drops = drops;
  options.budget_s = 0;
  options.threads = threads;
  std::printf("x_over_y,measured,quasi_static,estimate,ci95_half_width,seconds\n");
  double qs_sum = 0, qs_worst = 0, est_sum = 0, est_worst = 0;
  const std::vector<posedb::testing::CuboidRollRow> rows = posedb::testing::ReadCuboidRollSeries();
  for (const posedb::testing::CuboidRollRow& row : rows) {
    posedb::geometry::LoadedMesh loaded;
    loaded.mesh = posedb::testing::Box(size_mm, size_mm, row.x_over_y * size_mm);
    auto part = posedb::geometry::AnalyzePart(std::move(loaded), {});
    if (!part.ok()) return 1;
    auto estimate = posedb::physics::EstimateLandingFrequencies(
        part->hull, part->mass, part->poses.poses, protocol, options);
    if (!estimate.ok()) return 1;
    std::vector<posedb::geometry::Pose> poses = part->poses.poses;
    posedb::physics::ApplyLandingEstimate(*estimate, poses);
    const double qs = SquareShare(poses, [](const auto& p) { return p.probability_quasi_static; });
    const double est = SquareShare(poses, [](const auto& p) { return p.probability; });
    const double half =
        SquareShare(poses,
                    [](const auto& p) { return p.probability_ci95_hi - p.probability_ci95_lo; }) /
        2;
    std::printf("%.2f,%.3f,%.3f,%.3f,%.3f,%.2f\n", row.x_over_y, row.measured, qs, est, half,
                estimate->seconds);
    qs_sum += std::abs(qs - row.measured);
    est_sum += std::abs(est - row.measured);
    qs_worst = std::max(qs_worst, std::abs(qs - row.measured));
    est_worst = std::max(est_worst, std::abs(est - row.measured));
  }
  const double n = static_cast<double>(rows.size());
  std::printf("quasi-static: mean %.3f worst %.3f\n", qs_sum / n, qs_worst);
  std::printf(
      "estimate (%s, height %.0f mm, restitution %.2f, friction %.2f, spin %.1f rad/s, "
      "speed %.0f mm/s, %d drops, %.0f mm): mean %.3f worst %.3f\n",
      std::string(posedb::physics::LaunchKindName(protocol.kind)).c_str(), protocol.height_mm,
      protocol.restitution, protocol.friction, protocol.max_spin_rad_s,
      protocol.horizontal_speed_mm_s, drops, size_mm, est_sum / n, est_worst);
  return 0;
}
