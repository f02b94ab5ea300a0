#include "jobs/poses_job.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "core/logging.h"
#include "core/stopwatch.h"
#include "geometry/part_analysis.h"
#include "jobs/job_renders.h"
#include "jobs/part_steps.h"
#include "vision/pose_index.h"

namespace posedb::jobs {
namespace {

storage::PoseRecord PoseRecordOf(const std::string& model_id, const geometry::Pose& pose,
                                 const ResultCodec& codec) {
  storage::PoseRecord record;
  record.model_id = model_id;
  record.index = pose.index;
  record.probability = pose.probability;
  record.probability_quasi_static = pose.probability_quasi_static;
  record.probability_ci95_lo = pose.probability_ci95_lo;
  record.probability_ci95_hi = pose.probability_ci95_hi;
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

// The part's pictures: as drawn, and as records (six per pose, the overview and the contact
// sheet).
struct Pictures {
  render::PartRenders renders;
  std::vector<storage::RenderRecord> records;
};

core::Result<Pictures> RenderPictures(const std::string& model_id,
                                      const geometry::PartAnalysis& analysis,
                                      const render::PartRenderOptions& options) {
  POSEDB_ASSIGN_OR_RETURN(render::Renderer * renderer, ThreadRenderer());
  POSEDB_ASSIGN_OR_RETURN(render::PartRenders renders,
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
    records.push_back(RenderRecordOf(model_id, index, "bottom", std::move(pose.bottom), pose.info));
    records.push_back(
        RenderRecordOf(model_id, index, "gap-low", std::move(pose.gap_low), pose.info));
    records.push_back(
        RenderRecordOf(model_id, index, "gap-high", std::move(pose.gap_high), pose.info));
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
  return Pictures{std::move(renders), std::move(records)};
}

// The model's match index (docs/DESIGN.md section 2 step 12), built here from the pose renders
// in memory so that no server has to decode the PNGs and build it. The inputs are those the
// match service reads back from the stored records (matching/index_from_renders.cc): the
// transform and symmetry class of the pose records, the scale and origin of the render info,
// and the very pixels of the PNGs (which are lossless), so the two builds give the same index;
// tests/matching/job_index_test.cc checks it.
core::Result<storage::MatchIndexRecord> MatchIndexOf(
    const std::string& model_id, const std::vector<storage::PoseRecord>& poses,
    render::PartRenders renders, const std::vector<storage::RenderRecord>& records) {
  std::vector<vision::PoseRenders> inputs;
  for (size_t i = 0; i < poses.size() && i < renders.poses.size(); ++i) {
    render::TopView& view = renders.poses[i];
    vision::PoseRenders in;
    in.pose_index = poses[i].index;
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r) {
      // + 0.0 makes -0.0 the 0.0 that SQLite gives back (it stores integral reals as
      // integers), so that the index is the stored renders' to the bit.
      for (int c = 0; c < 4; ++c) T(r, c) = poses[i].transform[4 * r + c] + 0.0;
    }
    in.X_RM.matrix() = T;
    in.symmetry_class = poses[i].symmetry_class;
    in.px_per_mm = view.info.px_per_mm;
    in.origin_px = view.info.origin_px;
    if (view.height.width == view.mask.width && view.height.height == view.mask.height) {
      const std::uint16_t top =
          view.height.pixels.empty()
              ? 0
              : *std::max_element(view.height.pixels.begin(), view.height.pixels.end());
      in.top_height_mm = top * 0.01;
      in.height = std::move(view.height.pixels);
      if (view.bottom.pixels.size() == in.height.size()) in.bottom = std::move(view.bottom.pixels);
      if (view.gap_low.pixels.size() == in.height.size() &&
          view.gap_high.pixels.size() == in.height.size()) {
        in.gap_low = std::move(view.gap_low.pixels);
        in.gap_high = std::move(view.gap_high.pixels);
      }
    }
    in.mask = std::move(view.mask);
    in.shaded = std::move(view.shaded);
    inputs.push_back(std::move(in));
  }
  const std::string source = storage::MatchIndexSourceSha256(records);
  POSEDB_ASSIGN_OR_RETURN(const vision::ModelIndex index,
                          vision::BuildModelIndex(model_id, source, inputs));
  storage::MatchIndexRecord record;
  record.model_id = model_id;
  record.format_version = vision::kIndexFormatVersion;
  record.source_sha256 = source;
  record.features = vision::SerializeModelIndex(index);
  record.created_ms = WallClockMs();
  return record;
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
      geometry::PartAnalysis analysis,
      LoadAndAnalyze(context, original, model_options, options.sandbox, 0.05, 0.2));
  POSEDB_ASSIGN_OR_RETURN(const std::optional<physics::LandingEstimate> estimate,
                          EstimateLanding(context, analysis, model_options, options.estimate, 0.3));
  POSEDB_RETURN_IF_ERROR(context.Progress(0.5));

  storage::PosesJobResults results;
  results.summary_json =
      codec.EncodeSummary(analysis, model_options.part, estimate ? &*estimate : nullptr);
  for (const geometry::Pose& pose : analysis.poses.poses) {
    results.poses.push_back(PoseRecordOf(model.id, pose, codec));
  }
  StoppableStep render_step(context, 0.5);
  render::PartRenderOptions render_options = options.render;
  render_options.cancelled = render_step.Cancelled();
  POSEDB_ASSIGN_OR_RETURN(Pictures pictures,
                          render_step.Finish(RenderPictures(model.id, analysis, render_options)));
  results.renders = std::move(pictures.records);
  POSEDB_RETURN_IF_ERROR(context.Progress(0.9));
  // A part whose index cannot be built (a pose without a silhouette) is still ready; the server
  // then tries the build itself and says why matching it fails.
  core::Stopwatch index_watch;
  auto index = MatchIndexOf(model.id, results.poses, std::move(pictures.renders), results.renders);
  if (index.ok()) {
    results.match_index = std::move(*index);
    POSEDB_LOG(Info) << "poses job " << job.id << ": match index of model " << model.id << " ("
                     << results.poses.size() << " poses) built in "
                     << static_cast<int>(index_watch.ElapsedMs()) << " ms";
  } else {
    POSEDB_LOG(Warning) << "poses job " << job.id << ": match index of model " << model.id << ": "
                        << index.status();
  }
  results.job_result_json = "{\"model_id\":\"" + model.id +
                            "\",\"poses\":" + std::to_string(results.poses.size()) +
                            ",\"images\":" + std::to_string(results.renders.size()) + "}";
  POSEDB_RETURN_IF_ERROR(context.Progress(0.95));
  return context.CompletePoses(results);
}

}  // namespace posedb::jobs
