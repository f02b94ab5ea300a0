#include "jobs/job_renders.h"

#include <memory>
#include <utility>

#include "core/sha256.h"

namespace posedb::jobs {

storage::RenderRecord RenderRecordOf(const std::string& model_id, int pose_index, std::string kind,
                                     std::string png, const render::RenderInfo& info) {
  storage::RenderRecord record;
  record.model_id = model_id;
  record.pose_index = pose_index;
  record.kind = std::move(kind);
  record.sha256 = core::Sha256Hex(png);
  record.png = std::move(png);
  record.width = info.width_px;
  record.height = info.height_px;
  record.px_per_mm = info.px_per_mm;
  record.origin_u = info.origin_px.x();
  record.origin_v = info.origin_px.y();
  return record;
}

core::Result<render::Renderer*> ThreadRenderer() {
  thread_local std::unique_ptr<render::Renderer> renderer;
  if (!renderer) {
    POSEDB_ASSIGN_OR_RETURN(renderer, render::CreateOsMesaRenderer());
  }
  return renderer.get();
}

}  // namespace posedb::jobs
