#pragma once

#include <functional>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/result.h"
#include "jobs/result_codec.h"

// A model's computation options: from query parameters in, canonical JSON out (stored with the
// model, part of its de-duplication key), and back.
namespace posedb::api {

// Looks a query parameter up; nullopt when absent.
using ParamLookup = std::function<std::optional<std::string>(const std::string& name)>;

// unit, format, density (kg/m^3), normal_tol_deg, min_tilt_deg, min_probability, max_poses,
// family_tilt_deg, and for CAD files deflection_mm, angle_deg, solid (K, 1-based) or solids=all.
// kInvalidArgument with the parameter's name as reason; kUnsupportedFormat "unsupported_format" for
// a format posedb does not read.
core::Result<jobs::ModelOptions> ModelOptionsFromParams(const ParamLookup& lookup);

// Canonical: fixed key order and number formatting, so equal options give equal text.
std::string ModelOptionsJson(const jobs::ModelOptions& options);
core::Result<jobs::ModelOptions> ModelOptionsFromJson(const std::string& json);

// The ResultCodec the jobs write with (pose JSON as `posedb poses --json`).
class JsonResultCodec final : public jobs::ResultCodec {
 public:
  core::Result<jobs::ModelOptions> DecodeModelOptions(const std::string& json) const override;
  std::string EncodeSummary(const geometry::PartAnalysis& analysis,
                            const geometry::PartOptions& options) const override;
  std::string EncodePose(const geometry::Pose& pose) const override;
  core::Result<physics::DropParams> DecodeDropParams(const std::string& json) const override;
  std::string EncodeDropResult(const physics::DropResult& result, const std::string& id,
                               const std::string& model_id) const override;
};

}  // namespace posedb::api
