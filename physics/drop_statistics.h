#pragma once

#include <utility>
#include <vector>

#include <Eigen/Core>

#include "geometry/stable_poses.h"
#include "physics/drop_simulation.h"

// Classifying drop outcomes into computed poses and comparing landing frequencies with the
// quasi-static probabilities (docs/DESIGN.md section 2 step 11, docs/ALGORITHMS.md section 6; the
// paper's section 6, Table 3).
namespace posedb::physics {

// Landings of one computed pose.
struct PoseCount {
  int pose_index = 0;                                  // geometry::Pose::index
  Eigen::Vector3d normal_M = Eigen::Vector3d::Zero();  // the pose's normal (model frame)
  int count = 0;                                       // drops that came to rest in it
  double frequency = 0;                                // count / drops at rest
  double ci95_lo = 0;                                  // Wilson 95% interval of frequency
  double ci95_hi = 0;
  double probability = 0;  // the pose's probability (the landing estimate, or quasi-static)
  double probability_quasi_static = 0;  // the capture region, from the geometry
};

// Rest directions that matched no computed pose and lie close together: one missed pose.
struct UnmatchedCluster {
  // The cluster's most frequent rest direction (a hull face normal; unit, model frame).
  Eigen::Vector3d normal_M = Eigen::Vector3d::Zero();
  int count = 0;
  double frequency = 0;  // count / drops at rest
  double ci95_lo = 0;    // Wilson 95% interval of frequency
  double ci95_hi = 0;
  double spread_deg = 0;  // largest angle between a member direction and normal_M
};

// The drop result (docs/DESIGN.md section 5, "A drop result"; ids are the caller's).
struct DropResult {
  DropParams params;
  int drops = 0;        // simulated
  int at_rest = 0;      // came to rest: the denominator of all frequencies
  int not_at_rest = 0;  // not settled after SimulationSettings::max_simulated_s
  int moving = 0;       // settled, but still rolling or sliding (DropOutcome::moving)
  int rolling = 0;      // settled by rolling steadily (SettleKind::kRolling)
  int wobbling = 0;     // settled by wobbling steadily (SettleKind::kWobbling)
  int matched = 0;      // at rest in a computed pose
  // One entry per computed pose, in the order of the pose list.
  std::vector<PoseCount> poses;
  // Unmatched clusters, the most frequent first.
  std::vector<UnmatchedCluster> unmatched;
  int poses_seen = 0;  // computed poses landed at least once, plus unmatched clusters
  int type_i = 0;      // computed poses that never landed (false positives)
  int type_ii = 0;     // unmatched clusters: landed poses the computation missed
  // Total variation distance, 1/2 sum |frequency - probability| over computed poses and
  // unmatched clusters (probability 0), against Pose::probability (the landing estimate where
  // the poses carry one); 0 when nothing came to rest.
  double tv_distance = 0;
  // The same against the quasi-static probabilities (Pose::probability_quasi_static).
  double tv_distance_quasi_static = 0;
  double mean_simulated_s = 0;  // mean simulated time per drop
  double mean_steps = 0;        // mean solver steps per drop
  double seconds = 0;           // wall-clock time of the run (set by RunDropTest)
};

// Wilson score interval for k successes in n trials at normal quantile z (1.959964 for 95%,
// 2.575829 for 99%). {0, 0} for n == 0. Clamped to [0, 1].
std::pair<double, double> WilsonInterval(int k, int n, double z);

// The pose a rest direction down_M (unit, model frame) belongs to: the pose with a normal or
// family normal closest to it, if within tol_deg; -1 otherwise. Returns the position in `poses`.
int MatchPose(const std::vector<geometry::Pose>& poses, const Eigen::Vector3d& down_M,
              double tol_deg);

// Classifies outcomes (in drop order) against `poses` with params.match_tol_deg and clusters
// the unmatched rest directions by single linkage: directions joined by a chain of steps of at
// most params.cluster_deg form one cluster, so a missed neutral family (a cylinder's side, 64
// facets 5.6 degrees apart) is reported once. Deterministic. Drops not at rest are counted,
// never classified. `seconds` is left 0. Thread-safe.
DropResult DropStatistics(const std::vector<DropOutcome>& outcomes,
                          const std::vector<geometry::Pose>& poses, const DropParams& params);

// The whole drop test: builds the body (rigid_body.h), simulates (drop_simulation.h) and
// classifies. Errors from RigidBodyModelOf, ValidateDropParams and SimulateDrops (kCancelled
// included). Thread-safe; the inputs are only read.
core::Result<DropResult> RunDropTest(const geometry::ConvexHull& hull,
                                     const geometry::MassProperties& mass,
                                     const std::vector<geometry::Pose>& poses,
                                     const DropParams& params, const RunControl& control,
                                     const SimulationSettings& settings = {});

}  // namespace posedb::physics
