#pragma once

#include <optional>
#include <string_view>

#include "core/result.h"
#include "geometry/part_analysis.h"
#include "jobs/job_context.h"
#include "jobs/mesh_parse_sandbox.h"
#include "jobs/result_codec.h"
#include "physics/landing_estimate.h"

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

// The landing estimate of the analysed part under the model's protocol
// (physics/landing_estimate.h), written into its poses (which it re-sorts); nullopt, and the
// quasi-static poses untouched, where the model asks for quasi-static probabilities. Reports
// `fraction` while it runs. Errors of EstimateLandingFrequencies, or the job's stop status.
core::Result<std::optional<physics::LandingEstimate>> EstimateLanding(
    JobContext& context, geometry::PartAnalysis& analysis, const ModelOptions& model_options,
    const physics::EstimateOptions& estimate_options, double fraction);

}  // namespace posedb::jobs
