#pragma once

#include <nlohmann/json.hpp>

#include "storage/records.h"

// A camera as the API shows it (docs/DESIGN.md section 5): its calibration as
// matching/calibration_json.h writes it, with the resource's id, name, background, times and
// links around it.
namespace posedb::api {

// A stored camera: {"id", "name", calibration fields..., "background", "created_at",
// "updated_at", "links"}. `background` is null or {"width", "height"}. Thread-safe.
nlohmann::ordered_json CameraJson(const storage::CameraRecord& camera,
                                  const nlohmann::ordered_json& background);

}  // namespace posedb::api
