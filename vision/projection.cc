#include "vision/projection.h"

#include <algorithm>
#include <cmath>

namespace posedb::vision {
namespace {

constexpr double kMaxSpacingPx = 0.7;  // a unit square holds a point of any such lattice
constexpr double kStepPx = 0.5;        // along a wall

// Where the template's samples land: p(z) = nadir + f(z) (p0 - nadir) in region pixels, with
// p0 the sample's table point (z = 0) and nadir the table point below the camera centre.
struct Perspective {
  Eigen::Vector2d nadir_px = Eigen::Vector2d::Zero();
  double centre_z = 0;  // 0: orthographic, f = 1
  double Magnification(double z_mm) const {
    return centre_z > 0 ? centre_z / (centre_z - z_mm) : 1.0;
  }
  double MagnificationCmm(int z_cmm) const { return Magnification(0.01 * z_cmm); }
};

// The region's mask, written through a plain pointer: stores through std::vector<uint8_t>
// may alias anything, and the compiler would reload the vector's state after each.
class Canvas {
 public:
  Canvas(const RegionGeometry& region, ProjectedSilhouette* out)
      : width_(region.width), height_(region.height) {
    out->mask.assign(static_cast<size_t>(width_) * height_, 0);
    out->outside_px = 0;
    out->samples = 0;
    mask_ = out->mask.data();
  }
  // Marks the pixel that p falls in; false when it lies outside the region.
  bool Mark(const Eigen::Vector2d& p) {
    if (!(p.x() >= 0 && p.y() >= 0 && p.x() < width_ && p.y() < height_)) return false;
    // Non-negative: truncation is the floor.
    const auto x = static_cast<size_t>(p.x());
    const auto y = static_cast<size_t>(p.y());
    mask_[y * width_ + x] = 1;
    return true;
  }
  void Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const int steps = static_cast<int>(std::ceil((b - a).norm() / kStepPx));
    for (int s = 0; s <= steps; ++s) Mark(a + (b - a) * (static_cast<double>(s) / steps));
  }

 private:
  int width_;
  int height_;
  std::uint8_t* mask_;
};

// The largest factor by which M stretches a vector: its largest singular value.
double OperatorNorm(const Eigen::Matrix2d& M) {
  const Eigen::Matrix2d G = M.transpose() * M;
  const double mean = 0.5 * G.trace();
  const double spread = std::sqrt(std::max(0.0, mean * mean - G.determinant()));
  return std::sqrt(mean + spread);
}

}  // namespace

ColumnLattice BuildColumnLattice(const PoseTemplate& t, int step) {
  ColumnLattice lattice;
  lattice.step = step;
  const int k = std::max(1, step);
  const bool heights = t.height_cmm.size() == t.mask.size();
  const bool bottoms = heights && t.bottom_cmm.size() == t.mask.size();
  const int w = t.mask_width;
  const int h = t.mask_height;
  const int blocks_x = (w + k - 1) / k;
  const int blocks_y = (h + k - 1) / k;
  // Each block's sample (its centre pixel) as a height in 0.01 mm, -1 outside the silhouette,
  // with a border of -1; with an underside, each block's bottom too (else every column stands
  // on the table).
  std::vector<int> top(static_cast<size_t>(blocks_x + 2) * (blocks_y + 2), -1);
  std::vector<int> bottom(bottoms ? top.size() : 0, 0);
  auto cell = [&](int bi, int bj) {
    return static_cast<size_t>(bj + 1) * (blocks_x + 2) + (bi + 1);
  };
  auto bottom_of = [&](int bi, int bj) { return bottoms ? bottom[cell(bi, bj)] : 0; };
  for (int bj = 0; bj < blocks_y; ++bj) {
    const int j = std::min(h - 1, bj * k + k / 2);
    for (int bi = 0; bi < blocks_x; ++bi) {
      const int i = std::min(w - 1, bi * k + k / 2);
      const size_t index = static_cast<size_t>(j) * w + i;
      if (!t.mask[index]) continue;
      top[cell(bi, bj)] = heights ? t.height_cmm[index] : 0;
      if (bottoms) bottom[cell(bi, bj)] = t.bottom_cmm[index];
    }
  }
  const std::pair<int, int> neighbours[4] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
  for (int bj = 0; bj < blocks_y; ++bj) {
    for (int bi = 0; bi < blocks_x; ++bi) {
      const int z = top[cell(bi, bj)];
      if (z < 0) continue;
      const auto column = static_cast<std::int32_t>(lattice.columns.size());
      lattice.columns.push_back({static_cast<std::int16_t>(bi), static_cast<std::int16_t>(bj),
                                 static_cast<std::uint16_t>(z)});
      if (z == 0) continue;
      const int b = bottom_of(bi, bj);
      // The column [b, z] shows a wall towards each neighbour where the neighbour's column
      // does not cover it: above the neighbour's top, and below its bottom (under an
      // overhang).
      for (std::uint8_t n = 0; n < 4; ++n) {
        auto wall = [&](int low, int high) {
          if (low >= high) return;
          lattice.walls.push_back(
              {column, n, static_cast<std::uint16_t>(low), static_cast<std::uint16_t>(high)});
        };
        const int ni = bi + neighbours[n].first;
        const int nj = bj + neighbours[n].second;
        const int z_next = top[cell(ni, nj)];
        if (z_next < 0) {
          wall(b, z);
          continue;
        }
        wall(std::max(b, z_next), z);
        wall(b, std::min(z, bottom_of(ni, nj)));
      }
    }
  }
  // Tallest first: a projection stops at the first wall too short to show (ProjectSilhouette).
  std::stable_sort(lattice.walls.begin(), lattice.walls.end(),
                   [](const ColumnLattice::Wall& a, const ColumnLattice::Wall& b) {
                     return a.high_cmm - a.low_cmm > b.high_cmm - b.low_cmm;
                   });
  for (const ColumnLattice::Column& c : lattice.columns) {
    const Eigen::Vector2d centre((c.i + 0.5) * k, (c.j + 0.5) * k);
    lattice.radius_px = std::max(lattice.radius_px, (centre - t.origin_px).norm() + k);
  }
  return lattice;
}

const ColumnLattice& ColumnLatticeStore::Get(const PoseTemplate& t, int step) {
  const std::lock_guard lock(mutex_);
  for (const std::unique_ptr<Entry>& e : entries_) {
    if (e->t == &t && e->lattice.step == step) return e->lattice;
  }
  entries_.push_back(std::make_unique<Entry>(Entry{&t, BuildColumnLattice(t, step)}));
  return entries_.back()->lattice;
}

void ProjectSilhouette(const PoseTemplate& t, const TablePose& pose,
                       const Eigen::Vector3d* centre_T, const RegionGeometry& region,
                       ProjectedSilhouette* out) {
  ProjectSilhouette(t, pose, centre_T, region, out, nullptr);
}

void ProjectSilhouette(const PoseTemplate& t, const TablePose& pose,
                       const Eigen::Vector3d* centre_T, const RegionGeometry& region,
                       ProjectedSilhouette* out, ColumnLatticeStore* store) {
  Canvas canvas(region, out);
  if (t.mask.empty() || !(t.px_per_mm > 0)) return;
  const Eigen::Matrix2d A_inv = region.A.inverse();
  const double cell_mm = std::sqrt(std::abs(region.A.determinant()));
  Perspective view;
  if (centre_T != nullptr && centre_T->z() > t.top_height_mm + 1) {
    view.centre_z = centre_T->z();
    view.nadir_px = A_inv * (centre_T->head<2>() - region.b);
  }
  // Rest point r (mm) -> region pixel at z = 0: L r + l.
  const Eigen::Matrix2d L = A_inv * Eigen::Rotation2Dd(pose.theta).toRotationMatrix();
  const Eigen::Vector2d l = A_inv * (pose.origin_T - region.b);
  const double s = t.px_per_mm;
  const double spacing_px = view.Magnification(t.top_height_mm) / s / cell_mm;
  const int k = std::max(1, static_cast<int>(std::floor(kMaxSpacingPx / spacing_px)));
  const double sample_area_px = (k / s) * (k / s) / (cell_mm * cell_mm);
  ColumnLattice own;
  if (store == nullptr) own = BuildColumnLattice(t, k);
  const ColumnLattice& lattice = store != nullptr ? store->Get(t, k) : own;

  const Eigen::Vector2d step_x = L.col(0) * (k / s);
  const Eigen::Vector2d step_y = -L.col(1) * (k / s);  // crop rows run down rest y
  const Eigen::Vector2d first = L * Eigen::Vector2d((k / 2 + 0.5 - t.origin_px.x()) / s,
                                                    (t.origin_px.y() - (k / 2 + 0.5)) / s) +
                                l;
  auto table_point = [&](const ColumnLattice::Column& c) -> Eigen::Vector2d {
    return first + c.i * step_x + c.j * step_y;
  };
  int last_z = -1;
  double f = 1;
  double outside_px = 0;
  for (const ColumnLattice::Column& c : lattice.columns) {
    if (c.top_cmm != last_z) {
      f = view.MagnificationCmm(c.top_cmm);
      last_z = c.top_cmm;
    }
    const Eigen::Vector2d p0 = table_point(c);
    if (!canvas.Mark(view.nadir_px + f * (p0 - view.nadir_px))) {
      outside_px += sample_area_px * f * f;
    }
  }
  out->outside_px = outside_px;
  out->samples = static_cast<int>(lattice.columns.size());
  if (view.centre_z <= 0) return;

  // A wall between heights low and high at distance r (px) from the nadir spans
  // (f(high) - f(low)) r <= cz (high - low) / (cz - top)^2 reach, with reach the farthest any
  // column's edge lies from the nadir: walls are drawn tallest first until they are too short
  // for a step.
  const double reach_px = (l - view.nadir_px).norm() + lattice.radius_px * OperatorNorm(L) / s;
  const double cz = view.centre_z;
  const double clearance = cz - t.top_height_mm;
  const double shortest_cmm = 100 * kStepPx * clearance * clearance / (cz * reach_px);
  const Eigen::Vector2d half_x = 0.5 * step_x;
  const Eigen::Vector2d half_y = 0.5 * step_y;
  const Eigen::Vector2d offsets[4] = {-half_x, half_x, -half_y, half_y};
  for (const ColumnLattice::Wall& wall : lattice.walls) {
    if (wall.high_cmm - wall.low_cmm < shortest_cmm) break;
    // A wall facing away from the camera is hidden behind the part (every ray into a solid
    // enters through a face turned towards the camera): only the others are drawn, where they
    // reach farther than a step.
    const Eigen::Vector2d& offset = offsets[wall.side];
    const Eigen::Vector2d edge = table_point(lattice.columns[wall.column]) + offset - view.nadir_px;
    if (offset.dot(edge) >= 0) continue;
    const double f_low = view.MagnificationCmm(wall.low_cmm);
    const double f_high = view.MagnificationCmm(wall.high_cmm);
    const Eigen::Vector2d foot = view.nadir_px + f_low * edge;
    const Eigen::Vector2d wall_top = view.nadir_px + f_high * edge;
    if ((wall_top - foot).squaredNorm() < kStepPx * kStepPx) continue;
    canvas.Line(foot, wall_top);
  }
}

}  // namespace posedb::vision
