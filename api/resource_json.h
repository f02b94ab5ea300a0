#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "storage/records.h"

// The API's views of stored records (docs/DESIGN.md section 5 shapes): models, jobs, poses, with
// links to their sub-resources.
namespace posedb::api {

// "2026-12-12T15:30:00.123Z"; null for 0.
nlohmann::ordered_json TimeJson(storage::TimestampMs ms);

nlohmann::ordered_json ModelJson(const storage::ModelRecord& model);
nlohmann::ordered_json JobJson(const storage::JobRecord& job);
// The pose as `posedb poses --json` prints it, plus id, model_id, images (links) and render
// (the scale of its images) when they exist.
nlohmann::ordered_json PoseApiJson(const storage::PoseRecord& pose,
                                   const std::vector<storage::RenderRecord>& renders);

}  // namespace posedb::api
