#pragma once

#include <string_view>

#include "core/result.h"
#include "geometry/part_analysis.h"
#include "jobs/job_context.h"
#include "jobs/mesh_parse_sandbox.h"
#include "jobs/result_codec.h"

// The steps the poses and drops jobs share: parse the stored upload in the sandbox, then
// analyse the part, each a StoppableStep (a cancel, a drain or a lost lease stops it within
// one poll).
namespace posedb::jobs {

// `load_fraction` and `analysis_fraction` are the progress each step reports while it runs.
// Errors of LoadMeshIsolated and AnalyzePart, or the job's own stop status.
core::Result<geometry::PartAnalysis> LoadAndAnalyze(JobContext& context, std::string_view original,
                                                    const ModelOptions& model_options,
                                                    const SandboxOptions& sandbox_options,
                                                    double load_fraction, double analysis_fraction);

}  // namespace posedb::jobs
