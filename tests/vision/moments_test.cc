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

// The mask's moments come from runs of set pixels and tables of column powers: they must be
// the per-pixel sums, for rows of several runs (an L with holes, a ring), a single pixel, a
// row that is set to its last pixel, and inside a larger image (stride and offset).
TEST(MomentsTest, MaskMomentsFromRunsEqualThePixelSums) {
  cv::Mat mask(90, 120, CV_8U, cv::Scalar(0));
  const cv::Mat l = DrawL(23, 60, 45, 90) > 0.5f;  // 90 x 90
  l.copyTo(mask(cv::Rect(0, 0, 90, 90)));
  cv::circle(mask, {100, 30}, 15, cv::Scalar(7), 4);  // a ring: two runs per row, value 7
  cv::rectangle(mask, {40, 40}, {50, 52}, cv::Scalar(0), cv::FILLED);  // a hole in the L
  mask.at<std::uint8_t>(85, 3) = 1;                                    // a lone pixel
  mask.row(70).colRange(110, 120).setTo(1);                            // set to the row's end
  cv::Mat weights;
  mask.convertTo(weights, CV_32F);
  weights = cv::min(weights, 1.0f);
  const cv::Rect roi(2, 1, 118, 88);
  const cv::Mat mask_roi = mask(roi), weight_roi = weights(roi);
  for (int order : {0, 2, 6, kMaxMomentOrder}) {
    const Silhouette runs = MomentsOfMask(mask_roi.ptr<std::uint8_t>(), roi.width, roi.height,
                                          static_cast<int>(mask.step1()), {2, 1}, order);
    const Silhouette pixels = MomentsOf(weight_roi.ptr<float>(), roi.width, roi.height,
                                        static_cast<int>(weights.step1()), {2, 1}, order);
    EXPECT_EQ(runs.area, pixels.area) << order;
    EXPECT_NEAR((runs.centroid - pixels.centroid).norm(), 0, 1e-12) << order;
    for (int k = 0; k <= kMaxMomentOrder; ++k) {
      EXPECT_LT(std::abs(runs.c[k] - pixels.c[k]), 1e-9 * std::max(1.0, std::abs(pixels.c[k])))
          << "order " << order << " k " << k;
    }
  }
  const cv::Mat empty(5, 5, CV_8U, cv::Scalar(0));
  EXPECT_EQ(MomentsOfMask(empty.ptr<std::uint8_t>(), 5, 5, 5, {0, 0}, 4).area, 0);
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
