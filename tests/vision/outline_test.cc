// The outline a matched part is drawn with (vision/outline.h) against a box's closed form: its
// eight corners through a pinhole camera (cv::projectPoints), their convex hull.
#include "vision/outline.h"

#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/vision/synthetic.h"

namespace posedb::vision {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kDeg = M_PI / 180;

using testing::BoxTemplate;

// The box's corners at z = 0 and z = height_mm, placed at `pose` on the table.
std::vector<Vector3d> BoxCorners(double sx, double sy, double height_mm, const TablePose& pose) {
  std::vector<Vector3d> corners;
  const Eigen::Rotation2Dd R(pose.theta);
  for (double z : {0.0, height_mm}) {
    for (const Vector2d& c : {Vector2d(-sx / 2, -sy / 2), Vector2d(sx / 2, -sy / 2),
                              Vector2d(sx / 2, sy / 2), Vector2d(-sx / 2, sy / 2)}) {
      const Vector2d p = pose.origin_T + R * c;
      corners.emplace_back(p.x(), p.y(), z);
    }
  }
  return corners;
}

std::vector<cv::Point2f> Polygon(const std::vector<Vector2d>& points) {
  std::vector<cv::Point2f> out;
  for (const Vector2d& p : points) out.emplace_back(p.x(), p.y());
  return out;
}

// Every vertex of each polygon lies within tolerance_px of the other's boundary.
void ExpectSameOutline(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b,
                       double tolerance_px) {
  for (const cv::Point2f& p : a) {
    EXPECT_LE(std::abs(cv::pointPolygonTest(b, p, /*measureDist=*/true)), tolerance_px)
        << "(" << p.x << ", " << p.y << ")";
  }
  for (const cv::Point2f& p : b) {
    EXPECT_LE(std::abs(cv::pointPolygonTest(a, p, /*measureDist=*/true)), tolerance_px)
        << "(" << p.x << ", " << p.y << ")";
  }
}

TEST(ProjectedOutlineTest, ATallBoxThroughATiltedPinholeIsItsCornersHull) {
  // 1280 x 960, 500 mm above the table, tilted 12 degrees about the table's x axis.
  CameraCalibration c;
  c.mapping = TableMapping::kPerspective;
  c.intrinsics = Intrinsics{1400, 1400, 639.5, 479.5};
  const Eigen::Matrix3d R_CT =
      (Eigen::AngleAxisd(12 * kDeg, Vector3d::UnitX()) * Eigen::AngleAxisd(M_PI, Vector3d::UnitX()))
          .toRotationMatrix();
  const Vector3d centre_T(-30, 40, 500);
  c.X_CT.linear() = R_CT;
  c.X_CT.translation() = -R_CT * centre_T;
  const auto camera = CameraModel::Create(c);
  ASSERT_TRUE(camera.ok()) << camera.status().message();
  ASSERT_TRUE(camera->CameraCentre_T().has_value());

  const PoseTemplate t = BoxTemplate(30, 20, 40, 8);
  const TablePose pose{{60, -35}, 25 * kDeg};
  const auto outline = ProjectedOutlinePx(t, pose, *camera);
  ASSERT_TRUE(outline.ok()) << outline.status().message();
  ASSERT_GE(outline->size(), 4u);
  EXPECT_LE(outline->size(), 200u);

  // The closed form: cv::projectPoints of the eight corners (OpenCV's pixel centres are at
  // integers: + 0.5), their convex hull.
  std::vector<cv::Point3d> object;
  for (const Vector3d& p : BoxCorners(30, 20, 40, pose)) object.emplace_back(p.x(), p.y(), p.z());
  cv::Mat R_cv;
  cv::eigen2cv(Eigen::Matrix3d(R_CT), R_cv);
  cv::Mat rvec;
  cv::Rodrigues(R_cv, rvec);
  const Vector3d t_CT = c.X_CT.translation();
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << t_CT.x(), t_CT.y(), t_CT.z());
  const cv::Mat K = (cv::Mat_<double>(3, 3) << 1400, 0, 639.5, 0, 1400, 479.5, 0, 0, 1);
  std::vector<cv::Point2d> projected;
  cv::projectPoints(object, rvec, tvec, K, cv::noArray(), projected);
  std::vector<cv::Point2f> corners;
  for (const cv::Point2d& p : projected) corners.emplace_back(p.x + 0.5, p.y + 0.5);
  std::vector<cv::Point2f> hull;
  cv::convexHull(corners, hull);
  ExpectSameOutline(Polygon(*outline), hull, 1.0);

  // With a lattice store, as the server outlines frame after frame: the same points, built once.
  ColumnLatticeStore lattices;
  OutlineOptions stored;
  stored.lattices = &lattices;
  for (int k = 0; k < 2; ++k) {
    const auto again = ProjectedOutlinePx(t, pose, *camera, stored);
    ASSERT_TRUE(again.ok()) << again.status().message();
    EXPECT_EQ(*again, *outline) << "outline " << k << " from the stored lattice";
  }
}

TEST(ProjectedOutlineTest, AScaleCameraShowsTheFootprint) {
  // 0.25 mm per pixel, the table origin at pixel (640, 480), no centre: the footprint.
  CameraCalibration c;
  c.mapping = TableMapping::kScale;
  c.mm_per_px = 0.25;
  c.origin_px = {640, 480};
  const auto camera = CameraModel::Create(c);
  ASSERT_TRUE(camera.ok());
  ASSERT_FALSE(camera->CameraCentre_T().has_value());
  const PoseTemplate t = BoxTemplate(30, 20, 40, 8);
  const TablePose pose{{-20, 15}, -40 * kDeg};
  const auto outline = ProjectedOutlinePx(t, pose, *camera);
  ASSERT_TRUE(outline.ok());
  ASSERT_GE(outline->size(), 4u);
  std::vector<cv::Point2f> rectangle;
  for (int i = 0; i < 4; ++i) {
    const Vector2d p = camera->PixelOfTable(BoxCorners(30, 20, 0, pose)[i].head<2>());
    rectangle.emplace_back(p.x(), p.y());
  }
  ExpectSameOutline(Polygon(*outline), rectangle, 1.0);
}

TEST(ProjectedOutlineTest, AnEmptyTemplateHasNoOutline) {
  CameraCalibration c;
  c.mm_per_px = 0.25;
  const auto camera = CameraModel::Create(c);
  ASSERT_TRUE(camera.ok());
  const auto outline = ProjectedOutlinePx(PoseTemplate{}, TablePose{}, *camera);
  ASSERT_TRUE(outline.ok());
  EXPECT_TRUE(outline->empty());
}

}  // namespace
}  // namespace posedb::vision
