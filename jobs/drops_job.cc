#include "jobs/drops_job.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "core/png.h"
#include "geometry/part_analysis.h"
#include "jobs/job_renders.h"
#include "jobs/part_steps.h"
#include "physics/drop_statistics.h"
#include "storage/store.h"

namespace posedb::jobs {
namespace {

// Progress milestones: parsing and analysis, then the drops, then the picture.
constexpr double kAnalysed = 0.1;
constexpr double kDropped = 0.9;

storage::DropRunRecord DropRunOf(const physics::DropResult& result, const std::string& id,
                                 const std::string& model_id, const std::string& params_json,
                                 std::string result_json) {
  storage::DropRunRecord run;
  run.id = id;
  run.model_id = model_id;
  run.drops = result.drops;
  run.type_i = result.type_i;
  run.type_ii = result.type_ii;
  run.tv_distance = result.tv_distance;
  run.seconds = result.seconds;
  run.params_json = params_json;
  run.result_json = std::move(result_json);
  for (const physics::PoseCount& pose : result.poses) {
    run.counts.push_back({.pose_index = pose.pose_index,
                          .count = pose.count,
                          .frequency = pose.frequency,
                          .ci_low = pose.ci95_lo,
                          .ci_high = pose.ci95_hi,
                          .probability = pose.probability});
  }
  return run;
}

// The faces of the landing map: every computed pose, then every missed one.
std::vector<render::LandedFace> LandedFaces(const physics::DropResult& result,
                                            const std::vector<geometry::Pose>& poses) {
  std::vector<render::LandedFace> faces;
  for (size_t i = 0; i < result.poses.size() && i < poses.size(); ++i) {
    const physics::PoseCount& count = result.poses[i];
    faces.push_back({.face = poses[i],
                     .computed = true,
                     .count = count.count,
                     .frequency = count.frequency,
                     .probability = count.probability});
  }
  for (const physics::UnmatchedCluster& cluster : result.unmatched) {
    render::LandedFace missed;
    missed.face.index = -1;
    missed.face.normal_M = cluster.normal_M;
    missed.computed = false;
    missed.count = cluster.count;
    missed.frequency = cluster.frequency;
    faces.push_back(std::move(missed));
  }
  return faces;
}

core::Result<storage::RenderRecord> LandingRecord(const geometry::PartAnalysis& analysis,
                                                  const physics::DropResult& result,
                                                  const std::string& drop_id,
                                                  const std::string& model_id,
                                                  const render::LandingMapOptions& options) {
  POSEDB_ASSIGN_OR_RETURN(render::Renderer * renderer, ThreadRenderer());
  const std::vector<render::LandedFace> faces = LandedFaces(result, analysis.poses.poses);
  POSEDB_ASSIGN_OR_RETURN(const core::RgbImage picture,
                          render::LandingMap(*renderer, analysis.loaded.mesh, analysis.hull, faces,
                                             result.at_rest, options));
  POSEDB_ASSIGN_OR_RETURN(std::string png, core::EncodePng(picture));
  render::RenderInfo info;
  info.width_px = picture.width;
  info.height_px = picture.height;
  return RenderRecordOf(model_id, -1, LandingRenderKind(drop_id), std::move(png), info);
}

// The drops with the job's progress and cancellation wired in: the simulation polls
// `cancelled` as often as it reports progress, and a cancel request or a lost lease learnt
// while reporting stops it.
core::Result<physics::DropResult> SimulateWithProgress(JobContext& context,
                                                       const geometry::PartAnalysis& analysis,
                                                       const physics::DropParams& params,
                                                       const DropsJobOptions& options) {
  core::Status stop = core::OkStatus();
  physics::RunControl control;
  control.threads = std::max(1, options.threads);
  control.progress = [&](double fraction) {
    if (stop.ok()) stop = context.Progress(kAnalysed + (kDropped - kAnalysed) * fraction);
  };
  control.cancelled = [&] { return !stop.ok() || context.Canceled(); };
  core::Result<physics::DropResult> result = physics::RunDropTest(
      analysis.hull, analysis.mass, analysis.poses.poses, params, control, options.simulation);
  if (!stop.ok()) return stop;
  if (!result.ok() && result.status().code() == core::StatusCode::kCancelled) {
    // Stopped by the heartbeat's flag: say why as Progress does (canceled, interrupted, lost).
    const core::Status now = context.Progress(kDropped, /*force=*/true);
    return now.ok() ? result.status() : now;
  }
  return result;
}

// The stored poses' order and probabilities on the re-analysed poses: the poses job sorted
// them by the landing estimate, which is not computed again here. Matched by normal (the
// analysis is deterministic, so the normals are the stored ones to round-off).
core::Result<std::vector<geometry::Pose>> InStoredOrder(
    const std::vector<geometry::Pose>& analysed, const std::vector<storage::PoseRecord>& stored) {
  std::vector<geometry::Pose> poses;
  for (const storage::PoseRecord& record : stored) {
    const Eigen::Vector3d normal(record.normal[0], record.normal[1], record.normal[2]);
    const geometry::Pose* best = nullptr;
    for (const geometry::Pose& pose : analysed) {
      if (!best || pose.normal_M.dot(normal) > best->normal_M.dot(normal)) best = &pose;
    }
    if (!best || best->normal_M.dot(normal) < std::cos(0.1 * std::numbers::pi / 180)) {
      return core::FailedPreconditionError(
          "poses_changed", "stored pose " + std::to_string(record.index) +
                               " is not among the part's poses now; recompute the poses first");
    }
    geometry::Pose pose = *best;
    pose.index = record.index;
    pose.symmetry_class = record.symmetry_class;
    pose.probability = record.probability;
    pose.probability_quasi_static = record.probability_quasi_static;
    pose.probability_ci95_lo = record.probability_ci95_lo;
    pose.probability_ci95_hi = record.probability_ci95_hi;
    poses.push_back(std::move(pose));
  }
  return poses;
}

}  // namespace

std::string LandingRenderKind(const std::string& drop_id) { return "landing:" + drop_id; }

core::Status RunDropsJob(JobContext& context, const ResultCodec& codec,
                         const DropsJobOptions& options) {
  const storage::JobRecord& job = context.job();
  POSEDB_RETURN_IF_ERROR(context.Progress(0.0, /*force=*/true));
  POSEDB_ASSIGN_OR_RETURN(const storage::ModelRecord model, context.store().GetModel(job.model_id));
  if (model.status != storage::ModelStatus::kReady) {
    return core::FailedPreconditionError("model_not_ready",
                                         "the model's poses are not computed; drop it when ready");
  }
  POSEDB_ASSIGN_OR_RETURN(const physics::DropParams params,
                          codec.DecodeDropParams(job.params_json));
  POSEDB_ASSIGN_OR_RETURN(const ModelOptions model_options,
                          codec.DecodeModelOptions(model.options_json));
  POSEDB_ASSIGN_OR_RETURN(const std::string original, context.store().GetOriginal(model.id));
  POSEDB_ASSIGN_OR_RETURN(geometry::PartAnalysis analysis,
                          LoadAndAnalyze(context, original, model_options, options.sandbox, 0, 0));
  // The analysis is deterministic, so it gives the stored poses again; a changed list (a newer
  // posedb with other results) would put counts on the wrong pose indices.
  if (static_cast<int>(analysis.poses.poses.size()) != model.pose_count) {
    return core::FailedPreconditionError(
        "poses_changed", "the part now gives " + std::to_string(analysis.poses.poses.size()) +
                             " poses, the stored list has " + std::to_string(model.pose_count) +
                             "; recompute the poses first");
  }
  POSEDB_ASSIGN_OR_RETURN(const std::vector<storage::PoseRecord> stored,
                          context.store().ListPoses(model.id));
  POSEDB_ASSIGN_OR_RETURN(analysis.poses.poses, InStoredOrder(analysis.poses.poses, stored));
  POSEDB_RETURN_IF_ERROR(context.Progress(kAnalysed, /*force=*/true));

  POSEDB_ASSIGN_OR_RETURN(const physics::DropResult result,
                          SimulateWithProgress(context, analysis, params, options));
  const std::string drop_id = storage::NewId("d");
  storage::DropJobResults results;
  results.run = DropRunOf(result, drop_id, model.id, job.params_json,
                          codec.EncodeDropResult(result, drop_id, model.id));
  POSEDB_ASSIGN_OR_RETURN(storage::RenderRecord landing,
                          LandingRecord(analysis, result, drop_id, model.id, options.landing));
  results.renders.push_back(std::move(landing));
  results.job_result_json = "{\"drop_id\":\"" + drop_id + "\",\"model_id\":\"" + model.id +
                            "\",\"drops\":" + std::to_string(result.drops) +
                            ",\"type_i\":" + std::to_string(result.type_i) +
                            ",\"type_ii\":" + std::to_string(result.type_ii) + "}";
  POSEDB_RETURN_IF_ERROR(context.Progress(0.95, /*force=*/true));
  return context.CompleteDrops(results);
}

}  // namespace posedb::jobs
