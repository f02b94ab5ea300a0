#include "render/part_renders.h"

#include <utility>

#include "core/png.h"

namespace posedb::render {
namespace {

core::Status CheckNotCancelled(const std::function<bool()>& cancelled) {
  if (cancelled && cancelled()) {
    return core::CancelledError("cancelled", "drawing the part's pictures was stopped");
  }
  return core::OkStatus();
}

core::Result<PartRenders> DrawAll(Renderer& renderer, const MeshHandle& mesh,
                                  const geometry::PartAnalysis& analysis,
                                  const PartRenderOptions& options) {
  const std::vector<geometry::Pose>& poses = analysis.poses.poses;
  POSEDB_ASSIGN_OR_RETURN(const std::vector<RenderInfo> infos,
                          PlanTopViews(analysis.hull.vertices, poses, options.top_view));
  PartRenders renders;
  for (size_t i = 0; i < poses.size(); ++i) {
    POSEDB_RETURN_IF_ERROR(CheckNotCancelled(options.cancelled));
    POSEDB_ASSIGN_OR_RETURN(TopView view, RenderTopView(renderer, mesh, poses[i].X_RM, infos[i]));
    AddColumnGaps(analysis.loaded.mesh, poses[i].X_RM, &view);
    renders.poses.push_back(std::move(view));
  }
  POSEDB_RETURN_IF_ERROR(CheckNotCancelled(options.cancelled));
  POSEDB_ASSIGN_OR_RETURN(renders.overview,
                          Overview(renderer, mesh, analysis.hull, poses, options.overview));
  POSEDB_RETURN_IF_ERROR(CheckNotCancelled(options.cancelled));
  POSEDB_ASSIGN_OR_RETURN(renders.contact_sheet,
                          ContactSheet(renders.poses, poses, options.contact_sheet));
  return renders;
}

}  // namespace

core::Result<PartRenders> RenderPart(Renderer& renderer, const geometry::PartAnalysis& analysis,
                                     const PartRenderOptions& options) {
  // One upload serves both: top views draw it in uniform white, the overview in its colours.
  const geometry::TriangleMesh& mesh = analysis.loaded.mesh;
  const std::vector<Rgb> colors =
      SupportFaceColors(mesh, analysis.hull, analysis.poses.poses, options.overview);
  POSEDB_ASSIGN_OR_RETURN(const MeshHandle handle, renderer.AddMesh(mesh, colors, options.upload));
  core::Result<PartRenders> renders = DrawAll(renderer, handle, analysis, options);
  const core::Status removed = renderer.RemoveMesh(handle);
  if (renders.ok() && !removed.ok()) return removed;
  return renders;
}

core::Result<PartPngs> EncodePartRenders(const PartRenders& renders,
                                         const std::function<bool()>& cancelled) {
  PartPngs pngs;
  for (const TopView& view : renders.poses) {
    POSEDB_RETURN_IF_ERROR(CheckNotCancelled(cancelled));
    PosePngs pose;
    pose.info = view.info;
    POSEDB_ASSIGN_OR_RETURN(pose.shaded, EncodePng(view.shaded));
    POSEDB_ASSIGN_OR_RETURN(pose.mask, EncodePng(view.mask));
    POSEDB_ASSIGN_OR_RETURN(pose.height, EncodePng(view.height));
    POSEDB_ASSIGN_OR_RETURN(pose.bottom, EncodePng(view.bottom));
    POSEDB_ASSIGN_OR_RETURN(pose.gap_low, EncodePng(view.gap_low));
    POSEDB_ASSIGN_OR_RETURN(pose.gap_high, EncodePng(view.gap_high));
    pngs.poses.push_back(std::move(pose));
  }
  POSEDB_ASSIGN_OR_RETURN(pngs.overview, EncodePng(renders.overview));
  POSEDB_ASSIGN_OR_RETURN(pngs.contact_sheet, EncodePng(renders.contact_sheet));
  return pngs;
}

}  // namespace posedb::render
