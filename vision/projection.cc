#include "vision/projection.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include <Eigen/Geometry>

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
// kClipped: points may fall outside the region (else the caller has shown they cannot, and the
// bounds test, a third of a column's cost, is left out).
template <bool kClipped>
class Canvas {
 public:
  Canvas(std::uint8_t* mask, int width, int height) : width_(width), height_(height), mask_(mask) {}
  // Marks the pixel that p falls in; false when it lies outside the region.
  bool Mark(const Eigen::Vector2d& p) {
    if (kClipped && !(p.x() >= 0 && p.y() >= 0 && p.x() < width_ && p.y() < height_)) return false;
    // Non-negative: truncation is the floor.
    const auto x = static_cast<size_t>(p.x());
    const auto y = static_cast<size_t>(p.y());
    mask_[y * width_ + x] = 1;
    return true;
  }
  // Points from a to b at most kStepPx apart, both ends included.
  void Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const int steps = static_cast<int>(std::ceil((b - a).norm() / kStepPx));
    const Eigen::Vector2d step = (b - a) / steps;
    Eigen::Vector2d p = a;
    for (int s = 0; s < steps; ++s, p += step) Mark(p);
    Mark(b);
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

// One block's column of material: up to two intervals [low, high], 0.01 mm, lowest first;
// none outside the silhouette.
struct BlockColumn {
  std::array<std::array<int, 2>, 2> intervals{};
  int count = 0;
  int top() const { return count > 0 ? intervals[count - 1][1] : -1; }
};

// The block's sample (its centre pixel) as a column: from its underside (the table without
// one) to its top, less its gap where it has one.
BlockColumn ColumnAt(const PoseTemplate& t, size_t index, bool heights, bool bottoms, bool gaps) {
  BlockColumn c;
  const int top = heights ? t.height_cmm[index] : 0;
  const int bottom = bottoms ? t.bottom_cmm[index] : 0;
  const int gap_low = gaps ? t.gap_low_cmm[index] : 0;
  const int gap_high = gaps ? t.gap_high_cmm[index] : 0;
  if (gap_low < gap_high && bottom < gap_low && gap_high < top) {
    c.intervals[0] = {bottom, gap_low};
    c.intervals[1] = {gap_high, top};
    c.count = 2;
  } else {
    c.intervals[0] = {bottom, top};
    c.count = 1;
  }
  return c;
}

// Calls emit(low, high) for each piece of [low, high] that `next`'s material does not cover.
template <typename Emit>
void Uncovered(int low, int high, const BlockColumn& next, Emit emit) {
  int from = low;
  for (int k = 0; k < next.count && from < high; ++k) {
    const auto [n_low, n_high] = next.intervals[k];
    if (n_low > from) emit(from, std::min(high, n_low));
    from = std::max(from, n_high);
  }
  if (from < high) emit(from, high);
}

}  // namespace

ColumnLattice BuildColumnLattice(const PoseTemplate& t, int step) {
  ColumnLattice lattice;
  lattice.step = step;
  const int k = std::max(1, step);
  const bool heights = t.height_cmm.size() == t.mask.size();
  const bool bottoms = heights && t.bottom_cmm.size() == t.mask.size();
  const bool gaps =
      heights && t.gap_low_cmm.size() == t.mask.size() && t.gap_high_cmm.size() == t.mask.size();
  const int w = t.mask_width;
  const int h = t.mask_height;
  const int blocks_x = (w + k - 1) / k;
  const int blocks_y = (h + k - 1) / k;
  // Each block's column, with a border of empty ones.
  std::vector<BlockColumn> blocks(static_cast<size_t>(blocks_x + 2) * (blocks_y + 2));
  auto cell = [&](int bi, int bj) {
    return static_cast<size_t>(bj + 1) * (blocks_x + 2) + (bi + 1);
  };
  for (int bj = 0; bj < blocks_y; ++bj) {
    const int j = std::min(h - 1, bj * k + k / 2);
    for (int bi = 0; bi < blocks_x; ++bi) {
      const int i = std::min(w - 1, bi * k + k / 2);
      const size_t index = static_cast<size_t>(j) * w + i;
      if (t.mask[index]) blocks[cell(bi, bj)] = ColumnAt(t, index, heights, bottoms, gaps);
    }
  }
  // The tops of lower layers (under a gap) follow the row-major columns: drawn the same way,
  // they cost nothing where no column has a gap.
  std::vector<ColumnLattice::Column> lower_tops;
  const std::pair<int, int> neighbours[4] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
  for (int bj = 0; bj < blocks_y; ++bj) {
    for (int bi = 0; bi < blocks_x; ++bi) {
      const BlockColumn& here = blocks[cell(bi, bj)];
      const int z = here.top();
      if (z < 0) continue;
      const auto column = static_cast<std::int32_t>(lattice.columns.size());
      const auto i16 = static_cast<std::int16_t>(bi);
      const auto j16 = static_cast<std::int16_t>(bj);
      lattice.columns.push_back({i16, j16, static_cast<std::uint16_t>(z)});
      if (z == 0) continue;
      if (here.count == 2) {
        lower_tops.push_back({i16, j16, static_cast<std::uint16_t>(here.intervals[0][1])});
      }
      // Each interval shows a wall towards each neighbour where the neighbour's material does
      // not cover it: above the neighbour's top, below its underside (an overhang), and in
      // front of its gap (a window's jamb).
      for (std::uint8_t n = 0; n < 4; ++n) {
        const BlockColumn& next = blocks[cell(bi + neighbours[n].first, bj + neighbours[n].second)];
        for (int m = 0; m < here.count; ++m) {
          Uncovered(here.intervals[m][0], here.intervals[m][1], next, [&](int low, int high) {
            lattice.walls.push_back(
                {column, n, static_cast<std::uint16_t>(low), static_cast<std::uint16_t>(high)});
          });
        }
      }
    }
  }
  lattice.columns.insert(lattice.columns.end(), lower_tops.begin(), lower_tops.end());
  // Tallest first: a projection stops at the first wall too short to show (ProjectSilhouette).
  std::stable_sort(lattice.walls.begin(), lattice.walls.end(),
                   [](const ColumnLattice::Wall& a, const ColumnLattice::Wall& b) {
                     return a.high_cmm - a.low_cmm > b.high_cmm - b.low_cmm;
                   });
  Eigen::AlignedBox2d cells;
  for (const ColumnLattice::Column& c : lattice.columns) {
    const Eigen::Vector2d centre((c.i + 0.5) * k, (c.j + 0.5) * k);
    lattice.radius_px = std::max(lattice.radius_px, (centre - t.origin_px).norm() + k);
    cells.extend(Eigen::Vector2d(c.i * k, c.j * k));
    cells.extend(Eigen::Vector2d((c.i + 1) * k, (c.j + 1) * k));
  }
  if (!cells.isEmpty()) {
    // A sample lies half a pixel past its block's middle, a wall's edge half a step from it.
    lattice.min_px = cells.min() - Eigen::Vector2d::Constant(1);
    lattice.max_px = cells.max() + Eigen::Vector2d::Constant(1);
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

namespace {

// One projection's placement of a lattice in the region (ProjectSilhouette).
struct Placement {
  Perspective view;
  Eigen::Vector2d first = Eigen::Vector2d::Zero();  // column (0, 0) on the table, region px
  Eigen::Vector2d step_x = Eigen::Vector2d::Zero();
  Eigen::Vector2d step_y = Eigen::Vector2d::Zero();
  double sample_area_px = 0;
  double radius_px = 0;  // region px: no column edge lies farther from origin_px at z = 0
  Eigen::Vector2d origin_px = Eigen::Vector2d::Zero();  // the rest origin on the table
  double top_mm = 0;
  Eigen::Vector2d TablePoint(const ColumnLattice::Column& c) const {
    return first + c.i * step_x + c.j * step_y;
  }
};

// Where the points drawn lie: at height z, the lattice's box placed on the table and seen
// from the centre, p = nadir + f(z) (L r + l - nadir), affine in r for each z and linear in f;
// so every point lies in the hull of its corners at f = 1 and at the top's f.
Eigen::AlignedBox2d DrawnBox(const ColumnLattice& lattice, const Placement& at,
                             const Eigen::Matrix2d& L, const PoseTemplate& t) {
  Eigen::AlignedBox2d box;
  const double s = t.px_per_mm;
  for (const double f : {1.0, at.view.Magnification(at.top_mm)}) {
    for (const double u : {lattice.min_px.x(), lattice.max_px.x()}) {
      for (const double v : {lattice.min_px.y(), lattice.max_px.y()}) {
        const Eigen::Vector2d r((u - t.origin_px.x()) / s, (t.origin_px.y() - v) / s);
        box.extend(at.view.nadir_px + f * (L * r + at.origin_px - at.view.nadir_px));
      }
    }
  }
  return box.extend(box.min() - Eigen::Vector2d::Ones())
      .extend(box.max() + Eigen::Vector2d::Ones());
}

bool Inside(const Eigen::AlignedBox2d& box, const RegionGeometry& region) {
  return box.min().x() >= 0 && box.min().y() >= 0 && box.max().x() < region.width &&
         box.max().y() < region.height;
}

// Pixels [x0, x1) x [y0, y1) of the region that hold the box's pixels.
std::array<int, 4> PixelBounds(const Eigen::AlignedBox2d& box, const RegionGeometry& region) {
  auto clip = [](double v, int size) {
    return static_cast<int>(std::clamp(std::floor(v), 0.0, static_cast<double>(size)));
  };
  return {clip(box.min().x(), region.width), clip(box.min().y(), region.height),
          clip(box.max().x() + 1, region.width), clip(box.max().y() + 1, region.height)};
}

// Zeroes out's mask for `region`: only the last projection's bounds where it is reused.
void ClearMask(const RegionGeometry& region, ProjectedSilhouette* out) {
  const size_t size = static_cast<size_t>(region.width) * region.height;
  if (out->mask.size() != size || out->bounds_width != region.width) {
    out->mask.assign(size, 0);
  } else {
    const auto [x0, y0, x1, y1] = out->bounds;
    for (int y = y0; y < y1; ++y) {
      std::fill_n(out->mask.begin() + static_cast<std::ptrdiff_t>(y) * region.width + x0, x1 - x0,
                  std::uint8_t{0});
    }
  }
  out->bounds = {0, 0, 0, 0};
  out->bounds_width = region.width;
}

// The column tops; returns the area (region px) that falls outside the region.
template <bool kClipped>
double DrawTops(const ColumnLattice& lattice, const Placement& at, Canvas<kClipped>& canvas) {
  int last_z = -1;
  Eigen::Vector2d base = Eigen::Vector2d::Zero();  // nadir + f (first - nadir)
  Eigen::Vector2d fx = Eigen::Vector2d::Zero();
  Eigen::Vector2d fy = Eigen::Vector2d::Zero();
  double f = 1;
  double outside_px = 0;
  for (const ColumnLattice::Column& c : lattice.columns) {
    if (c.top_cmm != last_z) {
      f = at.view.MagnificationCmm(c.top_cmm);
      last_z = c.top_cmm;
      base = at.view.nadir_px + f * (at.first - at.view.nadir_px);
      fx = f * at.step_x;
      fy = f * at.step_y;
    }
    if (!canvas.Mark(base + c.i * fx + c.j * fy)) outside_px += at.sample_area_px * f * f;
  }
  return outside_px;
}

// The walls that face the camera, tallest first, down to the first too short for a step.
template <bool kClipped>
void DrawWalls(const ColumnLattice& lattice, const Placement& at, double shortest_cmm,
               Canvas<kClipped>& canvas) {
  const Eigen::Vector2d half_x = 0.5 * at.step_x;
  const Eigen::Vector2d half_y = 0.5 * at.step_y;
  const Eigen::Vector2d offsets[4] = {-half_x, half_x, -half_y, half_y};
  for (const ColumnLattice::Wall& wall : lattice.walls) {
    if (wall.high_cmm - wall.low_cmm < shortest_cmm) break;
    // A wall facing away from the camera is hidden behind the part (every ray into a solid
    // enters through a face turned towards the camera): only the others are drawn, where they
    // reach farther than a step.
    const Eigen::Vector2d& offset = offsets[wall.side];
    const Eigen::Vector2d edge =
        at.TablePoint(lattice.columns[wall.column]) + offset - at.view.nadir_px;
    if (offset.dot(edge) >= 0) continue;
    const double f_low = at.view.MagnificationCmm(wall.low_cmm);
    const double f_high = at.view.MagnificationCmm(wall.high_cmm);
    const Eigen::Vector2d foot = at.view.nadir_px + f_low * edge;
    const Eigen::Vector2d wall_top = at.view.nadir_px + f_high * edge;
    if ((wall_top - foot).squaredNorm() < kStepPx * kStepPx) continue;
    canvas.Line(foot, wall_top);
  }
}

template <bool kClipped>
void Draw(const ColumnLattice& lattice, const Placement& at, double shortest_cmm,
          std::uint8_t* mask, const RegionGeometry& region, ProjectedSilhouette* out) {
  Canvas<kClipped> canvas(mask, region.width, region.height);
  out->outside_px = DrawTops(lattice, at, canvas);
  if (at.view.centre_z > 0) DrawWalls(lattice, at, shortest_cmm, canvas);
}

}  // namespace

void ProjectSilhouette(const PoseTemplate& t, const TablePose& pose,
                       const Eigen::Vector3d* centre_T, const RegionGeometry& region,
                       ProjectedSilhouette* out, ColumnLatticeStore* store) {
  ClearMask(region, out);
  out->outside_px = 0;
  out->samples = 0;
  if (t.mask.empty() || !(t.px_per_mm > 0)) return;
  const Eigen::Matrix2d A_inv = region.A.inverse();
  const double cell_mm = std::sqrt(std::abs(region.A.determinant()));
  Placement at;
  at.top_mm = t.top_height_mm;
  if (centre_T != nullptr && centre_T->z() > t.top_height_mm + 1) {
    at.view.centre_z = centre_T->z();
    at.view.nadir_px = A_inv * (centre_T->head<2>() - region.b);
  }
  // Rest point r (mm) -> region pixel at z = 0: L r + l.
  const Eigen::Matrix2d L = A_inv * Eigen::Rotation2Dd(pose.theta).toRotationMatrix();
  const Eigen::Vector2d l = A_inv * (pose.origin_T - region.b);
  const double s = t.px_per_mm;
  const double spacing_px = at.view.Magnification(t.top_height_mm) / s / cell_mm;
  const int k = std::max(1, static_cast<int>(std::floor(kMaxSpacingPx / spacing_px)));
  at.sample_area_px = (k / s) * (k / s) / (cell_mm * cell_mm);
  ColumnLattice own;
  if (store == nullptr) own = BuildColumnLattice(t, k);
  const ColumnLattice& lattice = store != nullptr ? store->Get(t, k) : own;

  at.step_x = L.col(0) * (k / s);
  at.step_y = -L.col(1) * (k / s);  // crop rows run down rest y
  at.first = L * Eigen::Vector2d((k / 2 + 0.5 - t.origin_px.x()) / s,
                                 (t.origin_px.y() - (k / 2 + 0.5)) / s) +
             l;
  at.origin_px = l;
  at.radius_px = lattice.radius_px * OperatorNorm(L) / s;
  out->samples = static_cast<int>(lattice.columns.size());

  // A wall between heights low and high at distance r (px) from the nadir spans
  // (f(high) - f(low)) r <= cz (high - low) / (cz - top)^2 reach, with reach the farthest any
  // column's edge lies from the nadir: walls are drawn tallest first until they are too short
  // for a step.
  double shortest_cmm = 0;
  if (at.view.centre_z > 0) {
    const double reach_px = (l - at.view.nadir_px).norm() + at.radius_px;
    const double cz = at.view.centre_z;
    const double clearance = cz - t.top_height_mm;
    shortest_cmm = 100 * kStepPx * clearance * clearance / (cz * reach_px);
  }
  const Eigen::AlignedBox2d box = DrawnBox(lattice, at, L, t);
  out->bounds = PixelBounds(box, region);
  if (Inside(box, region)) {
    Draw<false>(lattice, at, shortest_cmm, out->mask.data(), region, out);
  } else {
    Draw<true>(lattice, at, shortest_cmm, out->mask.data(), region, out);
  }
}

}  // namespace posedb::vision
