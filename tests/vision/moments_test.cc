// Complex moments: rotation covariance, blur invariance, the row-sum evaluation.
#include "vision/moments.h"

#include <cmath>
#include <complex>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace posedb::vision {
namespace {

// An L-shaped polygon (chiral) rotated by `angle_deg` (counter-clockwise, y up) about its
// reference point placed at pixel (cx, cy): each pixel's coverage integrated over 8 x 8
// samples, then optionally blurred.
cv::Mat DrawL(double angle_deg, double cx, double cy, int size = 200, double blur = 0) {
  const std::vector<cv::Point2d> shape = {{-30, -20}, {40, -20}, {40, -5},
                                          {-15, -5},  {-15, 30}, {-30, 30}};
  const double a = angle_deg * M_PI / 180;
  auto inside = [&](double x, double y) {  // x, y in the shape's frame
    bool in = false;
    for (size_t i = 0, j = shape.size() - 1; i < shape.size(); j = i++) {
      const cv::Point2d& p = shape[i];
      const cv::Point2d& q = shape[j];
      if ((p.y > y) != (q.y > y) && x < (q.x - p.x) * (y - p.y) / (q.y - p.y) + p.x) in = !in;
    }
    return in;
  };
  cv::Mat f(size, size, CV_32F, cv::Scalar(0));
  for (int v = 0; v < size; ++v) {
    for (int u = 0; u < size; ++u) {
      int hits = 0;
      for (int b = 0; b < 8; ++b) {
        for (int c = 0; c < 8; ++c) {
          const double X = u + (c + 0.5) / 8 - cx;
          const double Y = -(v + (b + 0.5) / 8 - cy);
          hits += inside(X * std::cos(a) + Y * std::sin(a), -X * std::sin(a) + Y * std::cos(a));
        }
      }
      f.at<float>(v, u) = hits / 64.0f;
    }
  }
  if (blur > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), blur);
  return f;
}

Silhouette Of(const cv::Mat& f) {
  return MomentsOf(f.ptr<float>(), f.cols, f.rows, f.cols, {0, 0}, kMaxMomentOrder);
}

TEST(MomentsTest, RowSumsEqualTheDirectDefinition) {
  const cv::Mat f = DrawL(17, 100, 100);
  const Silhouette s = Of(f);
  std::complex<double> direct[kMaxMomentOrder + 1] = {};
  for (int j = 0; j < f.rows; ++j) {
    for (int i = 0; i < f.cols; ++i) {
      const double w = f.at<float>(j, i);
      if (w == 0) continue;
      const std::complex<double> z(i + 0.5 - s.centroid.x(), -(j + 0.5 - s.centroid.y()));
      std::complex<double> p = w;
      for (int k = 0; k <= kMaxMomentOrder; ++k) {
        direct[k] += p;
        p *= z;
      }
    }
  }
  for (int k = 0; k <= kMaxMomentOrder; ++k) {
    EXPECT_LT(std::abs(s.c[k] - direct[k]), 1e-9 * std::max(1.0, std::abs(direct[k]))) << k;
  }
  EXPECT_NEAR(std::abs(s.c[1]), 0, 1e-6 * s.area);  // central
}

TEST(MomentsTest, RotationMultipliesByPhaseAndBlurChangesNothing) {
  const Silhouette a = Of(DrawL(0, 100, 100));
  const Silhouette b = Of(DrawL(35, 100.3, 99.6, 200, 1.2));
  EXPECT_NEAR(b.area, a.area, 1e-3 * a.area);
  // The centroid turns with the shape about its reference point (y up in the rotation).
  const double r = 35 * M_PI / 180;
  const double dx = a.centroid.x() - 100;
  const double dy = -(a.centroid.y() - 100);
  EXPECT_NEAR(b.centroid.x(), 100.3 + dx * std::cos(r) - dy * std::sin(r), 0.005);
  EXPECT_NEAR(b.centroid.y(), 99.6 - (dx * std::sin(r) + dy * std::cos(r)), 0.005);
  for (int k = 2; k <= 6; ++k) {
    const double angle = std::arg(b.c[k] / a.c[k]) / k * 180 / M_PI;
    const double period = 360.0 / k;
    const double d = std::remainder(angle - 35, period);
    EXPECT_LT(std::abs(d), 0.05) << "order " << k;
    EXPECT_NEAR(std::abs(b.c[k]) / std::abs(a.c[k]), 1.0, 0.01) << "order " << k;
  }
}

TEST(MomentsTest, NormalizedMagnitudesIgnoreScaleAndRotation) {
  const Silhouette a = Of(DrawL(0, 100, 100));
  const Silhouette b = Of(DrawL(80, 90, 110));
  const auto va = NormalizedMagnitudes(a.c, a.area, 6);
  const auto vb = NormalizedMagnitudes(b.c, b.area, 6);
  ASSERT_EQ(va.size(), 5u);
  for (size_t i = 0; i < va.size(); ++i) EXPECT_NEAR(va[i], vb[i], 0.01 * va[i] + 1e-6);
  EXPECT_NEAR(WrapPi(3 * M_PI), -M_PI, 1e-12);
  EXPECT_NEAR(WrapPi(-0.5), -0.5, 1e-12);
}

}  // namespace
}  // namespace posedb::vision
