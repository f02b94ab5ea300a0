#include "jobs/job_renders.h"

#include <atomic>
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

namespace {

std::atomic<bool> g_leave_renderers{false};

// A thread's renderer, destroyed when the thread ends unless LeaveRenderersToExit() ran.
struct ThreadRendererSlot {
  ~ThreadRendererSlot() {
    if (g_leave_renderers.load()) (void)renderer.release();
  }
  std::unique_ptr<render::Renderer> renderer;
};

}  // namespace

core::Result<render::Renderer*> ThreadRenderer() {
  thread_local ThreadRendererSlot slot;
  if (!slot.renderer) {
    POSEDB_ASSIGN_OR_RETURN(slot.renderer, render::CreateOsMesaRenderer());
  }
  return slot.renderer.get();
}

void LeaveRenderersToExit() { g_leave_renderers.store(true); }

}  // namespace posedb::jobs
