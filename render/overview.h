#pragma once

#include <span>
#include <string>
#include <vector>

#include "core/result.h"
#include "geometry/convex_hull.h"
#include "geometry/mesh.h"
#include "geometry/stable_poses.h"
#include "render/image.h"
#include "render/renderer.h"

// The overview picture for people: the part in its model frame, seen from above and from
// below in a 3/4 perspective, each pose's support face coloured (after the paper's Fig. 1c and
// 1d), with a legend of pose colours and probabilities.
namespace posedb::render {

// The colour of pose `index` in every picture (overview, contact sheet). Thread-safe.
Rgb PoseColor(int index);

struct OverviewOptions {
  int view_px = 480;  // side of each of the two square views
  // A mesh or hull triangle belongs to a pose's support face when its normal lies within this
  // angle of the pose's support normal (or of a family member's) ...
  double support_angle_deg = 5;
  // ... and its corners lie within this fraction of the part's bounding radius of the support
  // plane (the hull's tangent plane with that normal).
  double support_distance = 0.002;
};

// What the overview says about each pose: its colour and its legend line. The default, for
// the poses job, is PoseColor and the quasi-static probability; the drop test's landing map
// (render/landing_map.h) colours by measured frequency instead.
struct OverviewStyle {
  std::vector<Rgb> colors;          // colors[i] for poses[i]
  std::vector<std::string> labels;  // labels[i] for poses[i]
  std::string title;                // drawn above the views when not empty
  std::string footnote;             // drawn under the legend when not empty
};
// PoseColor(pose.index) and "pose i  p %".
OverviewStyle PoseProbabilityStyle(std::span<const geometry::Pose> poses);

// One colour per triangle of `mesh_M`: colors[i] on the support face of the first pose
// poses[i] it belongs to (see OverviewOptions), a light gray elsewhere. `hull_M` is the mesh's
// convex hull; `colors` has one entry per pose. Thread-safe.
std::vector<Rgb> SupportFaceColors(const geometry::TriangleMesh& mesh_M,
                                   const geometry::ConvexHull& hull_M,
                                   std::span<const geometry::Pose> poses,
                                   std::span<const Rgb> colors, const OverviewOptions& options);
// With PoseColor(pose.index).
std::vector<Rgb> SupportFaceColors(const geometry::TriangleMesh& mesh_M,
                                   const geometry::ConvexHull& hull_M,
                                   std::span<const geometry::Pose> poses,
                                   const OverviewOptions& options);

// The overview of `colored_mesh` (uploaded with SupportFaceColors), with each pose's support
// polygon on the hull drawn translucent in its colour (so faces that span a concavity show
// too), and the legend of `style`. Width 2 * view_px. kInvalidArgument "bad_size" for view_px
// outside [64, 4096], "bad_style" when style's colours or labels do not match the poses;
// errors of Renderer::Draw. Thread-safety: the renderer's (renderer.h).
core::Result<RgbImage> Overview(Renderer& renderer, const MeshHandle& colored_mesh,
                                const geometry::ConvexHull& hull_M,
                                std::span<const geometry::Pose> poses, const OverviewStyle& style,
                                const OverviewOptions& options);
// With PoseProbabilityStyle(poses).
core::Result<RgbImage> Overview(Renderer& renderer, const MeshHandle& colored_mesh,
                                const geometry::ConvexHull& hull_M,
                                std::span<const geometry::Pose> poses,
                                const OverviewOptions& options);

}  // namespace posedb::render
