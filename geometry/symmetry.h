#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

// Symmetry classes of poses (docs/ALGORITHMS.md section 5). Internal to geometry/.
namespace posedb::geometry {

// Two poses are equivalent when a rotation about the table normal maps the hull points at
// rest in one pose onto those in the other, within `tol_mm` (then a rotation of the part maps
// one pose onto the other). Returns one class id per pose, 0, 1, ... in order of first
// appearance.
std::vector<int> SymmetryClasses(const std::vector<Eigen::Isometry3d>& X_RM,
                                 std::span<const Eigen::Vector3d> hull_M, double tol_mm);

}  // namespace posedb::geometry
