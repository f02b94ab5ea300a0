#pragma once

#include <span>

#include <Eigen/Core>
#include <Eigen/Geometry>

// The canonical rest frame of a pose (docs/DESIGN.md section 3, docs/ALGORITHMS.md section 5).
// Internal to geometry/.
namespace posedb::geometry {

// X_RM: the rigid motion that rests the part on its support normal `normal_M` (pointing down
// at rest) on the table z = 0, lowest hull point at z = 0, COM at x = y = 0, and the major
// principal axis of the projected hull (its 2D area moments) along +x. The sign of that axis:
// the side with the farther hull extent is +x; on a tie, the side whose extreme hull vertex has
// the lowest index in `tie_index`. When the projection is isotropic (moments within 1%), +x
// points from the COM to the farthest projected hull vertex (lowest `tie_index` on a tie).
// `hull_M` and `tie_index` have the same length; `size_mm` scales the tolerances.
Eigen::Isometry3d RestFrame(const Eigen::Vector3d& normal_M,
                            std::span<const Eigen::Vector3d> hull_M, std::span<const int> tie_index,
                            const Eigen::Vector3d& com_M, double size_mm);

}  // namespace posedb::geometry
