#include "jobs/part_steps.h"

#include <utility>

namespace posedb::jobs {

core::Result<geometry::PartAnalysis> LoadAndAnalyze(JobContext& context, std::string_view original,
                                                    const ModelOptions& model_options,
                                                    const SandboxOptions& sandbox_options,
                                                    double load_fraction,
                                                    double analysis_fraction) {
  StoppableStep load_step(context, load_fraction);
  SandboxOptions sandbox = sandbox_options;
  sandbox.cancelled = load_step.Cancelled();
  POSEDB_ASSIGN_OR_RETURN(geometry::LoadedMesh loaded, load_step.Finish(LoadMeshIsolated(
                                                           original, model_options.load, sandbox)));
  POSEDB_RETURN_IF_ERROR(context.Progress(analysis_fraction));
  StoppableStep analysis_step(context, analysis_fraction);
  geometry::PartOptions part_options = model_options.part;
  part_options.cancelled = analysis_step.Cancelled();
  return analysis_step.Finish(geometry::AnalyzePart(std::move(loaded), part_options));
}

core::Result<std::optional<physics::LandingEstimate>> EstimateLanding(
    JobContext& context, geometry::PartAnalysis& analysis, const ModelOptions& model_options,
    const physics::EstimateOptions& estimate_options, double fraction) {
  if (model_options.probability.method != physics::ProbabilityMethod::kDrop) {
    return std::optional<physics::LandingEstimate>();
  }
  POSEDB_RETURN_IF_ERROR(context.Progress(fraction));
  StoppableStep step(context, fraction);
  physics::EstimateOptions options = estimate_options;
  options.cancelled = step.Cancelled();
  core::Result<physics::LandingEstimate> landed = step.Finish(
      physics::EstimateLandingFrequencies(analysis.hull, analysis.mass, analysis.poses.poses,
                                          model_options.probability.protocol, options));
  // A part no drop of which came to rest in a computed pose (within the budget) keeps its
  // quasi-static probabilities, with a warning, rather than failing the model.
  if (!landed.ok() && landed.status().reason() == "no_landings") {
    analysis.warnings.push_back("landing estimate: " + landed.status().message() +
                                "; probabilities are quasi-static");
    return std::optional<physics::LandingEstimate>();
  }
  POSEDB_ASSIGN_OR_RETURN(physics::LandingEstimate estimate, std::move(landed));
  physics::ApplyLandingEstimate(estimate, analysis.poses.poses);
  return std::optional<physics::LandingEstimate>(std::move(estimate));
}

}  // namespace posedb::jobs
