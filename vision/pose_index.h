#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/result.h"
#include "vision/image.h"
#include "vision/moments.h"

// The pose index of one model (docs/DESIGN.md section 2 step 12): per stable pose, what its top
// view's silhouette looks like to a camera, built from the pose's mask render (and its shaded
// render for inner edges) at the model's render scale, in rest-frame millimetres.
namespace posedb::vision {

// What the index is built from: one pose's renders (docs/DESIGN.md section 3 image frame: rest
// point (x, y) at pixel (u0 + x * s, v0 - y * s)).
struct PoseRenders {
  int pose_index = 0;
  Eigen::Isometry3d X_RM = Eigen::Isometry3d::Identity();  // T_pose
  int symmetry_class = 0;
  double px_per_mm = 0;                                 // s
  Eigen::Vector2d origin_px = Eigen::Vector2d::Zero();  // (u0, v0)
  GrayImage mask;    // 255 where the part covers the pixel centre
  GrayImage shaded;  // optional (empty): inner edges come from it
  // Optional (empty): the height map, mask-sized, 0.01 mm units (render/top_view.h); it tells
  // whether a rotation that maps the silhouette onto itself maps the visible part onto itself.
  std::vector<std::uint16_t> height;
  // Optional (empty): the underside, mask-sized, the same units (render/top_view.h TopView::
  // bottom); without it every column stands on the table.
  std::vector<std::uint16_t> bottom;
  // Optional (empty): the largest gap in each column, mask-sized, the same units (TopView::
  // gap_low and gap_high): the material is [bottom, gap_low] U [gap_high, height]; 0 and 0
  // where a column has none.
  std::vector<std::uint16_t> gap_low;
  std::vector<std::uint16_t> gap_high;
  double top_height_mm = 0;  // highest point of the part in this pose (from the height map)
};

// One pose's silhouette features. Rest frame R, mm; z = x + i y.
struct PoseTemplate {
  int pose_index = 0;
  Eigen::Isometry3d X_RM = Eigen::Isometry3d::Identity();
  int symmetry_class = 0;
  double top_height_mm = 0;

  double area_mm2 = 0;
  double perimeter_mm = 0;
  Eigen::Vector2d centroid_R = Eigen::Vector2d::Zero();  // silhouette centroid, rest frame
  ComplexMoments moments{};                              // central complex moments, mm^(k+2)
  // Per order k, sum over the outline of |z - z_c|^(2k) (mm^(2k+1)): the noise a blurred,
  // noisy edge adds to c_k, for weighting the orders when the angle is estimated.
  std::array<double, kMaxMomentOrder + 1> edge_power{};
  // Rotations about the centroid by 360 / silhouette_order degrees map the silhouette onto
  // itself; 1: none; 0: every rotation (a disc or ring).
  int silhouette_order = 1;
  // The part's own symmetry in this pose as far as it shows from above: the largest divisor
  // of silhouette_order whose rotations also map the height map onto itself (equal to it
  // without a height map). Where it is smaller, the silhouette's other rotations are different
  // placements of the part (an L bracket on its back: the tall leg at either end) that a top
  // view of the silhouette cannot tell apart.
  int symmetry_order = 1;
  // The moment order whose phase gives the angle (a multiple of silhouette_order; 0 when
  // silhouette_order is 0).
  int orientation_order = 2;

  // The silhouette, cropped: pixel (i, j) of `mask` (0 or 1) covers template pixel
  // [i, i+1) x [j, j+1); rest point (x, y) is at (u0 + x * s, v0 - y * s) in these pixels.
  double px_per_mm = 0;
  Eigen::Vector2d origin_px = Eigen::Vector2d::Zero();
  int mask_width = 0;
  int mask_height = 0;
  std::vector<std::uint8_t> mask;
  // The top surface's height over each mask pixel, 0.01 mm units, mask-sized (0 outside the
  // silhouette); empty when the index was built without height maps. With it the part's
  // projection through a real camera can be predicted (vision/projection.h): each pixel is a
  // column from the table up to this height.
  std::vector<std::uint16_t> height_cmm;
  // The underside under each mask pixel, the same units: the column runs from here up to
  // height_cmm. Empty (every column from the table) without an underside render, or where the
  // part stands on the table everywhere (most parts: kept small).
  std::vector<std::uint16_t> bottom_cmm;
  // The largest gap in each column, the same units: the column's material is [bottom,
  // gap_low] U [gap_high, height] (a standing wall with windows: the camera sees the table
  // through them); gap_low = gap_high = 0 where it has none. Both empty without gap renders or
  // where no column has a gap (most poses: kept small).
  std::vector<std::uint16_t> gap_low_cmm;
  std::vector<std::uint16_t> gap_high_cmm;
  double mean_height_mm = 0;  // of the top surface over the silhouette (0 without heights)

  // Inner edges of the shaded render (crease lines, holes' rims inside the outline), rest
  // frame mm; empty without a shaded render.
  std::vector<Eigen::Vector2f> inner_edges_R;

  bool MaskAt(double u, double v) const {
    if (u < 0 || v < 0) return false;
    const int i = static_cast<int>(u);
    const int j = static_cast<int>(v);
    return i < mask_width && j < mask_height && mask[static_cast<size_t>(j) * mask_width + i];
  }
};

// The mean of t.height_cmm over the silhouette, mm; 0 without heights.
double MeanHeightMm(const PoseTemplate& t);

// How two poses of a model compare by silhouette, after the best rotation and translation.
struct PosePair {
  int a = 0;  // pose indices
  int b = 0;
  // The width (mm) of the widest region where the silhouettes differ, aligned as well as
  // possible; 0 when they are identical at the render's resolution. A camera whose pixels are
  // larger than about this cannot tell them apart.
  double difference_mm = 0;
  // The same with b mirrored: small for mirror images (which a top camera does tell apart,
  // since it never sees a mirrored image).
  double mirror_difference_mm = 0;
  // When the silhouettes are identical: whether the inner edges of the shaded renders differ
  // (under every rotation the silhouette allows), so inner features could decide.
  bool inner_distinguishable = false;
};

// The index of one model: templates in the order of the poses, and the pairs of poses whose
// silhouettes are close (difference below kPairKeepMm or mirror images).
class ColumnLatticeStore;  // vision/projection.h

struct ModelIndex {
  std::string model_id;
  std::string source_sha256;  // of the renders it was built from: rebuild when they change
  std::vector<PoseTemplate> poses;
  std::vector<PosePair> pairs;
  // The poses' column lattices for projecting them (vision/projection.h), built as the matcher
  // needs them and kept with the index; set by BuildModelIndex and DeserializeModelIndex. A
  // copy shares them: an index does not change once built.
  std::shared_ptr<ColumnLatticeStore> lattices;

  const PoseTemplate* Pose(int pose_index) const;
  // Poses whose silhouettes differ from pose_index's by less than `resolution_mm` (the
  // indistinguishable ones at that resolution), ascending.
  std::vector<int> TwinsOf(int pose_index, double resolution_mm) const;
};

// Pairs whose silhouettes differ by less than this are kept in ModelIndex::pairs.
inline constexpr double kPairKeepMm = 2.0;
// Silhouettes whose differences are all narrower than this many render pixels count as equal
// (render quantisation), for symmetry orders and twins.
inline constexpr double kEqualWidthPx = 2.5;

struct IndexOptions {
  int max_symmetry_order = 12;     // highest rotational symmetry order looked for
  double inner_edge_min_mm = 0.5;  // inner-edge differences below this are not distinguishing
};

// Builds a model's index from its poses' renders. kInvalidArgument "bad_render" for a pose
// without a mask, a mask that is empty, a scale that is not positive, or mask and shaded
// sizes that differ. Deterministic. Thread-safe.
core::Result<ModelIndex> BuildModelIndex(std::string model_id, std::string source_sha256,
                                         const std::vector<PoseRenders>& renders,
                                         const IndexOptions& options = {});

// The index as bytes and back (the match_index table). Deserialize answers kDataLoss
// "bad_index" for bytes that are not an index of this version or the one before (rebuild it
// then).
// Version 3 (bottom_cmm, no gaps) is still read: its poses have no gaps.
inline constexpr int kIndexFormatVersion = 4;  // 2: height_cmm; 3: bottom_cmm; 4: gaps
std::string SerializeModelIndex(const ModelIndex& index);
core::Result<ModelIndex> DeserializeModelIndex(std::string_view bytes);

}  // namespace posedb::vision
