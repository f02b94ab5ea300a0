#pragma once

#include <string>

#include "core/result.h"
#include "geometry/mesh_io.h"
#include "geometry/part_analysis.h"
#include "physics/drop_simulation.h"
#include "physics/drop_statistics.h"
#include "physics/landing_estimate.h"

// How jobs write their results down and read their parameters: the API's JSON codecs, handed
// in by the server, so that jobs/ needs no JSON library and both speak the same field names
// (api/ owns the codecs, docs/DESIGN.md section 4).
namespace posedb::jobs {

struct ModelOptions {
  geometry::LoadOptions load;
  geometry::PartOptions part;
  // How `probability` is computed: the landing estimate under a protocol, or quasi-static.
  physics::ProbabilityOptions probability;
};

class ResultCodec {
 public:
  virtual ~ResultCodec() = default;
  // A model's stored options (unit, format, density, pose options).
  virtual core::Result<ModelOptions> DecodeModelOptions(const std::string& json) const = 0;
  // The analysis without its poses: mesh report, hull, mass, equilibria, warnings, and the
  // landing estimate's figures (null for quasi-static probabilities).
  virtual std::string EncodeSummary(const geometry::PartAnalysis& analysis,
                                    const geometry::PartOptions& options,
                                    const physics::LandingEstimate* estimate) const = 0;
  // One pose as the CLI prints it.
  virtual std::string EncodePose(const geometry::Pose& pose) const = 0;
  // A drop job's parameters (its params_json), as validated when it was queued.
  virtual core::Result<physics::DropParams> DecodeDropParams(const std::string& json) const = 0;
  // The drop result document (docs/DESIGN.md section 5, "A drop result"), as `posedb drop --json`.
  virtual std::string EncodeDropResult(const physics::DropResult& result, const std::string& id,
                                       const std::string& model_id) const = 0;
};

}  // namespace posedb::jobs
