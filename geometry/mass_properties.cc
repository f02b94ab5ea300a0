#include "geometry/mass_properties.h"

#include <Eigen/Geometry>
#include <cmath>

namespace posedb::geometry {
namespace {

using Eigen::Vector3d;

// Eberly, "Polyhedral Mass Properties (Revisited)", 2002: per-axis subexpressions of the
// triangle integrals of x, x^2, x^3 and the mixed terms.
struct AxisTerms {
  double f1, f2, f3, g0, g1, g2;
};

AxisTerms Subexpressions(double w0, double w1, double w2) {
  const double temp0 = w0 + w1;
  const double f1 = temp0 + w2;
  const double temp1 = w0 * w0;
  const double temp2 = temp1 + w1 * temp0;
  const double f2 = temp2 + w2 * f1;
  const double f3 = w0 * temp1 + w1 * temp2 + w2 * f2;
  return {f1, f2, f3, f2 + w0 * (f1 + w0), f2 + w1 * (f1 + w1), f2 + w2 * (f1 + w2)};
}

}  // namespace

std::string_view MassSourceName(MassSource source) {
  switch (source) {
    case MassSource::kMesh:
      return "mesh";
    case MassSource::kHull:
      return "hull";
    case MassSource::kBrep:
      return "brep";
  }
  return "mesh";
}

core::Result<MassProperties> SolidMassProperties(const TriangleMesh& mesh,
                                                 double density_kg_per_m3) {
  if (!(density_kg_per_m3 > 0) || !std::isfinite(density_kg_per_m3)) {
    return core::InvalidArgumentError("density", "density must be a positive number");
  }
  if (mesh.vertices.empty() || mesh.triangles.empty()) {
    return core::InvalidContentError("zero_volume", "the mesh has no triangles");
  }
  // Integrate about the vertex mean: large coordinates would otherwise cancel catastrophically.
  Vector3d origin = Vector3d::Zero();
  for (const Vector3d& p : mesh.vertices) origin += p;
  origin /= static_cast<double>(mesh.vertices.size());
  Vector3d lo = mesh.vertices[0], hi = mesh.vertices[0];
  for (const Vector3d& p : mesh.vertices) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double diagonal = (hi - lo).norm();

  // integral[0] = V, [1..3] = x, y, z, [4..6] = x^2, y^2, z^2, [7..9] = xy, yz, zx.
  double integral[10] = {};
  for (const Triangle& t : mesh.triangles) {
    const Vector3d p0 = mesh.vertices[t[0]] - origin;
    const Vector3d p1 = mesh.vertices[t[1]] - origin;
    const Vector3d p2 = mesh.vertices[t[2]] - origin;
    const Vector3d d = (p1 - p0).cross(p2 - p0);
    const AxisTerms x = Subexpressions(p0.x(), p1.x(), p2.x());
    const AxisTerms y = Subexpressions(p0.y(), p1.y(), p2.y());
    const AxisTerms z = Subexpressions(p0.z(), p1.z(), p2.z());
    integral[0] += d.x() * x.f1;
    integral[1] += d.x() * x.f2;
    integral[2] += d.y() * y.f2;
    integral[3] += d.z() * z.f2;
    integral[4] += d.x() * x.f3;
    integral[5] += d.y() * y.f3;
    integral[6] += d.z() * z.f3;
    integral[7] += d.x() * (p0.y() * x.g0 + p1.y() * x.g1 + p2.y() * x.g2);
    integral[8] += d.y() * (p0.z() * y.g0 + p1.z() * y.g1 + p2.z() * y.g2);
    integral[9] += d.z() * (p0.x() * z.g0 + p1.x() * z.g1 + p2.x() * z.g2);
  }
  integral[0] /= 6;
  for (int i = 1; i <= 3; ++i) integral[i] /= 24;
  for (int i = 4; i <= 6; ++i) integral[i] /= 60;
  for (int i = 7; i <= 9; ++i) integral[i] /= 120;

  const double volume = integral[0];
  const double round_off = 1e-12 * diagonal * diagonal * diagonal;
  if (volume < -round_off) {
    return core::FailedPreconditionError(
        kReasonInsideOut, "the mesh encloses a negative volume: its normals point inwards");
  }
  if (volume <= round_off) {
    return core::InvalidContentError("zero_volume", "the mesh encloses no volume");
  }

  const Vector3d c(integral[1] / volume, integral[2] / volume, integral[3] / volume);
  Eigen::Matrix3d inertia;
  inertia(0, 0) = integral[5] + integral[6] - volume * (c.y() * c.y() + c.z() * c.z());
  inertia(1, 1) = integral[4] + integral[6] - volume * (c.z() * c.z() + c.x() * c.x());
  inertia(2, 2) = integral[4] + integral[5] - volume * (c.x() * c.x() + c.y() * c.y());
  inertia(0, 1) = inertia(1, 0) = -(integral[7] - volume * c.x() * c.y());
  inertia(1, 2) = inertia(2, 1) = -(integral[8] - volume * c.y() * c.z());
  inertia(0, 2) = inertia(2, 0) = -(integral[9] - volume * c.z() * c.x());

  const double density_kg_per_mm3 = density_kg_per_m3 * 1e-9;
  MassProperties mass;
  mass.source = MassSource::kMesh;
  mass.volume_mm3 = volume;
  mass.mass_kg = volume * density_kg_per_mm3;
  mass.center_of_mass_mm = c + origin;
  mass.inertia_kg_mm2 = inertia * density_kg_per_mm3;
  return mass;
}

}  // namespace posedb::geometry
