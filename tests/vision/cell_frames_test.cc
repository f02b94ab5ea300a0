// The cell-frame synthesiser (tests/support/cell_frames.h) against the closed-form camera: a
// box's silhouette in the rendered mask lies where vision::CameraModel projects the box's edges
// and corners, and the shading is Lambert's under the scene's light.
#include "tests/support/cell_frames.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/support/shapes.h"
#include "vision/camera.h"

namespace posedb::testing {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kDeg = M_PI / 180;

// The mask's coverage (0 to 1) at continuous pixel p, bilinear between pixel centres.
double CoverageAt(const vision::GrayImage& mask, const Vector2d& p) {
  const double x = p.x() - 0.5;
  const double y = p.y() - 0.5;
  const int u = static_cast<int>(std::floor(x));
  const int v = static_cast<int>(std::floor(y));
  if (u < 0 || v < 0 || u + 1 >= mask.width || v + 1 >= mask.height) return 0;
  const double a = x - u;
  const double b = y - v;
  return ((1 - a) * (1 - b) * mask.at(u, v) + a * (1 - b) * mask.at(u + 1, v) +
          (1 - a) * b * mask.at(u, v + 1) + a * b * mask.at(u + 1, v + 1)) /
         255.0;
}

// Where the mask's coverage crosses one half along p + s * outward, s in [-3, 3] px; NaN when it
// does not.
double HalfCoverageOffset(const vision::GrayImage& mask, const Vector2d& p,
                          const Vector2d& outward) {
  constexpr double kStep = 0.02;
  double previous = CoverageAt(mask, p - 3 * outward);
  for (double s = -3 + kStep; s <= 3; s += kStep) {
    const double c = CoverageAt(mask, p + s * outward);
    if (previous >= 0.5 && c < 0.5) return s - kStep * (0.5 - c) / (previous - c);
    previous = c;
  }
  return std::nan("");
}

// A line through points (least squares, total): a point on it and its direction.
std::pair<Vector2d, Vector2d> FitLine(const std::vector<Vector2d>& points) {
  Vector2d mean = Vector2d::Zero();
  for (const Vector2d& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const Vector2d& p : points) scatter += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(scatter);
  return {mean, eigen.eigenvectors().col(1)};
}

Vector2d Intersection(const std::pair<Vector2d, Vector2d>& a,
                      const std::pair<Vector2d, Vector2d>& b) {
  Eigen::Matrix2d M;
  M.col(0) = a.second;
  M.col(1) = -b.second;
  const Vector2d t = M.inverse() * (b.first - a.first);
  return a.first + t.x() * a.second;
}

struct SilhouetteCase {
  double height_mm;
  double tilt_deg;
  double azimuth_deg;
  double k1;
};

class CellFramesTest : public ::testing::TestWithParam<SilhouetteCase> {};

TEST_P(CellFramesTest, BoxSilhouetteLiesOnTheClosedFormProjection) {
  const SilhouetteCase& c = GetParam();
  CellCamera camera;
  camera.intrinsics = {1180, 1183, 645.2, 476.9};
  camera.distortion = {c.k1, 0.1 * c.k1 * c.k1, 4e-4, -3e-4, 0};
  camera.X_CT = CameraOverTable(c.height_mm, c.tilt_deg, c.azimuth_deg, {0, 0}, 10);
  const auto model = vision::CameraModel::Create(PerspectiveCalibration(camera));
  ASSERT_TRUE(model.ok()) << model.status();

  // A box of 0.15 x 0.1 x 0.08 camera heights, away from the nadir so its sides show.
  const double s = c.height_mm / 600;
  const geometry::TriangleMesh box = Box(90 * s, 60 * s, 48 * s);
  CellScene scene;
  const Eigen::Isometry3d X_TM =
      Eigen::Translation3d(60 * s, -90 * s, 0) * Eigen::AngleAxisd(20 * kDeg, Vector3d::UnitZ());
  scene.parts.push_back({&box, X_TM, 0.3});
  scene.gradient_per_mm = {3e-4 / s, -2e-4 / s};
  CellImaging imaging;
  imaging.noise_sigma = 0;
  const CellFrame frame = RenderCellFrame(camera, scene, imaging);

  // The silhouette is the convex hull of the corners in the ideal (undistorted) image, each of
  // its sides a box edge; in the frame those edges are curves that PixelOfPoint traces.
  std::vector<Vector3d> corners_T;
  std::vector<cv::Point2f> ideal;
  for (int n = 0; n < 8; ++n) {
    corners_T.push_back(X_TM *
                        Vector3d((n & 1) ? 90 * s : 0, (n & 2) ? 60 * s : 0, (n & 4) ? 48 * s : 0));
    const Vector3d p_C = camera.X_CT * corners_T.back();
    ideal.emplace_back(static_cast<float>(p_C.x() / p_C.z()),
                       static_cast<float>(p_C.y() / p_C.z()));
  }
  std::vector<int> hull;
  cv::convexHull(ideal, hull);
  ASSERT_GE(hull.size(), 4u);
  Vector2d centre_px = Vector2d::Zero();
  for (int k : hull) centre_px += model->PixelOfPoint(corners_T[static_cast<size_t>(k)]);
  centre_px /= static_cast<double>(hull.size());

  // Along every silhouette edge: the mask's half-coverage boundary against the projection.
  const size_t n = hull.size();
  std::vector<std::vector<Vector2d>> near_start(n);  // measured boundary points per edge
  std::vector<std::vector<Vector2d>> near_end(n);
  double sum2 = 0;
  double worst = 0;
  int samples = 0;
  for (size_t e = 0; e < n; ++e) {
    const Vector3d a = corners_T[static_cast<size_t>(hull[e])];
    const Vector3d b = corners_T[static_cast<size_t>(hull[(e + 1) % n])];
    const double length_px = (model->PixelOfPoint(b) - model->PixelOfPoint(a)).norm();
    for (int i = 1; i < 100; ++i) {
      const double t = i / 100.0;
      const Vector2d p = model->PixelOfPoint(a + t * (b - a));
      const Vector2d tangent = (model->PixelOfPoint(a + (t + 1e-4) * (b - a)) -
                                model->PixelOfPoint(a + (t - 1e-4) * (b - a)))
                                   .normalized();
      Vector2d outward(tangent.y(), -tangent.x());
      if (outward.dot(p - centre_px) < 0) outward = -outward;
      const double along = t * length_px;
      if (along < 4 || length_px - along < 4) continue;  // the corners round the boundary
      const double offset = HalfCoverageOffset(frame.mask, p, outward);
      ASSERT_TRUE(std::isfinite(offset)) << "edge " << e << " t " << t;
      sum2 += offset * offset;
      worst = std::max(worst, std::abs(offset));
      ++samples;
      const Vector2d measured = p + offset * outward;
      if (along < 40) near_start[e].push_back(measured);
      if (length_px - along < 40) near_end[e].push_back(measured);
    }
  }
  ASSERT_GT(samples, 200);
  EXPECT_LT(std::sqrt(sum2 / samples), 0.1);
  EXPECT_LT(worst, 0.3);

  // Each silhouette corner: where lines fitted to the boundary next to it on its two edges meet.
  int corners_checked = 0;
  double worst_corner = 0;
  for (size_t e = 0; e < n; ++e) {
    const size_t previous = (e + n - 1) % n;
    if (near_start[e].size() < 5 || near_end[previous].size() < 5) continue;
    const Vector2d measured = Intersection(FitLine(near_end[previous]), FitLine(near_start[e]));
    const Vector2d predicted = model->PixelOfPoint(corners_T[static_cast<size_t>(hull[e])]);
    EXPECT_LT((measured - predicted).norm(), 0.5) << "corner " << hull[e];
    worst_corner = std::max(worst_corner, (measured - predicted).norm());
    ++corners_checked;
  }
  EXPECT_GE(corners_checked, 4);
  std::printf(
      "silhouette h=%g tilt=%g k1=%g: edge offset rms %.3f px, max %.3f px; %d corners, "
      "worst %.3f px\n",
      c.height_mm, c.tilt_deg, c.k1, std::sqrt(sum2 / samples), worst, corners_checked,
      worst_corner);

  // Lambert shading: the top face and the table away from the box, against the scene's light.
  const Vector3d top_T = X_TM * Vector3d(45 * s, 30 * s, 48 * s);
  const Vector2d top_px = model->PixelOfPoint(top_T);
  const double top = 0.3 * (scene.ambient + scene.light * scene.light_T.z()) *
                     (1 + scene.gradient_per_mm.dot(top_T.head<2>())) * imaging.white;
  EXPECT_NEAR(frame.image.at(static_cast<int>(top_px.x()), static_cast<int>(top_px.y())), top, 1.0);
  const Vector3d table_T(-150 * s, 120 * s, 0);
  const Vector2d table_px = model->PixelOfPoint(table_T);
  const double table = 0.75 * (scene.ambient + scene.light * scene.light_T.z()) *
                       (1 + scene.gradient_per_mm.dot(table_T.head<2>())) * imaging.white;
  EXPECT_NEAR(frame.image.at(static_cast<int>(table_px.x()), static_cast<int>(table_px.y())), table,
              1.0);
  EXPECT_EQ(frame.mask.at(static_cast<int>(top_px.x()), static_cast<int>(top_px.y())), 255);
  EXPECT_EQ(frame.mask.at(static_cast<int>(table_px.x()), static_cast<int>(table_px.y())), 0);
}

INSTANTIATE_TEST_SUITE_P(Cameras, CellFramesTest,
                         ::testing::Values(SilhouetteCase{600, 0, 0, 0},
                                           SilhouetteCase{600, 12, 30, -0.25},
                                           SilhouetteCase{1200, 15, 200, 0.25},
                                           SilhouetteCase{350, 8, 300, -0.15}));

TEST(CellImagingTest, ExposureScalesAndNoiseIsSeeded) {
  CellCamera camera;
  camera.width_px = 320;
  camera.height_px = 240;
  camera.intrinsics = {300, 300, 159.5, 119.5};
  camera.X_CT = CameraOverTable(500, 5, 0);
  CellScene scene;
  CellImaging imaging;
  imaging.noise_sigma = 0;
  const CellFrame base = RenderCellFrame(camera, scene, imaging);
  imaging.gain = 0.5;
  const CellFrame dim = RenderCellFrame(camera, scene, imaging);
  EXPECT_NEAR(dim.image.at(160, 120), 0.5 * base.image.at(160, 120), 1.0);
  imaging.gain = 1;
  imaging.noise_sigma = 2;
  imaging.seed = 7;
  const CellFrame a = RenderCellFrame(camera, scene, imaging);
  const CellFrame b = RenderCellFrame(camera, scene, imaging);
  EXPECT_EQ(a.image.pixels, b.image.pixels);
  double sum2 = 0;
  for (size_t i = 0; i < a.image.pixels.size(); ++i) {
    const double d = a.image.pixels[i] - base.image.pixels[i];
    sum2 += d * d;
  }
  EXPECT_NEAR(std::sqrt(sum2 / static_cast<double>(a.image.pixels.size())), 2.0, 0.1);
}

}  // namespace
}  // namespace posedb::testing
