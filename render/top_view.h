#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/result.h"
#include "geometry/mesh.h"
#include "geometry/stable_poses.h"
#include "render/image.h"
#include "render/renderer.h"

// Orthographic top views of a part in its poses: what a camera straight above the table sees
// (docs/DESIGN.md section 3). These images are what matching compares against, so their geometry is
// exact: a pixel is part of the silhouette exactly when its centre is covered.
namespace posedb::render {

// How big the pictures are. Give a scale, a size, both, or neither:
//   px_per_mm only      the size follows: the largest pose plus the margin on each side;
//   width_px x height_px the scale follows: the largest pose fits inside the margins;
//   both                fixed; kInvalidArgument "does_not_fit" when the largest pose does not;
//   neither             the scale that makes the longer image side `fit_px`.
// Every pose of a part gets the same scale and the same image size.
struct TopViewOptions {
  double px_per_mm = 0;  // 0: chosen
  int width_px = 0;      // 0 (with height_px 0): chosen
  int height_px = 0;
  int margin_px = 8;
  int fit_px = 512;
};

// Scale and placement of one picture (docs/DESIGN.md section 3): rest-frame point (x, y) lies at
// the continuous pixel position (u0 + x * px_per_mm, v0 - y * px_per_mm), the image's top-left
// corner being (0, 0) and pixel centres at half-integers. The rest-frame origin (below the COM)
// is at origin_px. Image +x is rest +x, image +y (down) is rest -y: never mirrored.
struct RenderInfo {
  int width_px = 0;
  int height_px = 0;
  double px_per_mm = 0;
  Eigen::Vector2d origin_px = Eigen::Vector2d::Zero();  // (u0, v0)
};

// The continuous pixel position of rest-frame point p_R (its z is ignored).
Eigen::Vector2d PixelOf(const RenderInfo& info, const Eigen::Vector3d& p_R);

// One RenderInfo per pose, in the order of `poses`: one scale and size for all, each pose's
// projected hull (pose.X_RM * hull_M) centred in its picture. kInvalidArgument "no_poses" for
// an empty hull or pose list, "bad_scale" for a scale that is not positive and finite,
// "bad_size" for a size given on one side only, a negative margin, or a side outside
// [2 * margin + 1, kMaxImageSide] (also when the scale asks for one), "does_not_fit" (above).
// Thread-safe.
core::Result<std::vector<RenderInfo>> PlanTopViews(std::span<const Eigen::Vector3d> hull_M,
                                                   std::span<const geometry::Pose> poses,
                                                   const TopViewOptions& options);

// The orthographic camera of `info`, looking down -z of the rest frame, with depth 0 at
// z = z_max_mm and 1 at z = z_min_mm.
Camera TopViewCamera(const RenderInfo& info, double z_min_mm, double z_max_mm);
// The same camera turned over (half a turn about the image's x axis), looking up +z from below
// the table: depth 0 at z = z_min_mm; its rows are the top view's upside down (row j is row
// height_px - 1 - j) and its columns the same.
Camera BottomViewCamera(const RenderInfo& info, double z_min_mm, double z_max_mm);

// The three pictures of one pose, all from one exact (not antialiased) draw.
struct TopView {
  RenderInfo info;
  // Lambert plus ambient, white part, light from above (tilted a little toward the image's
  // top-left, so slopes read): 8-bit gray on black; zero exactly where `mask` is zero.
  GrayImage shaded;
  // 255 where the part covers the pixel centre, else 0.
  GrayImage mask;
  // Height of the visible surface above the table (rest-frame z) in units of 0.01 mm, rounded:
  // 0 where `mask` is 0, at least 1 where it is 255, clamped at 65535 (655.35 mm).
  HeightImage height;
  // Height of the part's lowest surface in each pixel's column, as seen from below the table, in
  // the same units: 0 where `mask` is 0 and where the part stands on the table or the view from
  // below misses the pixel centre, at most `height` (a nut on its side: 0 along the face it
  // lies on, rising to half its width under its widest edge). With `height`, the column of
  // material a camera off to the side sees (vision/projection.h).
  HeightImage bottom;
  // The largest gap in each pixel's column of material, the same units: the column is
  // [bottom, gap_low] U [gap_high, height] (a standing wall with windows, a bridge over a slot:
  // the camera off to the side sees the table through the gap). Both 0 where the column has no
  // gap (and where `mask` is 0). Empty until AddColumnGaps fills them.
  HeightImage gap_low;
  HeightImage gap_high;
};

// Draws `mesh` (uploaded to `renderer`) moved into the rest frame by X_RM, from above and (for
// `bottom`) from below. Errors as Renderer::Draw. Thread-safety: the renderer's (renderer.h).
core::Result<TopView> RenderTopView(Renderer& renderer, const MeshHandle& mesh,
                                    const Eigen::Isometry3d& X_RM, const RenderInfo& info);

// Fills view->gap_low and gap_high from `mesh_M` moved into the rest frame by X_RM: at each
// pixel centre the mask covers, the vertical line's crossings with the triangles, sorted by
// height, pair up into the column's intervals of material (a face turned down enters it, one
// turned up leaves it: exact for a closed, outward mesh), and the widest gap between two of
// them inside [bottom, height] is kept; gaps under 0.05 mm are none (the codes' rounding).
// Deterministic. Thread-safe.
void AddColumnGaps(const geometry::TriangleMesh& mesh_M, const Eigen::Isometry3d& X_RM,
                   TopView* view);

}  // namespace posedb::render
