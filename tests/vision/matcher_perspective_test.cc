// Matching through a real cell camera: a 1280 x 960 pinhole 500 mm above the table, tilted and
// with barrel distortion, frames drawn by the independent rasteriser of
// tests/support/cell_frames.h (Lambert shading, blur, noise, an exposure change against the
// registered empty table), templates from posedb's own renders. And the projection the matcher
// verifies with (vision/projection.h) against a box's closed-form silhouette.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/png.h"
#include "tests/support/cell_frames.h"
#include "tests/support/shapes.h"
#include "tests/vision/synthetic.h"
#include "vision/camera.h"
#include "vision/matcher.h"
#include "vision/projection.h"

namespace posedb::vision {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kDeg = M_PI / 180;

using testing::BoxTemplate;

// The convex hull of `corners` (region pixels), rasterised by pixel centres.
std::vector<std::uint8_t> RasterisedHull(const std::vector<cv::Point2f>& corners,
                                         const RegionGeometry& region) {
  std::vector<cv::Point2f> hull;
  cv::convexHull(corners, hull);
  std::vector<std::uint8_t> mask(static_cast<size_t>(region.width) * region.height, 0);
  for (int j = 0; j < region.height; ++j) {
    for (int i = 0; i < region.width; ++i) {
      if (cv::pointPolygonTest(hull, cv::Point2f(i + 0.5f, j + 0.5f), false) >= 0) {
        mask[static_cast<size_t>(j) * region.width + i] = 1;
      }
    }
  }
  return mask;
}

// The box's silhouette from centre C in closed form: the convex hull of its eight corners,
// each carried along its ray to the table, rasterised by pixel centres.
std::vector<std::uint8_t> ClosedFormBox(double sx, double sy, double height_mm,
                                        const TablePose& pose, const Vector3d& C,
                                        const RegionGeometry& region) {
  std::vector<cv::Point2f> corners;
  const Eigen::Rotation2Dd R(pose.theta);
  for (double z : {0.0, height_mm}) {
    for (const Vector2d& c : {Vector2d(-sx / 2, -sy / 2), Vector2d(sx / 2, -sy / 2),
                              Vector2d(sx / 2, sy / 2), Vector2d(-sx / 2, sy / 2)}) {
      const Vector2d X = pose.origin_T + R * c;
      const Vector2d q = C.head<2>() + (X - C.head<2>()) * C.z() / (C.z() - z);
      const Vector2d p = region.A.inverse() * (q - region.b);
      corners.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
  }
  return RasterisedHull(corners, region);
}

TEST(ProjectionTest, ATallBoxCastsItsClosedFormSilhouette) {
  const PoseTemplate t = BoxTemplate(30, 20, 40, 8);
  RegionGeometry region;
  region.A << 0.2, 0, 0, -0.2;  // 0.2 mm cells, y up
  region.b = {100, 80};
  region.width = 450;
  region.height = 450;
  const TablePose pose{{145, 35}, 25 * kDeg};
  const Vector3d C(-60, 10, 500);  // far to one side: the walls show
  ProjectedSilhouette projected;
  ProjectSilhouette(t, pose, &C, region, &projected);
  const std::vector<std::uint8_t> exact = ClosedFormBox(30, 20, 40, pose, C, region);
  int both = 0, either = 0, exact_px = 0, predicted_px = 0;
  for (size_t i = 0; i < exact.size(); ++i) {
    both += exact[i] && projected.mask[i];
    either += exact[i] || projected.mask[i];
    exact_px += exact[i];
    predicted_px += projected.mask[i];
  }
  ASSERT_GT(exact_px, 20'000);  // the box with its walls, over 30 x 20 mm
  EXPECT_EQ(projected.outside_px, 0);
  // The prediction marks a pixel when a point of the part falls anywhere in it, the closed
  // form when its centre is covered: they differ in a band of under one pixel along the
  // outline (its perimeter is about 700 px here).
  const double perimeter_px = 2 * std::sqrt(M_PI * exact_px);
  EXPECT_LT(either - both, 1.0 * perimeter_px);
  EXPECT_GT(predicted_px, exact_px);
  EXPECT_LT(predicted_px - exact_px, 0.75 * perimeter_px);
  // No holes: every pixel of the exact silhouette eroded by one pixel is predicted.
  int holes = 0;
  for (int j = 1; j + 1 < region.height; ++j) {
    for (int i = 1; i + 1 < region.width; ++i) {
      bool interior = true;
      for (int dj = -1; dj <= 1; ++dj) {
        for (int di = -1; di <= 1; ++di) {
          interior = interior && exact[static_cast<size_t>(j + dj) * region.width + i + di];
        }
      }
      holes += interior && !projected.mask[static_cast<size_t>(j) * region.width + i];
    }
  }
  EXPECT_EQ(holes, 0);
  // Straight above the box only its top shows, magnified by 500 / 460 about the nadir.
  const Vector3d above(145, 35, 500);
  ProjectSilhouette(t, pose, &above, region, &projected);
  int top_px = 0;
  for (std::uint8_t m : projected.mask) top_px += m;
  const double expected = 30 * 20 * std::pow(500.0 / 460, 2) / (0.2 * 0.2);
  EXPECT_NEAR(top_px, expected, 0.75 * 2 * (30 + 20) * 500.0 / 460 / 0.2);
}

// A hexagonal prism lying on a flat by hand: `length` mm along rest x, across flats `af` (its
// height), at s px/mm; over |y| <= a/2 (a = af / sqrt 3, the side) it rises from the table to
// af, beyond that its top falls and its underside rises at sqrt 3 until they meet at a.
PoseTemplate LyingHexTemplate(double length, double af, double s, bool underside) {
  const double a = af / std::sqrt(3.0);
  PoseTemplate t;
  t.px_per_mm = s;
  t.mask_width = static_cast<int>(std::lround(length * s)) + 4;
  t.mask_height = static_cast<int>(std::lround(2 * a * s)) + 4;
  t.origin_px = {t.mask_width / 2.0, t.mask_height / 2.0};
  t.mask.assign(static_cast<size_t>(t.mask_width) * t.mask_height, 0);
  t.height_cmm.assign(t.mask.size(), 0);
  if (underside) t.bottom_cmm.assign(t.mask.size(), 0);
  for (int j = 0; j < t.mask_height; ++j) {
    const double y = std::abs((t.origin_px.y() - (j + 0.5)) / s);
    if (y >= a) continue;
    const double rise = std::max(0.0, std::sqrt(3.0) * (y - a / 2));
    for (int i = 2; i < t.mask_width - 2; ++i) {
      const size_t k = static_cast<size_t>(j) * t.mask_width + i;
      t.mask[k] = 1;
      t.height_cmm[k] = static_cast<std::uint16_t>(std::lround((af - rise) * 100));
      if (underside) t.bottom_cmm[k] = static_cast<std::uint16_t>(std::lround(rise * 100));
    }
  }
  t.top_height_mm = af;
  t.mean_height_mm = MeanHeightMm(t);
  return t;
}

// The lying prism's silhouette from centre C in closed form: the convex hull of its twelve
// corners carried along their rays to the table, rasterised by pixel centres.
std::vector<std::uint8_t> ClosedFormLyingHex(double length, double af, const TablePose& pose,
                                             const Vector3d& C, const RegionGeometry& region) {
  const double a = af / std::sqrt(3.0);
  const Vector2d section[6] = {{-a / 2, 0}, {a / 2, 0},   {a, af / 2},
                               {a / 2, af}, {-a / 2, af}, {-a, af / 2}};  // (y, z)
  std::vector<cv::Point2f> corners;
  const Eigen::Rotation2Dd R(pose.theta);
  for (double x : {-length / 2, length / 2}) {
    for (const Vector2d& yz : section) {
      const Vector2d X = pose.origin_T + R * Vector2d(x, yz.x());
      const Vector2d q = C.head<2>() + (X - C.head<2>()) * C.z() / (C.z() - yz.y());
      const Vector2d p = region.A.inverse() * (q - region.b);
      corners.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
    }
  }
  return RasterisedHull(corners, region);
}

// A nut on its side tucks in under its widest edges: from a centre off to the side the
// camera sees past the near edge onto the table, where columns standing on the table would
// put material. With the underside the prediction is the closed form within the band of the
// box's test; without it, it bulges towards the nadir by a multiple of that.
TEST(ProjectionTest, ALyingHexPrismWithItsUndersideCastsItsClosedFormSilhouette) {
  RegionGeometry region;
  region.A << 0.2, 0, 0, -0.2;
  region.b = {100, 80};
  region.width = 450;
  region.height = 450;
  const TablePose pose{{145, 35}, 25 * kDeg};
  const Vector3d C(-60, 10, 500);
  const std::vector<std::uint8_t> exact = ClosedFormLyingHex(30, 24, pose, C, region);
  int exact_px = 0;
  for (std::uint8_t e : exact) exact_px += e;
  ASSERT_GT(exact_px, 20'000);
  const double perimeter_px = 2 * std::sqrt(M_PI * exact_px);
  auto mismatch = [&](bool underside) {
    ProjectedSilhouette projected;
    ProjectSilhouette(LyingHexTemplate(30, 24, 8, underside), pose, &C, region, &projected);
    EXPECT_EQ(projected.outside_px, 0);
    int differ = 0;
    for (size_t i = 0; i < exact.size(); ++i) differ += exact[i] != projected.mask[i];
    return differ;
  };
  const int with_underside = mismatch(true);
  const int from_the_table = mismatch(false);
  std::printf(
      "lying hex prism: %d px differ with the underside, %d from the table (outline %.0f px)\n",
      with_underside, from_the_table, perimeter_px);
  EXPECT_LT(with_underside, 1.0 * perimeter_px);
  // 30 mm of near edge filled in by up to 12 mm x (f(12) - 1) x 205 mm / 500 ... : some
  // 2 to 3 mm, over 10 px, along it.
  EXPECT_GT(from_the_table, 3 * with_underside);
}

// The z range [lo, hi] over which c + d z / cz lies in [low, high] (a ray's coordinate).
std::pair<double, double> RangeWithin(double c, double d, double cz, double low, double high) {
  if (d == 0) {
    return c >= low && c <= high ? std::pair{-HUGE_VAL, HUGE_VAL} : std::pair{1.0, 0.0};
  }
  const double a = (low - c) * cz / d, b = (high - c) * cz / d;
  return {std::min(a, b), std::max(a, b)};
}

// A wall sx x sy x height (rest x, y, z) with a window through it along y: |x| < wx / 2 and
// z0 < z < z1, whatever y. Whether the ray from table point q (rest frame) to the centre C
// (rest frame) meets its material, in closed form: the heights at which the ray is over the
// wall's footprint form an interval, and it meets nothing only if that interval lies inside
// the one where it is in the window (or is empty). With `window` false, as a solid box.
bool RayMeetsWall(const Vector2d& q, const Vector3d& C, double sx, double sy, double height,
                  double wx, double z0, double z1, bool window) {
  const Vector2d d = C.head<2>() - q;
  const auto [xa, xb] = RangeWithin(q.x(), d.x(), C.z(), -sx / 2, sx / 2);
  const auto [ya, yb] = RangeWithin(q.y(), d.y(), C.z(), -sy / 2, sy / 2);
  const double lo = std::max({xa, ya, 0.0}), hi = std::min({xb, yb, height});
  if (lo >= hi) return false;
  if (!window) return true;
  const auto [wa, wb] = RangeWithin(q.x(), d.x(), C.z(), -wx / 2, wx / 2);
  return lo < std::max(wa, z0) || hi > std::min(wb, z1);
}

// A standing wall with a window, seen from far off to its side along the window's axis: the
// camera sees the table through the window. With the columns' gaps the prediction shows it
// where the rays pass, the closed form within the band along its outlines; without them (one
// interval a column, as before gaps) the window is filled in.
TEST(ProjectionTest, AWallWithAWindowShowsTheTableThroughItOffTheAxis) {
  constexpr double sx = 30, sy = 10, height = 40, wx = 12, z0 = 10, z1 = 30, s = 8;
  PoseTemplate t = BoxTemplate(sx, sy, height, s);
  t.gap_low_cmm.assign(t.mask.size(), 0);
  t.gap_high_cmm.assign(t.mask.size(), 0);
  for (int j = 0; j < t.mask_height; ++j) {
    for (int i = 0; i < t.mask_width; ++i) {
      const size_t k = static_cast<size_t>(j) * t.mask_width + i;
      if (t.mask[k] && std::abs((i + 0.5 - t.origin_px.x()) / s) < wx / 2) {
        t.gap_low_cmm[k] = static_cast<std::uint16_t>(z0 * 100);
        t.gap_high_cmm[k] = static_cast<std::uint16_t>(z1 * 100);
      }
    }
  }
  const TablePose pose{{20, -10}, 20 * kDeg};
  const Eigen::Rotation2Dd R(pose.theta);
  // 400 mm off along the window's axis: a ray through it drops 12.5 mm across the wall, so
  // the table shows through a band of 7.5 mm of its 20.
  const Vector2d centre_R(0, -400);
  const Vector3d C((pose.origin_T + R * centre_R).x(), (pose.origin_T + R * centre_R).y(), 500);
  RegionGeometry region;
  region.A << 0.2, 0, 0, -0.2;
  region.b = pose.origin_T + Vector2d(-55, 55);
  region.width = 550;
  region.height = 550;
  std::vector<std::uint8_t> exact(static_cast<size_t>(region.width) * region.height, 0);
  std::vector<std::uint8_t> window(exact.size(), 0);  // table seen through the window
  for (int j = 0; j < region.height; ++j) {
    for (int i = 0; i < region.width; ++i) {
      const Vector2d q_T = region.A * Vector2d(i + 0.5, j + 0.5) + region.b;
      const Vector2d q = R.inverse() * (q_T - pose.origin_T);
      const size_t k = static_cast<size_t>(j) * region.width + i;
      exact[k] = RayMeetsWall(q, Vector3d(centre_R.x(), centre_R.y(), C.z()), sx, sy, height, wx,
                              z0, z1, true);
      window[k] = !exact[k] && RayMeetsWall(q, Vector3d(centre_R.x(), centre_R.y(), C.z()), sx, sy,
                                            height, wx, z0, z1, false);
    }
  }
  // The window's pixels a pixel clear of its edge, and the outline's pixels (both masks').
  auto interior = [&](const std::vector<std::uint8_t>& m, int i, int j) {
    for (int dj = -1; dj <= 1; ++dj) {
      for (int di = -1; di <= 1; ++di) {
        if (!m[static_cast<size_t>(j + dj) * region.width + i + di]) return false;
      }
    }
    return true;
  };
  int window_px = 0, outline_px = 0;
  for (int j = 1; j + 1 < region.height; ++j) {
    for (int i = 1; i + 1 < region.width; ++i) {
      const size_t k = static_cast<size_t>(j) * region.width + i;
      window_px += interior(window, i, j);
      outline_px += exact[k] && !interior(exact, i, j);
    }
  }
  ASSERT_GT(window_px, 1000);  // about 6 x 12 mm of table
  auto project = [&](const PoseTemplate& with) {
    ProjectedSilhouette projected;
    ProjectSilhouette(with, pose, &C, region, &projected);
    EXPECT_EQ(projected.outside_px, 0);
    int differ = 0, in_window = 0;
    for (int j = 1; j + 1 < region.height; ++j) {
      for (int i = 1; i + 1 < region.width; ++i) {
        const size_t k = static_cast<size_t>(j) * region.width + i;
        differ += exact[k] != projected.mask[k];
        in_window += interior(window, i, j) && projected.mask[k];
      }
    }
    return std::pair{differ, in_window};
  };
  const auto [differ, in_window] = project(t);
  PoseTemplate filled = t;
  filled.gap_low_cmm.clear();
  filled.gap_high_cmm.clear();
  const auto [differ_filled, in_window_filled] = project(filled);
  std::printf(
      "wall with a window: %d px of window, outline %d px; %d px differ (%d in the "
      "window), filled in: %d (%d)\n",
      window_px, outline_px, differ, in_window, differ_filled, in_window_filled);
  EXPECT_EQ(in_window, 0);
  // Under half a pixel along every outline, the window's too.
  EXPECT_LT(differ, 0.5 * outline_px);
  EXPECT_EQ(in_window_filled, window_px);
}

// A region of 0.2 mm cells whose top-left corner shows table point (100, 80) mm.
RegionGeometry TableRegion(int width, int height) {
  RegionGeometry region;
  region.A << 0.2, 0, 0, -0.2;
  region.b = {100, 80};
  region.width = width;
  region.height = height;
  return region;
}

// A lattice kept in a store (a model index's) gives the projection that one built for it alone
// gives, pixel for pixel, wherever the pose is placed; the store builds it once per step.
TEST(ProjectionTest, AStoredLatticeProjectsAsAFreshOne) {
  const RegionGeometry region = TableRegion(450, 450);
  const Vector3d C(-60, 10, 500);
  const PoseTemplate t = LyingHexTemplate(30, 24, 8, /*underside=*/true);
  ColumnLatticeStore store;
  int compared = 0;
  for (const TablePose& pose : {TablePose{{145, 35}, 25 * kDeg}, TablePose{{170, 10}, -70 * kDeg},
                                TablePose{{120, 50}, 3 * kDeg}}) {
    ProjectedSilhouette fresh;
    ProjectedSilhouette stored;
    ProjectSilhouette(t, pose, &C, region, &fresh);
    ProjectSilhouette(t, pose, &C, region, &stored, &store);
    ASSERT_EQ(fresh.mask.size(), stored.mask.size());
    EXPECT_TRUE(fresh.mask == stored.mask);
    EXPECT_EQ(fresh.outside_px, stored.outside_px);
    EXPECT_EQ(fresh.samples, stored.samples);
    compared += std::count(fresh.mask.begin(), fresh.mask.end(), 1);
  }
  EXPECT_GT(compared, 3 * 20'000);
  const ColumnLattice& lattice = store.Get(t, 1);
  EXPECT_EQ(&lattice, &store.Get(t, 1));
  // The walls come tallest first (a projection stops at the first one too short to show).
  ASSERT_GT(lattice.walls.size(), 2u);
  for (size_t k = 1; k < lattice.walls.size(); ++k) {
    EXPECT_GE(lattice.walls[k - 1].high_cmm - lattice.walls[k - 1].low_cmm,
              lattice.walls[k].high_cmm - lattice.walls[k].low_cmm);
  }
}

// A reused projection clears only the last one's bounds, and leaves out the bounds test where
// the part stays inside the region. Projected again and again into one `out`, inside the
// region and across its edges, each mask is the one a fresh projection gives, every pixel it
// sets lies within its bounds, and the part cut off by an edge is counted outside. And a part
// inside (drawn without the test) casts, pixel for pixel, what it casts in a region that cuts
// it (drawn with it) where the two overlap.
TEST(ProjectionTest, AReusedProjectionIsAFreshOneAndStaysInItsBounds) {
  const RegionGeometry region = TableRegion(400, 360);
  const Vector3d C(-60, 10, 500);
  const PoseTemplate t = LyingHexTemplate(30, 24, 8, /*underside=*/true);
  ColumnLatticeStore store;
  ProjectedSilhouette reused;
  int clipped = 0;
  int inside = 0;
  for (const TablePose& pose : {TablePose{{140, 45}, 25 * kDeg}, TablePose{{104, 78}, -70 * kDeg},
                                TablePose{{138, 40}, -10 * kDeg}, TablePose{{176, 12}, 50 * kDeg},
                                TablePose{{145, 42}, 60 * kDeg}}) {
    ProjectedSilhouette fresh;
    ProjectSilhouette(t, pose, &C, region, &fresh, &store);
    ProjectSilhouette(t, pose, &C, region, &reused, &store);
    EXPECT_TRUE(fresh.mask == reused.mask);
    EXPECT_EQ(fresh.outside_px, reused.outside_px);
    const auto [x0, y0, x1, y1] = reused.bounds;
    int set = 0;
    int set_inside_bounds = 0;
    for (int y = 0; y < region.height; ++y) {
      for (int x = 0; x < region.width; ++x) {
        if (!reused.mask[static_cast<size_t>(y) * region.width + x]) continue;
        ++set;
        set_inside_bounds += x >= x0 && x < x1 && y >= y0 && y < y1;
      }
    }
    EXPECT_GT(set, 5'000);
    EXPECT_EQ(set_inside_bounds, set);
    (reused.outside_px > 0 ? clipped : inside) += 1;
  }
  EXPECT_EQ(clipped, 2);  // the two placed across the region's edges
  EXPECT_EQ(inside, 3);

  // The region's left 150 columns (30 mm) cut off: the same table grid, from x = 130 mm.
  RegionGeometry cut = region;
  cut.b = region.b + region.A * Vector2d(150, 0);
  cut.width = region.width - 150;
  const TablePose pose{{140, 45}, 25 * kDeg};
  ProjectedSilhouette whole;
  ProjectedSilhouette part;
  ProjectSilhouette(t, pose, &C, region, &whole, &store);
  ProjectSilhouette(t, pose, &C, cut, &part, &store);
  ASSERT_EQ(whole.outside_px, 0);
  ASSERT_GT(part.outside_px, 100);  // its left end
  int overlap_set = 0;
  int differ = 0;
  for (int y = 0; y < cut.height; ++y) {
    for (int x = 0; x < cut.width; ++x) {
      const bool in_whole = whole.mask[static_cast<size_t>(y) * region.width + x + 150] != 0;
      const bool in_part = part.mask[static_cast<size_t>(y) * cut.width + x] != 0;
      overlap_set += in_whole;
      differ += in_whole != in_part;
    }
  }
  EXPECT_GT(overlap_set, 5'000);
  EXPECT_LE(differ, 2);  // the grids' origins differ by rounding only
}

// The identity the projection relies on: the camera sees a point at height z at the pixel of
// the table point on the same ray from its centre, lens distortion included.
TEST(ProjectionTest, ACameraSeesAPointWhereItsRayMeetsTheTable) {
  testing::CellCamera cell;
  cell.intrinsics = {2500, 2500, 639.5, 479.5};
  cell.distortion = {-0.2, 0.05, 0, 0};
  cell.X_CT = testing::CameraOverTable(500, 10, 30);
  const auto camera = CameraModel::Create(testing::PerspectiveCalibration(cell));
  ASSERT_TRUE(camera.ok()) << camera.status();
  const Vector3d C = *camera->CameraCentre_T();
  for (const Vector3d& X : {Vector3d(40, -30, 0), Vector3d(-70, 50, 25), Vector3d(90, 60, 60)}) {
    const Vector2d q = C.head<2>() + (X.head<2>() - C.head<2>()) * C.z() / (C.z() - X.z());
    EXPECT_LT((camera->PixelOfPoint(X) - camera->PixelOfTable(q)).norm(), 1e-6) << X.transpose();
  }
}

class PerspectiveMatchTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    bracket_ = new testing::RenderedPart(testing::RenderMesh(testing::LBracket(50, 30, 5, 20)));
    tall_ = new testing::RenderedPart(testing::RenderMesh(testing::Box(18, 14, 45)));
    roller_ = new testing::RenderedPart(testing::RenderMesh(testing::Cylinder(8, 40, 96)));
  }
  static void TearDownTestSuite() {
    delete bracket_;
    delete tall_;
    delete roller_;
  }

  struct Truth {
    const testing::RenderedPart* part;
    int pose;
    double x, y, theta;
  };

  static Eigen::Isometry3d X_TM(const Truth& truth) {
    const auto& pose = truth.part->analysis.poses.poses[static_cast<size_t>(truth.pose)];
    return Eigen::Translation3d(truth.x, truth.y, 0) *
           Eigen::AngleAxisd(truth.theta, Vector3d::UnitZ()) * pose.X_RM;
  }

  // The frame and empty table of a camera 500 mm up (0.2 mm per pixel), tilted `tilt_deg`,
  // with barrel distortion k1, and the match of the frame.
  MatchResult Match(const std::vector<Truth>& truths, double tilt_deg, double k1) {
    testing::CellCamera cell;
    cell.intrinsics = {2500, 2500, 639.5, 479.5};
    cell.distortion = {k1, 0, 0, 0};
    cell.X_CT = testing::CameraOverTable(500, tilt_deg, 30);
    auto camera = CameraModel::Create(testing::PerspectiveCalibration(cell));
    EXPECT_TRUE(camera.ok()) << camera.status();
    testing::CellScene scene;
    scene.gradient_per_mm = {0.0008, -0.0005};
    testing::CellImaging imaging;
    imaging.noise_sigma = 1.5;
    const testing::CellFrame empty = testing::RenderCellFrame(cell, scene, imaging);
    for (const Truth& truth : truths) {
      scene.parts.push_back({&truth.part->analysis.loaded.mesh, X_TM(truth), 0.3});
    }
    imaging.gain = 1.04;
    imaging.seed = 2;
    const testing::CellFrame frame = testing::RenderCellFrame(cell, scene, imaging);
    IndexSnapshot snapshot;
    snapshot.models["m_bracket"] =
        std::make_shared<ModelIndex>(testing::IndexOf(*bracket_, "m_bracket"));
    snapshot.models["m_tall"] = std::make_shared<ModelIndex>(testing::IndexOf(*tall_, "m_tall"));
    snapshot.models["m_roller"] =
        std::make_shared<ModelIndex>(testing::IndexOf(*roller_, "m_roller"));
    MatchOptions options;
    options.background = GrayView(empty.image);
    auto result = MatchFrame(snapshot, *camera, GrayView(frame.image), options);
    if (!result.ok()) return MatchResult{};
    for (const UnmatchedBlob& u : result->unmatched) {
      std::printf("unmatched at (%d, %d) %d x %d px: %s, best score %.3f\n", u.bbox_px[0],
                  u.bbox_px[1], u.bbox_px[2], u.bbox_px[3], u.reason.c_str(), u.best_score);
    }
    std::printf("matched %zu parts in %.1f ms (segment %.1f, measure %.1f, classify %.1f)\n",
                result->parts.size(), result->timing.total_ms, result->timing.segment_ms,
                result->timing.measure_ms, result->timing.classify_ms);
    // To look at a frame that fails: POSEDB_DUMP_FRAME=/tmp/frame.png.
    if (const char* dump = std::getenv("POSEDB_DUMP_FRAME")) {
      std::ofstream(dump) << *core::EncodePng(frame.image);
    }
    return *result;
  }

  // The COM error (mm, in the table plane) of the reported part nearest the truth, and
  // whether it is the right model and pose (or declared ambiguous with it).
  static void Expect(const MatchResult& result, const Truth& truth, const char* model,
                     double max_com_mm) {
    const auto& pose = truth.part->analysis.poses.poses[static_cast<size_t>(truth.pose)];
    const Vector3d com = X_TM(truth) * truth.part->analysis.mass.center_of_mass_mm;
    const PartMatch* nearest = nullptr;
    double error = 1e9;
    for (const PartMatch& p : result.parts) {
      const Eigen::Affine3d T(p.T_world);
      const double e = (T * truth.part->analysis.mass.center_of_mass_mm - com).head<2>().norm();
      if (e < error) {
        error = e;
        nearest = &p;
      }
    }
    ASSERT_NE(nearest, nullptr) << "nothing found near " << com.transpose();
    SCOPED_TRACE(std::string(model) + " pose " + std::to_string(pose.index));
    EXPECT_EQ(nearest->model_id, model);
    const bool right =
        nearest->pose_index == pose.index ||
        std::count(nearest->ambiguous_with.begin(), nearest->ambiguous_with.end(), pose.index) > 0;
    EXPECT_TRUE(right) << "answered pose " << nearest->pose_index;
    EXPECT_LT(error, max_com_mm) << "score " << nearest->score << " scale " << nearest->scale;
    if (nearest->pose_index == pose.index && nearest->symmetry_order != 0) {
      // The angle, modulo the part's own symmetry in this pose.
      const double period = 360.0 / nearest->symmetry_order;
      const double d = std::remainder(nearest->theta_deg - truth.theta / kDeg, period);
      EXPECT_LT(std::abs(d), 1.0) << "theta " << nearest->theta_deg;
    }
    std::printf("%s pose %d at (%.0f, %.0f): COM error %.3f mm, score %.3f, scale %.3f\n", model,
                pose.index, truth.x, truth.y, error, nearest->score, nearest->scale);
  }

  static int PoseTallerThan(const testing::RenderedPart& part, double mm) {
    for (size_t i = 0; i < part.pose_renders.size(); ++i) {
      if (part.pose_renders[i].top_height_mm > mm) return static_cast<int>(i);
    }
    return 0;
  }

  static int LowestPose(const testing::RenderedPart& part) {
    int lowest = 0;
    for (size_t i = 0; i < part.pose_renders.size(); ++i) {
      if (part.pose_renders[i].top_height_mm <
          part.pose_renders[static_cast<size_t>(lowest)].top_height_mm) {
        lowest = static_cast<int>(i);
      }
    }
    return lowest;
  }

  static int HighestPose(const testing::RenderedPart& part) {
    int highest = 0;
    for (size_t i = 0; i < part.pose_renders.size(); ++i) {
      if (part.pose_renders[i].top_height_mm >
          part.pose_renders[static_cast<size_t>(highest)].top_height_mm) {
        highest = static_cast<int>(i);
      }
    }
    return highest;
  }

  static testing::RenderedPart* bracket_;
  static testing::RenderedPart* tall_;
  static testing::RenderedPart* roller_;
};

testing::RenderedPart* PerspectiveMatchTest::bracket_ = nullptr;
testing::RenderedPart* PerspectiveMatchTest::tall_ = nullptr;
testing::RenderedPart* PerspectiveMatchTest::roller_ = nullptr;

// A flat bracket and a 45 mm tall block standing upright, both far off the optical axis where
// the block's side walls show: each found with its model and pose, its COM within 0.3 mm.
TEST_F(PerspectiveMatchTest, TallAndFlatPartsOffAxisAreLocated) {
  const int flat = LowestPose(*bracket_);
  const int upright = PoseTallerThan(*tall_, 40);
  const std::vector<Truth> truths = {{bracket_, flat, -60, 40, 20 * kDeg},
                                     {tall_, upright, 70, -45, 35 * kDeg}};
  const MatchResult result = Match(truths, 2.5, -0.15);
  EXPECT_EQ(result.parts.size(), 2u);
  Expect(result, truths[0], "m_bracket", 0.3);
  Expect(result, truths[1], "m_tall", 0.3);
}

// A camera tilted 10 degrees with strong barrel distortion (k1 -0.25): the bracket standing on
// its long edge (its tallest pose), the block on its side, and a 16 mm roller on its side whose
// shading darkens towards its outline, near the frame's corners.
TEST_F(PerspectiveMatchTest, StrongTiltAndDistortionNearTheCorners) {
  const std::vector<Truth> truths = {{bracket_, HighestPose(*bracket_), 75, 55, -50 * kDeg},
                                     {tall_, LowestPose(*tall_), -85, -50, 10 * kDeg},
                                     {roller_, LowestPose(*roller_), -80, 55, 70 * kDeg}};
  const MatchResult result = Match(truths, 10, -0.25);
  EXPECT_EQ(result.parts.size(), 3u);
  Expect(result, truths[0], "m_bracket", 0.3);
  Expect(result, truths[1], "m_tall", 0.3);
  // The roller's lower half is narrower than the columns under its top surface that the
  // projection assumes (an undercut): its predicted silhouette bulges on the side facing the
  // camera by up to r (1 - cos) of the walls' sweep, so it is located to 0.4 mm, not 0.3.
  Expect(result, truths[2], "m_roller", 0.4);
}

}  // namespace
}  // namespace posedb::vision
