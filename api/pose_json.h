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
// A CAD file's B-rep facts (mesh.brep): file unit, solids, faces by surface type, tessellation.
nlohmann::ordered_json BrepJson(const geometry::BrepReport& brep);
// The CAD stages' milliseconds (cad_read, brep_mass, tessellate) added to a timing_ms object,
// when the part came from a CAD file.
void AddCadTimings(const geometry::PartAnalysis& analysis, nlohmann::ordered_json& timing_ms);
// One entry of "poses": index, normal, transform, probability, stability measures, support
// polygon, family.
nlohmann::ordered_json PoseJson(const geometry::Pose& pose);
nlohmann::ordered_json PoseOptionsJson(const geometry::PartOptions& options);

// {"mesh", "hull", "mass", "equilibria", "poses", "options", "warnings"}; callers add
// "timing_ms". From a CAD file, mesh.brep holds BrepJson and mass.mesh the tessellation's own
// volume and centre of mass with their errors against the exact (B-rep) values.
nlohmann::ordered_json PartAnalysisJson(const geometry::PartAnalysis& analysis,
                                        const geometry::PartOptions& options);

}  // namespace posedb::api
