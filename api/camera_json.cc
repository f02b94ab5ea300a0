#include "api/camera_json.h"

#include <string>

#include "api/resource_json.h"
#include "matching/calibration_json.h"

namespace posedb::api {
namespace {

using Json = nlohmann::ordered_json;

}  // namespace

Json CameraJson(const storage::CameraRecord& camera, const Json& background) {
  Json json = {{"id", camera.id}, {"name", camera.name}};
  // Shown as parsed, so that cameras stored before a field existed show it too.
  Json calibration;
  if (auto parsed = matching::ParsedCalibrationOf(camera); parsed.ok()) {
    calibration = matching::CalibrationJson(parsed->calibration, parsed->report);
  } else {
    try {
      calibration = Json::parse(camera.calibration_json);
    } catch (const nlohmann::json::exception&) {
      calibration = Json::object();
    }
  }
  for (const auto& [key, value] : calibration.items()) json[key] = value;
  json["background"] = background;
  json["created_at"] = TimeJson(camera.created_ms);
  json["updated_at"] = TimeJson(camera.updated_ms);
  const std::string self = "/v1/cameras/" + camera.id;
  json["links"] = {{"self", self},
                   {"calibrate", self + "/calibrate"},
                   {"calibrate_intrinsics", self + "/intrinsics/calibrate"},
                   {"background", self + "/background"},
                   {"match", "/v1/match?camera=" + camera.id}};
  return json;
}

}  // namespace posedb::api
