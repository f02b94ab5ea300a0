#pragma once

#include <span>

#include "core/result.h"
#include "geometry/stable_poses.h"
#include "render/image.h"
#include "render/top_view.h"

// The contact sheet for people: every pose's shaded top view of one part in one picture, each
// with its index and probability written under it, and a scale bar.
namespace posedb::render {

struct ContactSheetOptions {
  // Longest side of a thumbnail; larger pictures are shrunk (all by one factor, so the poses
  // keep their relative sizes), smaller ones kept as they are.
  int cell_px = 256;
  int max_columns = 4;
};

// `views[i]` is the top view of `poses[i]`. kInvalidArgument "no_poses" when there are none or
// the counts differ, "bad_size" for cell_px outside [32, 4096] or max_columns < 1. Thread-safe.
core::Result<RgbImage> ContactSheet(std::span<const TopView> views,
                                    std::span<const geometry::Pose> poses,
                                    const ContactSheetOptions& options);

}  // namespace posedb::render
