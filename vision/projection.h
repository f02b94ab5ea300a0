#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include <Eigen/Core>

#include "vision/pose_index.h"

// The silhouette a part casts in a real camera (docs/ALGORITHMS.md section 7, "Verification
// through the projection"): a pose template placed on the table, each of its pixels a column
// of material from its underside (the table without one) up to the top surface's height there,
// less its gap where it has one (two layers: a wall with windows), seen from the camera's
// centre of projection C. Everything happens on the table plane: a point X at height z is seen at
// the same pixel as the table point where the ray from C through X meets the table, C + (X - C) Cz
// / (Cz - z), whatever the lens and its distortion do to that ray afterwards; so the prediction
// holds for every camera mapping whose centre is known.
namespace posedb::vision {

// A region of the frame as the matcher measures it: its continuous pixel p (top-left corner
// (0, 0)) shows table point A p + b (mm); width x height pixels.
struct RegionGeometry {
  Eigen::Matrix2d A = Eigen::Matrix2d::Identity();
  Eigen::Vector2d b = Eigen::Vector2d::Zero();
  int width = 0;
  int height = 0;
};

// A pose placed on the table: its rest frame's origin at origin_T, turned by theta (rad) about
// the table normal.
struct TablePose {
  Eigen::Vector2d origin_T = Eigen::Vector2d::Zero();
  double theta = 0;
};

struct ProjectedSilhouette {
  std::vector<std::uint8_t> mask;  // region-sized, row-major: 1 where the part is seen
  double outside_px = 0;           // area (region pixels) the part covers beyond the region
  int samples = 0;                 // template columns drawn (for the benchmarks)
  // Region pixels [x0, x1) x [y0, y1) hold every pixel set: sums over the mask need look
  // only there. A reused `out` whose mask is as the last projection left it has only these
  // cleared.
  std::array<int, 4> bounds{};  // x0, y0, x1, y1
  int bounds_width = 0;         // the region width they refer to
};

// Predicts which region pixels see the part: the tops of its columns' layers and, where a
// layer is not covered by its neighbour's material (above the neighbour's top, below its bottom
// under an overhang, in front of its gap, or at the silhouette's edge), the wall between them
// if it faces the camera (the others are hidden behind the part): the union of the layers'
// projections, drawn as points no more than 0.7 region pixels apart,
// so the prediction has no holes. A pixel counts when any point falls in it: the outline is
// biased outwards by under half a pixel, evenly. The template is sampled every few pixels when
// it is finer than the region. Without heights in `t` the columns have no height (the
// footprint); without an underside each stands on the table; without gaps each is one layer.
// `centre_T` must lie above the part's top; none gives the orthographic view. `out` is reused (see
// its bounds). Thread-safe.
void ProjectSilhouette(const PoseTemplate& t, const TablePose& pose,
                       const Eigen::Vector3d* centre_T, const RegionGeometry& region,
                       ProjectedSilhouette* out);

// A template's columns sampled every `step` template pixels, with the walls each one shows
// towards its neighbours (where a neighbour does not cover it): what ProjectSilhouette draws,
// independent of where the pose is placed. Built once per template and step, it makes each
// further projection cost a few operations per column.
struct ColumnLattice {
  struct Column {
    std::int16_t i = 0;  // block, in steps
    std::int16_t j = 0;
    std::uint16_t top_cmm = 0;
  };
  // A wall of column `column` towards neighbour `side` (0: -i, 1: +i, 2: -j, 3: +j), from
  // low_cmm up to high_cmm.
  struct Wall {
    std::int32_t column = 0;
    std::uint8_t side = 0;
    std::uint16_t low_cmm = 0;
    std::uint16_t high_cmm = 0;
  };
  int step = 0;
  // Row-major, one per block, at its top; then one per block with a gap, at its lower
  // layer's top.
  std::vector<Column> columns;
  std::vector<Wall> walls;  // tallest first; empty without heights
  double radius_px = 0;     // template px: no column's edge lies farther from the origin
  // Template px: every column's cell, and every wall's edge, lies in [min, max].
  Eigen::Vector2d min_px = Eigen::Vector2d::Zero();
  Eigen::Vector2d max_px = Eigen::Vector2d::Zero();
};

ColumnLattice BuildColumnLattice(const PoseTemplate& t, int step);

// Lattices built on first use and kept, keyed by template and step: a model's (ModelIndex::
// lattices) lasts as long as its index, so that frame after frame its poses are projected
// without rebuilding them. The templates must outlive it and not change. Thread-safe. At most
// about 1.7 columns per template pixel and template (the steps' sum of 1 / step^2).
class ColumnLatticeStore {
 public:
  const ColumnLattice& Get(const PoseTemplate& t, int step);

 private:
  struct Entry {
    const PoseTemplate* t = nullptr;
    ColumnLattice lattice;
  };
  std::mutex mutex_;
  std::vector<std::unique_ptr<Entry>> entries_;  // stable addresses
};

// As above, with the lattice from `store` (none: one built for this projection alone).
void ProjectSilhouette(const PoseTemplate& t, const TablePose& pose,
                       const Eigen::Vector3d* centre_T, const RegionGeometry& region,
                       ProjectedSilhouette* out, ColumnLatticeStore* store);

}  // namespace posedb::vision
