#include "jobs/poses_job.h"

#include <Eigen/Geometry>

#include "geometry/part_analysis.h"

namespace posedb::jobs {
namespace {

storage::PoseRecord PoseRecordOf(const std::string& model_id, const geometry::Pose& pose,
                                 const ResultCodec& codec) {
  storage::PoseRecord record;
  record.model_id = model_id;
  record.index = pose.index;
  record.probability = pose.probability;
  for (int k = 0; k < 3; ++k) record.normal[k] = pose.normal_M[k];
  const Eigen::Matrix4d T = pose.X_RM.matrix();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) record.transform[4 * r + c] = T(r, c);
  }
  record.com_height_mm = pose.com_height_mm;
  record.tilt_deg = pose.tilt_deg;
  record.support_area_mm2 = pose.support_area_mm2;
  record.symmetry_class = pose.symmetry_class;
  record.family_size = static_cast<int>(pose.family_normals_M.size());
  record.json = codec.EncodePose(pose);
  return record;
}

}  // namespace

core::Status RunPosesJob(JobContext& context, const ResultCodec& codec,
                         const PosesJobOptions& options) {
  const storage::JobRecord& job = context.job();
  POSEDB_RETURN_IF_ERROR(context.Progress(0.0, /*force=*/true));
  POSEDB_ASSIGN_OR_RETURN(const storage::ModelRecord model,
                          context.store().GetModel(job.model_id));
  POSEDB_ASSIGN_OR_RETURN(const ModelOptions model_options,
                          codec.DecodeModelOptions(model.options_json));
  POSEDB_ASSIGN_OR_RETURN(const std::string original, context.store().GetOriginal(model.id));

  POSEDB_RETURN_IF_ERROR(context.Progress(0.05));
  POSEDB_ASSIGN_OR_RETURN(geometry::LoadedMesh loaded,
                          LoadMeshIsolated(original, model_options.load, options.sandbox));
  POSEDB_RETURN_IF_ERROR(context.Progress(0.3));
  POSEDB_ASSIGN_OR_RETURN(const geometry::PartAnalysis analysis,
                          geometry::AnalyzePart(std::move(loaded), model_options.part));
  POSEDB_RETURN_IF_ERROR(context.Progress(0.5));

  storage::PosesJobResults results;
  results.summary_json = codec.EncodeSummary(analysis, model_options.part);
  for (const geometry::Pose& pose : analysis.poses.poses) {
    results.poses.push_back(PoseRecordOf(model.id, pose, codec));
  }
  results.job_result_json = "{\"model_id\":\"" + model.id +
                            "\",\"poses\":" + std::to_string(results.poses.size()) + "}";
  POSEDB_RETURN_IF_ERROR(context.Progress(0.95));
  return context.CompletePoses(results);
}

}  // namespace posedb::jobs
