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

// From now on a thread that ends leaves its renderer to the process's exit instead of
// destroying it. For a process about to exit: destroying an OSMesa context took 1 to 3.6 s on
// a loaded 2-core machine (the lifecycle lock serialises them), none of it interruptible.
// Thread-safe.
void LeaveRenderersToExit();

}  // namespace posedb::jobs
