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
};

class Canvas {
 public:
  Canvas(const RegionGeometry& region, ProjectedSilhouette* out)
      : width_(region.width), height_(region.height), out_(out) {
    out_->mask.assign(static_cast<size_t>(width_) * height_, 0);
    out_->outside_px = 0;
    out_->samples = 0;
  }
  // Marks the pixel that p falls in; false when it lies outside the region.
  bool Mark(const Eigen::Vector2d& p) {
    const double x = std::floor(p.x());
    const double y = std::floor(p.y());
    if (!(x >= 0 && y >= 0 && x < width_ && y < height_)) return false;
    out_->mask[static_cast<size_t>(y) * width_ + static_cast<size_t>(x)] = 1;
    return true;
  }
  void Line(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const int steps = static_cast<int>(std::ceil((b - a).norm() / kStepPx));
    for (int s = 0; s <= steps; ++s) Mark(a + (b - a) * (static_cast<double>(s) / steps));
  }

 private:
  int width_;
  int height_;
  ProjectedSilhouette* out_;
};

}  // namespace

void ProjectSilhouette(const PoseTemplate& t, const TablePose& pose,
                       const Eigen::Vector3d* centre_T, const RegionGeometry& region,
                       ProjectedSilhouette* out) {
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
  thread_local std::vector<int> block_heights;  // reused: no allocation per projection
  thread_local std::vector<int> block_bottoms;
  const double s = t.px_per_mm;
  const double spacing_px = view.Magnification(t.top_height_mm) / s / cell_mm;
  const int k = std::max(1, static_cast<int>(std::floor(kMaxSpacingPx / spacing_px)));
  const double sample_area_px = (k / s) * (k / s) / (cell_mm * cell_mm);
  const bool heights = t.height_cmm.size() == t.mask.size();
  const bool bottoms = heights && t.bottom_cmm.size() == t.mask.size();
  const int w = t.mask_width;
  const int h = t.mask_height;
  const int blocks_x = (w + k - 1) / k;
  const int blocks_y = (h + k - 1) / k;
  // Each block's sample (its centre pixel) as a height in 0.01 mm, -1 outside the silhouette.
  // With an underside, each block's bottom too (else every column stands on the table).
  block_heights.assign(static_cast<size_t>(blocks_x + 2) * (blocks_y + 2), -1);
  block_bottoms.assign(bottoms ? block_heights.size() : 0, 0);
  auto cell = [&](int bi, int bj) {
    return static_cast<size_t>(bj + 1) * (blocks_x + 2) + (bi + 1);
  };
  auto sample = [&](int bi, int bj) -> int& { return block_heights[cell(bi, bj)]; };
  auto bottom_of = [&](int bi, int bj) { return bottoms ? block_bottoms[cell(bi, bj)] : 0; };
  for (int bj = 0; bj < blocks_y; ++bj) {
    const int j = std::min(h - 1, bj * k + k / 2);
    for (int bi = 0; bi < blocks_x; ++bi) {
      const int i = std::min(w - 1, bi * k + k / 2);
      const size_t index = static_cast<size_t>(j) * w + i;
      if (!t.mask[index]) continue;
      sample(bi, bj) = heights ? t.height_cmm[index] : 0;
      if (bottoms) block_bottoms[cell(bi, bj)] = t.bottom_cmm[index];
    }
  }
  // Magnification of a height in 0.01 mm, and a bound on how far (px) a wall of a given
  // magnification difference can reach: the region's farthest corner from the nadir.
  auto magnification = [&](int z_cmm) { return view.Magnification(0.01 * z_cmm); };
  double reach_px = 0;
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(region.width, 0), Eigen::Vector2d(0, region.height),
        Eigen::Vector2d(region.width, region.height)}) {
    reach_px = std::max(reach_px, (corner - view.nadir_px).norm());
  }
  reach_px += 4 * std::max(region.width, region.height);  // parts reach beyond the region
  const Eigen::Vector2d step_x = L.col(0) * (k / s);
  const Eigen::Vector2d step_y = -L.col(1) * (k / s);  // crop rows run down rest y
  const Eigen::Vector2d half_x = 0.5 * step_x;
  const Eigen::Vector2d half_y = 0.5 * step_y;
  const Eigen::Vector2d first = L * Eigen::Vector2d((k / 2 + 0.5 - t.origin_px.x()) / s,
                                                    (t.origin_px.y() - (k / 2 + 0.5)) / s) +
                                l;
  const std::pair<int, int> neighbours[4] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
  const Eigen::Vector2d offsets[4] = {-half_x, half_x, -half_y, half_y};
  int last_z = -1;
  double f = 1;
  for (int bj = 0; bj < blocks_y; ++bj) {
    Eigen::Vector2d p0 = first + bj * step_y;
    for (int bi = 0; bi < blocks_x; ++bi, p0 += step_x) {
      const int z = sample(bi, bj);
      if (z < 0) continue;
      ++out->samples;
      if (z != last_z) {
        f = magnification(z);
        last_z = z;
      }
      const Eigen::Vector2d top = view.nadir_px + f * (p0 - view.nadir_px);
      if (!canvas.Mark(top)) out->outside_px += sample_area_px * f * f;
      if (view.centre_z <= 0 || z == 0) continue;
      const int b = bottom_of(bi, bj);
      // The column [b, z] shows a wall towards each neighbour where the neighbour's column
      // does not cover it: above the neighbour's top, and below its bottom (under an
      // overhang), drawn where it reaches farther than a step.
      for (int n = 0; n < 4; ++n) {
        // A wall facing away from the camera is hidden behind the part (every ray into a
        // solid enters through a face turned towards the camera): only the others are drawn.
        const Eigen::Vector2d edge = p0 + offsets[n] - view.nadir_px;
        if (offsets[n].dot(edge) >= 0) continue;
        auto wall = [&](int low, int high) {
          if (low >= high) return;
          const double f_low = magnification(low);
          const double f_high = high == z ? f : magnification(high);
          if ((f_high - f_low) * reach_px < kStepPx) return;
          const Eigen::Vector2d foot = view.nadir_px + f_low * edge;
          const Eigen::Vector2d wall_top = view.nadir_px + f_high * edge;
          if ((wall_top - foot).squaredNorm() < kStepPx * kStepPx) return;
          canvas.Line(foot, wall_top);
        };
        const int ni = bi + neighbours[n].first;
        const int nj = bj + neighbours[n].second;
        const int z_next = sample(ni, nj);
        if (z_next < 0) {
          wall(b, z);
          continue;
        }
        wall(std::max(b, z_next), z);
        wall(b, std::min(z, bottom_of(ni, nj)));
      }
    }
  }
}

}  // namespace posedb::vision
