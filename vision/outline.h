#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/result.h"
#include "vision/camera.h"
#include "vision/pose_index.h"
#include "vision/projection.h"

// The outline a matched part shows in its frame (docs/DESIGN.md section 5, "outline_px"): a pose
// template placed on the table, projected through the real camera, as a closed polygon of frame
// pixels for drawing over the frame.
namespace posedb::vision {

struct OutlineOptions {
  double tolerance_px = 0.5;  // cv::approxPolyDP's epsilon, in frame pixels
  int max_points = 200;       // the tolerance grows until the polygon has at most this many
  // Through a camera centre: the silhouette is drawn from at most about this many template
  // samples (the cost: some tens of ns each), on cells coarser than half a pixel where needed.
  int max_samples = 20000;
  // The template's model's lattices (ModelIndex::lattices), so that a pose outlined frame after
  // frame builds its columns once; none: built for this outline alone.
  ColumnLatticeStore* lattices = nullptr;
};

// The outline of template `t` placed at `pose` (rest-frame origin on the table, mm; turned by
// pose.theta rad), in continuous frame pixels of `camera` (distorted, top-left corner (0, 0)),
// at most options.max_points points, the last not repeating the first. With the
// camera's centre known (CameraModel::CameraCentre_T), the silhouette of the template's height
// columns seen from that centre (vision/projection.h) on the table, else the footprint; either
// traced on the table at half the frame's pixel size there and mapped through the camera, so
// lens distortion bends it as it bends the part. Empty for an empty template or a placement the
// camera does not see (behind its horizon). kInternal "opencv" when OpenCV fails. Thread-safe.
core::Result<std::vector<Eigen::Vector2d>> ProjectedOutlinePx(const PoseTemplate& t,
                                                              const TablePose& pose,
                                                              const CameraModel& camera,
                                                              const OutlineOptions& options = {});

}  // namespace posedb::vision
