#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <nlohmann/json.hpp>

#include "vision/matcher.h"
#include "vision/pose_index.h"

// Match results and pose indexes as JSON (docs/DESIGN.md section 5 shapes), shared by
// POST /v1/match and `posedb match --json`.
namespace posedb::api {

// {"camera_id", "frame": {"width", "height"}, "polarity", "parts": [{"model_id", "pose_index",
// "x_mm", "y_mm", "theta_deg", "symmetry_order", "silhouette_order", "T_world", "score",
// "margin", "ambiguous", "ambiguous_with", "alternatives", "bbox_px", "area_mm2", "scale",
// "centroid_px"(, "outline_px")}], "unmatched": [...], "timing_ms": {...}}. `timing_ms` is the
// matcher's stages plus `extra_ms` (decode, wait, ...), in that order, and "total". Part i gets
// "outline_px" [[u, v], ...] (frame pixels, vision/outline.h) when outlines_px has an i-th
// entry that is not empty.
nlohmann::ordered_json MatchResultJson(
    const std::string& camera_id, const vision::MatchResult& result,
    const std::vector<std::pair<std::string, double>>& extra_ms, double total_ms,
    const std::vector<std::vector<Eigen::Vector2d>>& outlines_px = {});

// A model's pose index: per pose its silhouette facts and which poses it can be told from.
nlohmann::ordered_json ModelIndexJson(const vision::ModelIndex& index);

}  // namespace posedb::api
