#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "geometry/mass_properties.h"
#include "geometry/mesh.h"
#include "geometry/part_analysis.h"
#include "geometry/stable_poses.h"

// JSON codecs of the geometry results: one field naming for the CLI's --json and the HTTP API
// (docs/DESIGN.md section 5, "Shapes that clients rely on").
namespace posedb::api {

nlohmann::ordered_json Vector3Json(const Eigen::Vector3d& v);
// 4 rows of 4 numbers, row-major: [[r00, r01, r02, tx], ..., [0, 0, 0, 1]].
nlohmann::ordered_json MatrixJson(const Eigen::Matrix4d& m);
nlohmann::ordered_json Matrix3Json(const Eigen::Matrix3d& m);

nlohmann::ordered_json MeshReportJson(const geometry::MeshReport& report);
nlohmann::ordered_json MassJson(const geometry::MassProperties& mass);
// One entry of "poses": index, normal, transform, probability, stability measures, support
// polygon, family.
nlohmann::ordered_json PoseJson(const geometry::Pose& pose);
nlohmann::ordered_json PoseOptionsJson(const geometry::PartOptions& options);

// {"mesh", "hull", "mass", "equilibria", "poses", "options", "warnings"}; callers add
// "timing_ms".
nlohmann::ordered_json PartAnalysisJson(const geometry::PartAnalysis& analysis,
                                        const geometry::PartOptions& options);

}  // namespace posedb::api
