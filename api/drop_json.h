#pragma once

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "core/result.h"
#include "physics/drop_simulation.h"
#include "physics/drop_statistics.h"

// JSON and CSV codecs of drop tests (docs/DESIGN.md section 5, "A drop result"): one field naming
// for the CLI's --json, the jobs and the HTTP API.
namespace posedb::api {

// {"drops", "height_mm", "restitution", "friction", "seed", "max_spin_rad_s",
// "match_tol_deg", "cluster_deg"}.
nlohmann::json DropParamsJson(const physics::DropParams& params);

// Parameters from a request body: every field optional (defaults of physics::DropParams),
// validated with physics::ValidateDropParams. kInvalidArgument with the field's name as
// reason for a wrong type or range, "unknown_field" for a field not listed above, "body" when
// the document is not an object. Thread-safe.
core::Result<physics::DropParams> DropParamsFromJson(const nlohmann::json& body);

// The drop result: {"id", "model_id" (null when empty), "params", "drops",
// "poses": [{"pose_index", "normal", "count", "frequency", "ci95": [lo, hi], "probability"}],
// "unmatched": [{"normal", "count", "frequency", "ci95", "spread_deg"}], "type_i", "type_ii",
// "tv_distance", "seconds"}, plus "at_rest", "not_at_rest", "moving", "rolling", "wobbling",
// "poses_computed", "poses_seen", "mean_simulated_s", "mean_steps". Normals are model-frame
// unit vectors (the direction that points down at rest).
nlohmann::json DropResultJson(const physics::DropResult& result, std::string_view id = {},
                              std::string_view model_id = {});

// The per-pose table as CSV (the paper's export), RFC 4180, "\r\n" line ends. Header:
// kind,pose_index,normal_x,normal_y,normal_z,count,frequency,ci95_lo,ci95_hi,probability
// then one "pose" row per computed pose, in result order, and one "unmatched" row per
// unmatched cluster (empty pose_index, probability 0). Numbers with 6 significant digits.
std::string DropResultCsv(const physics::DropResult& result);
// The same table from a stored result document (DropResultJson's shape). Thread-safe.
std::string DropResultCsv(const nlohmann::json& result);

}  // namespace posedb::api
