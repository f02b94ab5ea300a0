#pragma once

#include <string>

#include "jobs/job_context.h"
#include "jobs/mesh_parse_sandbox.h"
#include "jobs/result_codec.h"
#include "physics/landing_estimate.h"
#include "render/part_renders.h"

// The poses job: parse the stored upload in a sandbox, analyse it, render every pose, and
// write it all in one transaction (docs/DESIGN.md section 2 steps 1-10, section 7).
namespace posedb::jobs {

struct PosesJobOptions {
  SandboxOptions sandbox;  // kForkExec from the multi-threaded server
  render::PartRenderOptions render;
  // The landing estimate's budget and threads (the model's options give the protocol).
  physics::EstimateOptions estimate;
};

// Runs one poses job to completion through `context`. Errors decide retry or failure (see
// worker_pool.h). Thread-safe: each worker thread draws with an offscreen renderer of its own,
// created on its first job and kept for the next.
core::Status RunPosesJob(JobContext& context, const ResultCodec& codec,
                         const PosesJobOptions& options);

}  // namespace posedb::jobs
