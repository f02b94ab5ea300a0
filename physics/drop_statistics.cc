#include "physics/drop_statistics.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <tuple>

#include "core/stopwatch.h"

namespace posedb::physics {
namespace {

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  // atan2 of |a x b| and a . b: accurate for tiny angles, unlike acos.
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / std::numbers::pi;
}

// One distinct unmatched rest direction (drops end on hull face normals, so directions
// repeat exactly) and how often it occurred.
struct Direction {
  Eigen::Vector3d down_M;
  int count = 0;
  int first = 0;  // position of its first occurrence among the unmatched drops
};

int Root(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

std::pair<double, double> WilsonInterval(int k, int n, double z) {
  if (n <= 0) return {0.0, 0.0};
  // Wilson 1927, "Probable inference, the law of succession, and statistical inference".
  const double p = static_cast<double>(k) / n;
  const double z2 = z * z;
  const double denominator = 1 + z2 / n;
  const double centre = (p + z2 / (2.0 * n)) / denominator;
  const double half = z * std::sqrt(p * (1 - p) / n + z2 / (4.0 * n * n)) / denominator;
  // The bounds at k == 0 and k == n are exactly 0 and 1; say so despite round-off.
  return {k == 0 ? 0.0 : std::clamp(centre - half, 0.0, 1.0),
          k == n ? 1.0 : std::clamp(centre + half, 0.0, 1.0)};
}

int MatchPose(const std::vector<geometry::Pose>& poses, const Eigen::Vector3d& down_M,
              double tol_deg) {
  int best = -1;
  double best_deg = tol_deg;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const geometry::Pose& pose = poses[i];
    double deg = AngleDeg(pose.normal_M, down_M);
    for (const Eigen::Vector3d& n : pose.family_normals_M) deg = std::min(deg, AngleDeg(n, down_M));
    if (deg <= best_deg) {
      best_deg = deg;
      best = static_cast<int>(i);
    }
  }
  return best;
}

DropResult DropStatistics(const std::vector<DropOutcome>& outcomes,
                          const std::vector<geometry::Pose>& poses, const DropParams& params) {
  DropResult result;
  result.params = params;
  result.drops = static_cast<int>(outcomes.size());
  std::vector<int> counts(poses.size(), 0);
  std::vector<Direction> unmatched;
  double simulated_s = 0;
  double steps = 0;
  for (const DropOutcome& outcome : outcomes) {
    simulated_s += outcome.simulated_s;
    steps += outcome.steps;
    if (outcome.end != DropEnd::kAtRest) {
      ++result.not_at_rest;
      continue;
    }
    ++result.at_rest;
    if (outcome.moving) ++result.moving;
    if (outcome.settle == SettleKind::kRolling) ++result.rolling;
    if (outcome.settle == SettleKind::kWobbling) ++result.wobbling;
    const int match = MatchPose(poses, outcome.down_M, params.match_tol_deg);
    if (match >= 0) {
      ++counts[match];
      ++result.matched;
      continue;
    }
    bool seen = false;
    for (Direction& d : unmatched) {
      if (d.down_M.dot(outcome.down_M) > 1 - 1e-12) {
        ++d.count;
        seen = true;
        break;
      }
    }
    if (!seen) {
      unmatched.push_back({outcome.down_M, 1, static_cast<int>(unmatched.size())});
    }
  }
  if (result.drops > 0) {
    result.mean_simulated_s = simulated_s / result.drops;
    result.mean_steps = steps / result.drops;
  }

  const int n = result.at_rest;
  const double z95 = 1.959963984540054;
  double tv = 0;
  double tv_quasi_static = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    PoseCount count;
    count.pose_index = poses[i].index;
    count.normal_M = poses[i].normal_M;
    count.count = counts[i];
    count.frequency = n > 0 ? static_cast<double>(counts[i]) / n : 0.0;
    std::tie(count.ci95_lo, count.ci95_hi) = WilsonInterval(counts[i], n, z95);
    count.probability = poses[i].probability;
    count.probability_quasi_static = poses[i].probability_quasi_static;
    tv += std::abs(count.frequency - count.probability);
    tv_quasi_static += std::abs(count.frequency - count.probability_quasi_static);
    if (count.count == 0) {
      ++result.type_i;
    } else {
      ++result.poses_seen;
    }
    result.poses.push_back(count);
  }

  // Single-linkage clusters of the unmatched directions: chains of directions within
  // cluster_deg of each other are one missed pose (a missed neutral family is one chain).
  std::vector<int> parent(unmatched.size());
  for (std::size_t i = 0; i < unmatched.size(); ++i) parent[i] = static_cast<int>(i);
  for (std::size_t i = 0; i < unmatched.size(); ++i) {
    for (std::size_t j = i + 1; j < unmatched.size(); ++j) {
      if (AngleDeg(unmatched[i].down_M, unmatched[j].down_M) <= params.cluster_deg) {
        parent[Root(parent, static_cast<int>(j))] = Root(parent, static_cast<int>(i));
      }
    }
  }
  std::vector<std::vector<int>> members(unmatched.size());
  for (std::size_t i = 0; i < unmatched.size(); ++i) {
    members[Root(parent, static_cast<int>(i))].push_back(static_cast<int>(i));
  }
  std::vector<int> first_of;  // per cluster, its earliest direction, for a stable order
  for (const std::vector<int>& group : members) {
    if (group.empty()) continue;
    // The cluster's normal: its most frequent direction (the earliest on ties), a real face.
    int mode = group[0];
    UnmatchedCluster out;
    for (int i : group) {
      out.count += unmatched[i].count;
      if (unmatched[i].count > unmatched[mode].count) mode = i;
    }
    out.normal_M = unmatched[mode].down_M;
    for (int i : group) {
      out.spread_deg = std::max(out.spread_deg, AngleDeg(out.normal_M, unmatched[i].down_M));
    }
    out.frequency = n > 0 ? static_cast<double>(out.count) / n : 0.0;
    std::tie(out.ci95_lo, out.ci95_hi) = WilsonInterval(out.count, n, z95);
    tv += out.frequency;
    tv_quasi_static += out.frequency;
    result.unmatched.push_back(out);
    first_of.push_back(unmatched[group[0]].first);
  }
  // The most frequent first; ties by first occurrence.
  std::vector<int> order(result.unmatched.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    if (result.unmatched[a].count != result.unmatched[b].count) {
      return result.unmatched[a].count > result.unmatched[b].count;
    }
    return first_of[a] < first_of[b];
  });
  std::vector<UnmatchedCluster> sorted;
  sorted.reserve(order.size());
  for (int i : order) sorted.push_back(result.unmatched[i]);
  result.unmatched = std::move(sorted);
  result.type_ii = static_cast<int>(result.unmatched.size());
  result.poses_seen += result.type_ii;
  result.tv_distance = n > 0 ? 0.5 * tv : 0.0;
  result.tv_distance_quasi_static = n > 0 ? 0.5 * tv_quasi_static : 0.0;
  return result;
}

core::Result<DropResult> RunDropTest(const geometry::ConvexHull& hull,
                                     const geometry::MassProperties& mass,
                                     const std::vector<geometry::Pose>& poses,
                                     const DropParams& params, const RunControl& control,
                                     const SimulationSettings& settings) {
  core::Stopwatch watch;
  POSEDB_RETURN_IF_ERROR(ValidateDropParams(params));
  POSEDB_ASSIGN_OR_RETURN(const RigidBodyModel body, RigidBodyModelOf(hull, mass));
  POSEDB_ASSIGN_OR_RETURN(const std::vector<DropOutcome> outcomes,
                          SimulateDrops(body, params, control, settings));
  DropResult result = DropStatistics(outcomes, poses, params);
  result.seconds = watch.ElapsedMs() / 1000.0;
  return result;
}

}  // namespace posedb::physics
