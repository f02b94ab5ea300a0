#include "jobs/poses_job.h"

#include <memory>

#include <Eigen/Geometry>

#include "geometry/part_analysis.h"
#include "jobs/job_renders.h"
#include "jobs/part_steps.h"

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

// Every picture of the part as records: three per pose, the overview and the contact sheet.
core::Result<std::vector<storage::RenderRecord>> RenderRecords(
    const std::string& model_id, const geometry::PartAnalysis& analysis,
    const render::PartRenderOptions& options) {
  POSEDB_ASSIGN_OR_RETURN(render::Renderer * renderer, ThreadRenderer());
  POSEDB_ASSIGN_OR_RETURN(const render::PartRenders renders,
                          render::RenderPart(*renderer, analysis, options));
  POSEDB_ASSIGN_OR_RETURN(render::PartPngs pngs,
                          render::EncodePartRenders(renders, options.cancelled));
  std::vector<storage::RenderRecord> records;
  for (size_t i = 0; i < pngs.poses.size(); ++i) {
    render::PosePngs& pose = pngs.poses[i];
    const int index = analysis.poses.poses[i].index;
    records.push_back(RenderRecordOf(model_id, index, "shaded", std::move(pose.shaded), pose.info));
    records.push_back(RenderRecordOf(model_id, index, "mask", std::move(pose.mask), pose.info));
    records.push_back(RenderRecordOf(model_id, index, "height", std::move(pose.height), pose.info));
  }
  render::RenderInfo overview;
  overview.width_px = renders.overview.width;
  overview.height_px = renders.overview.height;
  records.push_back(RenderRecordOf(model_id, -1, "overview", std::move(pngs.overview), overview));
  render::RenderInfo sheet;
  sheet.width_px = renders.contact_sheet.width;
  sheet.height_px = renders.contact_sheet.height;
  records.push_back(
      RenderRecordOf(model_id, -1, "contact-sheet", std::move(pngs.contact_sheet), sheet));
  return records;
}

}  // namespace

core::Status RunPosesJob(JobContext& context, const ResultCodec& codec,
                         const PosesJobOptions& options) {
  const storage::JobRecord& job = context.job();
  POSEDB_RETURN_IF_ERROR(context.Progress(0.0, /*force=*/true));
  POSEDB_ASSIGN_OR_RETURN(const storage::ModelRecord model, context.store().GetModel(job.model_id));
  POSEDB_ASSIGN_OR_RETURN(const ModelOptions model_options,
                          codec.DecodeModelOptions(model.options_json));
  POSEDB_ASSIGN_OR_RETURN(const std::string original, context.store().GetOriginal(model.id));

  POSEDB_RETURN_IF_ERROR(context.Progress(0.05));
  POSEDB_ASSIGN_OR_RETURN(
      const geometry::PartAnalysis analysis,
      LoadAndAnalyze(context, original, model_options, options.sandbox, 0.05, 0.3));
  POSEDB_RETURN_IF_ERROR(context.Progress(0.5));

  storage::PosesJobResults results;
  results.summary_json = codec.EncodeSummary(analysis, model_options.part);
  for (const geometry::Pose& pose : analysis.poses.poses) {
    results.poses.push_back(PoseRecordOf(model.id, pose, codec));
  }
  StoppableStep render_step(context, 0.5);
  render::PartRenderOptions render_options = options.render;
  render_options.cancelled = render_step.Cancelled();
  POSEDB_ASSIGN_OR_RETURN(results.renders,
                          render_step.Finish(RenderRecords(model.id, analysis, render_options)));
  results.job_result_json = "{\"model_id\":\"" + model.id +
                            "\",\"poses\":" + std::to_string(results.poses.size()) +
                            ",\"images\":" + std::to_string(results.renders.size()) + "}";
  POSEDB_RETURN_IF_ERROR(context.Progress(0.95));
  return context.CompletePoses(results);
}

}  // namespace posedb::jobs
