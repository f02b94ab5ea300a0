#pragma once

#include <nlohmann/json.hpp>

#include "core/result.h"
#include "storage/records.h"
#include "vision/camera.h"

// Camera calibrations as JSON, the form a camera record stores (storage::CameraRecord::
// calibration_json) and the API shows and takes (docs/DESIGN.md section 5): {"mm_per_px",
// "origin_px": [u, v]} or {"homography": [[3x3]]} (image pixel to table mm) or {"points":
// [{"px": [u, v], "mm": [x, y]}, ...]} (a homography is fitted) or {"X_CT": [[4x4]]} (a
// perspective camera: the table frame in OpenCV's camera frame, mm; needs intrinsics), plus
// optional "intrinsics" {"fx", "fy", "cx", "cy"} (OpenCV's camera matrix), "distortion" [k1, k2,
// p1, p2(, k3(, k4, k5, k6))], "height_mm", "T_cam_table" [[4x4]] and "polarity" ("auto",
// "dark_on_light", "light_on_dark"). A calibration shows besides: "mapping" ("scale",
// "homography", "perspective"), "camera_model" (what a perspective camera's pose implies, else
// null) and "calibration_report" {"intrinsics", "table"} (how the lens and the table mapping
// were measured, each null when given by hand). It lives below api/ because the match service
// reads stored cameras with it; api/camera_json.h adds the HTTP resource around it. Shared by
// the API, the match service and `posedb match`.
namespace posedb::matching {

struct ParsedCalibration {
  vision::CameraCalibration calibration;
  nlohmann::ordered_json fit;  // {"rms_mm", "max_mm", "points"} when fitted from points; else null
  nlohmann::ordered_json report;  // the body's "calibration_report" (an object), else null
};

// kInvalidArgument naming the field for a body that is not a calibration (and every error of
// vision::ValidateCalibration); "mapping" when the body's (read-only) mapping names another
// kind than its fields give. Thread-safe.
core::Result<ParsedCalibration> CalibrationFromJson(const nlohmann::ordered_json& body);

// The calibration's fields (what calibration_json stores, and what a camera shows), with
// `report` as "calibration_report" (null: {"intrinsics": null, "table": null}). Thread-safe.
nlohmann::ordered_json CalibrationJson(const vision::CameraCalibration& calibration,
                                       const nlohmann::ordered_json& report = nullptr);

// The parts of `report` (measured for `before`) that still describe `after`: "intrinsics" while
// the intrinsics and distortion are the same; "table" while the table mapping is the same,
// marked "stale": true when the lens changed under it. Always {"intrinsics", "table"}.
// Thread-safe.
nlohmann::ordered_json KeptReport(const vision::CameraCalibration& before,
                                  const nlohmann::ordered_json& report,
                                  const vision::CameraCalibration& after);

// The calibration stored in a camera record. kDataLoss "bad_calibration" when unreadable.
// Thread-safe.
core::Result<vision::CameraCalibration> CalibrationOf(const storage::CameraRecord& camera);
// The same with its stored calibration report.
core::Result<ParsedCalibration> ParsedCalibrationOf(const storage::CameraRecord& camera);

}  // namespace posedb::matching
