#pragma once

#include <string_view>

#include <Eigen/Core>

#include "core/result.h"
#include "geometry/mesh.h"

// Mass properties of a homogeneous solid bounded by a closed triangle mesh.
namespace posedb::geometry {

// The reason of SolidMassProperties' error for a mesh whose normals point inwards.
inline constexpr char kReasonInsideOut[] = "inside_out";

// Steel, the DESIGN default: 7.85 g/cm^3.
inline constexpr double kDefaultDensityKgPerM3 = 7850.0;

// Where the mass properties came from: the closed mesh itself, its convex hull when the mesh
// does not bound a solid, or a CAD file's exact B-rep (geometry/step_io.h).
enum class MassSource { kMesh, kHull, kBrep };
std::string_view MassSourceName(MassSource source);

struct MassProperties {
  MassSource source = MassSource::kMesh;
  double volume_mm3 = 0;
  double mass_kg = 0;
  Eigen::Vector3d center_of_mass_mm = Eigen::Vector3d::Zero();  // p_M
  // Inertia tensor about the centre of mass, model-frame axes, kg mm^2.
  Eigen::Matrix3d inertia_kg_mm2 = Eigen::Matrix3d::Zero();
};

// Exact polyhedral integration over the triangles (divergence theorem; Mirtich 1996, "Fast and
// accurate computation of polyhedral mass properties", in Eberly's form). The mesh must be
// closed and consistently oriented with outward normals; a negative total volume is reported
// as kFailedPrecondition kReasonInsideOut so callers can flip and retry. kInvalidContent
// "zero_volume" when the volume is not positive beyond round-off. Thread-safe.
core::Result<MassProperties> SolidMassProperties(const TriangleMesh& mesh,
                                                 double density_kg_per_m3);

}  // namespace posedb::geometry
