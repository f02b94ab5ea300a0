#pragma once

#include <string>

#include "core/result.h"
#include "render/renderer.h"
#include "render/top_view.h"
#include "storage/records.h"

// What the job handlers share to draw and store pictures. Internal to jobs/.
namespace posedb::jobs {

// A PNG as a renders row, with its hash (the ETag) and its scale metadata.
storage::RenderRecord RenderRecordOf(const std::string& model_id, int pose_index, std::string kind,
                                     std::string png, const render::RenderInfo& info);

// The offscreen renderer of this worker thread: a GL context belongs to the thread that made
// it (render/renderer.h), and making one costs a few milliseconds, so it is kept for the next
// job.
core::Result<render::Renderer*> ThreadRenderer();

}  // namespace posedb::jobs
