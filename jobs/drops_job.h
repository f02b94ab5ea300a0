#pragma once

#include "jobs/job_context.h"
#include "jobs/mesh_parse_sandbox.h"
#include "jobs/result_codec.h"
#include "physics/drop_simulation.h"
#include "render/landing_map.h"

// The drop job: rebuild the part from its stored upload exactly as the poses job did, drop it
// params.drops times in Bullet, classify the landings against the stored poses, draw the
// landing map, and write the run in one transaction (docs/DESIGN.md section 2 step 11, section 7).
namespace posedb::jobs {

struct DropsJobOptions {
  SandboxOptions sandbox;  // kForkExec from the multi-threaded server
  // Simulation threads per job (the result does not depend on it, physics/drop_simulation.h).
  int threads = 1;
  render::LandingMapOptions landing;
  physics::SimulationSettings simulation;
};

// The render kind under which a drop run's landing map is stored (pose_index -1 of its model).
std::string LandingRenderKind(const std::string& drop_id);

// Runs one drop job to completion through `context`. kFailedPrecondition "model_not_ready"
// when the model has no poses (yet), "poses_changed" when the rebuilt analysis no longer
// gives the stored pose list; otherwise errors of the sandbox, the analysis, the simulation
// (kCancelled when canceled) and the renderer. Thread-safe, like RunPosesJob.
core::Status RunDropsJob(JobContext& context, const ResultCodec& codec,
                         const DropsJobOptions& options);

}  // namespace posedb::jobs
