// Camera models and calibrations: the scale mapping of docs/DESIGN.md section 5, homographies from
// point pairs and from a chessboard drawn with OpenCV, lens distortion, parallax, and the
// perspective camera against cv::projectPoints and the pinhole model worked by hand.
#include "vision/camera.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace posedb::vision {
namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kDeg = M_PI / 180;

Vector2d Apply(const Matrix3d& H, const Vector2d& p) {
  const Eigen::Vector3d q = H * Eigen::Vector3d(p.x(), p.y(), 1);
  return q.head<2>() / q.z();
}

// A table seen by a camera rotated 20 degrees about the vertical with a little perspective:
// table mm from pixel.
Matrix3d KnownHomography() {
  const double m = 0.3;  // mm per px
  const double c = std::cos(20 * M_PI / 180);
  const double s = std::sin(20 * M_PI / 180);
  Matrix3d H;
  // [x y]^T = m R(20 deg) [u - 400, -(v - 300)]^T, then a mild projective term.
  H << m * c, m * s, -m * c * 400 - m * s * 300,  //
      m * s, -m * c, -m * s * 400 + m * c * 300,  //
      2e-6, -1e-6, 1;
  return H;
}

TEST(CameraModelTest, ScaleMappingFollowsTheDesignFormula) {
  CameraCalibration c;
  c.mm_per_px = 0.25;
  c.origin_px = {320, 240};
  const auto camera = CameraModel::Create(c);
  ASSERT_TRUE(camera.ok()) << camera.status();
  // Table point (x, y) is at pixel (u0 + x / mm_per_px, v0 - y / mm_per_px).
  const Vector2d px = camera->PixelOfTable({10, 5});
  EXPECT_NEAR(px.x(), 360, 1e-9);
  EXPECT_NEAR(px.y(), 220, 1e-9);
  const Vector2d back = camera->TableOfPixel(px);
  EXPECT_NEAR(back.x(), 10, 1e-9);
  EXPECT_NEAR(back.y(), 5, 1e-9);
  const Eigen::Matrix2d J = camera->Jacobian({100, 100});
  EXPECT_NEAR(J(0, 0), 0.25, 1e-9);
  EXPECT_NEAR(J(1, 1), -0.25, 1e-9);
  EXPECT_NEAR(J(0, 1), 0, 1e-9);
}

TEST(CameraModelTest, InvalidCalibrationsNameTheirField) {
  CameraCalibration c;
  c.mm_per_px = 0;
  EXPECT_EQ(ValidateCalibration(c).reason(), "mm_per_px");
  c.mm_per_px = 0.1;
  c.distortion = {0.1, 0.01, 0, 0};
  EXPECT_EQ(ValidateCalibration(c).reason(), "distortion");  // needs intrinsics
  c.intrinsics = Intrinsics{800, 800, 320, 240};
  EXPECT_TRUE(ValidateCalibration(c).ok());
  c.distortion = {0.1, 0.01, 0};
  EXPECT_EQ(ValidateCalibration(c).reason(), "distortion");
  c.distortion.clear();
  c.height_mm = -1;
  EXPECT_EQ(ValidateCalibration(c).reason(), "height_mm");
  c.height_mm = 0;
  c.X_WT.matrix()(0, 0) = 2;
  EXPECT_EQ(ValidateCalibration(c).reason(), "T_cam_table");
  CameraCalibration h;
  h.mapping = TableMapping::kHomography;
  h.H_TP = Matrix3d::Zero();
  EXPECT_EQ(ValidateCalibration(h).code(), core::StatusCode::kInvalidArgument);
  EXPECT_EQ(ValidateCalibration(h).reason(), "homography");
}

TEST(CameraModelTest, DistortionRoundTripsAndBendsStraightLines) {
  CameraCalibration c;
  c.mm_per_px = 0.2;
  c.origin_px = {640, 480};
  c.intrinsics = Intrinsics{1000, 1000, 640, 480};
  c.distortion = {-0.2, 0.05, 0.001, -0.0005, 0.0};
  const auto camera = CameraModel::Create(c);
  ASSERT_TRUE(camera.ok());
  for (const Vector2d& p_T : {Vector2d(0, 0), Vector2d(100, 50), Vector2d(-120, 90)}) {
    const Vector2d px = camera->PixelOfTable(p_T);
    EXPECT_LT((camera->TableOfPixel(px) - p_T).norm(), 1e-6) << p_T.transpose();
  }
  // Barrel distortion pulls a corner point towards the centre.
  const Vector2d ideal(640 + 500, 480 + 400);
  const Vector2d distorted = camera->PixelOfTable(camera->TableOfPixel(ideal));
  EXPECT_NEAR(distorted.x(), ideal.x(), 1e-6);
  CameraCalibration undistorted = c;
  undistorted.distortion.clear();
  const auto plain = CameraModel::Create(undistorted);
  const Vector2d corner_T = plain->TableOfPixel(ideal);
  EXPECT_LT((camera->PixelOfTable(corner_T) - Vector2d(640, 480)).norm(),
            (ideal - Vector2d(640, 480)).norm() - 20);
}

TEST(HomographyTest, PointPairsRecoverTheKnownMapping) {
  const Matrix3d H = KnownHomography();
  std::vector<Vector2d> px;
  std::vector<Vector2d> mm;
  for (double u : {50.0, 400.0, 750.0}) {
    for (double v : {40.0, 300.0, 560.0}) {
      px.emplace_back(u, v);
      mm.push_back(Apply(H, px.back()));
    }
  }
  const auto fit = HomographyFromPoints(px, mm);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_LT(fit->rms_mm, 1e-4);
  for (const Vector2d& p : {Vector2d(123, 456), Vector2d(700, 20), Vector2d(10, 590)}) {
    EXPECT_LT((Apply(fit->H_TP, p) - Apply(H, p)).norm(), 1e-4);
  }
  // Exactly 4 points determine it too.
  std::vector<Vector2d> px4 = {{0, 0}, {800, 0}, {800, 600}, {0, 600}};
  std::vector<Vector2d> mm4;
  for (const auto& p : px4) mm4.push_back(Apply(H, p));
  const auto fit4 = HomographyFromPoints(px4, mm4);
  ASSERT_TRUE(fit4.ok()) << fit4.status();
  EXPECT_LT((Apply(fit4->H_TP, {400, 300}) - Apply(H, {400, 300})).norm(), 1e-4);
}

TEST(HomographyTest, NoisyPointsFitInTheLeastSquaresSense) {
  const Matrix3d H = KnownHomography();
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.05);  // mm
  std::vector<Vector2d> px;
  std::vector<Vector2d> mm;
  for (int i = 0; i < 40; ++i) {
    px.emplace_back(20 + 19.0 * i, 30 + (i * 37) % 540);
    mm.push_back(Apply(H, px.back()) + Vector2d(noise(rng), noise(rng)));
  }
  const auto fit = HomographyFromPoints(px, mm);
  ASSERT_TRUE(fit.ok());
  EXPECT_GT(fit->rms_mm, 0.02);
  EXPECT_LT(fit->rms_mm, 0.08);
  EXPECT_LT((Apply(fit->H_TP, {400, 300}) - Apply(H, {400, 300})).norm(), 0.05);
}

TEST(HomographyTest, TooFewOrCollinearPointsAreRefused) {
  std::vector<Vector2d> px = {{0, 0}, {1, 0}, {0, 1}};
  std::vector<Vector2d> mm = {{0, 0}, {1, 0}, {0, 1}};
  EXPECT_EQ(HomographyFromPoints(px, mm).status().reason(), "points");
  px = {{0, 0}, {1, 1}, {2, 2}, {3, 3}, {4, 4}};
  mm = {{0, 0}, {1, 0}, {0, 1}, {1, 1}, {2, 2}};
  EXPECT_EQ(HomographyFromPoints(px, mm).status().code(), core::StatusCode::kInvalidArgument);
  EXPECT_EQ(HomographyFromPoints(px, std::vector<Vector2d>(2)).status().reason(), "points");
}

// Draws a chessboard of `cols` x `rows` inner corners and `square_mm` squares on the table as
// the camera of `H_TP` sees it: every pixel is sampled 4 x 4 times at its table position.
GrayImage DrawChessboard(const Matrix3d& H_TP, int width, int height, int cols, int rows,
                         double square_mm, const Vector2d& board_origin_T) {
  GrayImage image(width, height);
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      int white = 0;
      for (int b = 0; b < 4; ++b) {
        for (int a = 0; a < 4; ++a) {
          const Vector2d p = Apply(H_TP, {u + (a + 0.5) / 4, v + (b + 0.5) / 4}) - board_origin_T;
          // Squares from -1 to cols along x and from -rows to 1 along y (y up): the inner
          // corners are at (i, -j) * square for i < cols, j < rows.
          const double x = p.x() / square_mm;
          const double y = -p.y() / square_mm;
          const bool on_board = x > -1 && x < cols && y > -1 && y < rows;
          const bool dark =
              ((static_cast<int>(std::floor(x)) + static_cast<int>(std::floor(y))) & 1) != 0;
          white += on_board ? (dark ? 0 : 1) : 1;
        }
      }
      image.at(u, v) = static_cast<std::uint8_t>(30 + 200 * white / 16);
    }
  }
  cv::Mat mat(height, width, CV_8UC1, image.pixels.data());
  cv::GaussianBlur(mat, mat, cv::Size(0, 0), 0.7);
  return image;
}

TEST(ChessboardTest, RenderedChessboardRecoversTheKnownMapping) {
  const Matrix3d H = KnownHomography();
  const Vector2d origin_T(-40, 25);
  const GrayImage image = DrawChessboard(H, 800, 600, 9, 6, 12.0, origin_T);
  const auto fit = CalibrateChessboard(image, 9, 6, 12.0);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_EQ(fit->corners_px.size(), 54u);
  EXPECT_LT(fit->homography.rms_mm, 0.02);
  EXPECT_NEAR(fit->square_px, 12.0 / 0.3, 1.5);
  // The fitted table frame is the board's: the known mapping shifted to the board origin (the
  // corner nearest the image's top-left) and possibly turned by a multiple of 90 degrees; it
  // must be right-handed (not mirrored) and agree everywhere on the board to 0.05 mm in
  // distances and angles.
  const Vector2d a_px(250, 200), b_px(560, 420), c_px(300, 480);
  auto fitted = [&](const Vector2d& p) { return Apply(fit->homography.H_TP, p); };
  auto known = [&](const Vector2d& p) { return Apply(H, p); };
  EXPECT_NEAR((fitted(a_px) - fitted(b_px)).norm(), (known(a_px) - known(b_px)).norm(), 0.05);
  EXPECT_NEAR((fitted(a_px) - fitted(c_px)).norm(), (known(a_px) - known(c_px)).norm(), 0.05);
  const Vector2d fa = fitted(b_px) - fitted(a_px), fc = fitted(c_px) - fitted(a_px);
  const Vector2d ka = known(b_px) - known(a_px), kc = known(c_px) - known(a_px);
  const double fitted_cross = fa.x() * fc.y() - fa.y() * fc.x();
  const double known_cross = ka.x() * kc.y() - ka.y() * kc.x();
  EXPECT_GT(fitted_cross * known_cross, 0) << "the fitted frame is mirrored";
  // The origin is a board corner: some inner corner maps to (0, 0) in the known frame's
  // board coordinates, i.e. the fitted origin is one of the board's four extreme corners.
  const Vector2d origin_px = fit->corners_px.front();
  const Vector2d origin_board = (known(origin_px) - origin_T) / 12.0;
  const bool extreme_x = std::abs(origin_board.x()) < 0.01 || std::abs(origin_board.x() - 8) < 0.01;
  const bool extreme_y = std::abs(origin_board.y()) < 0.01 || std::abs(origin_board.y() + 5) < 0.01;
  EXPECT_TRUE(extreme_x && extreme_y) << origin_board.transpose();
  EXPECT_LT(fitted(origin_px).norm(), 0.02);
}

TEST(ChessboardTest, AnImageWithoutTheBoardIsNotFound) {
  GrayImage blank(320, 240, 128);
  const auto fit = CalibrateChessboard(blank, 9, 6, 10.0);
  EXPECT_EQ(fit.status().code(), core::StatusCode::kInvalidContent);
  EXPECT_EQ(fit.status().reason(), "chessboard_not_found");
  EXPECT_EQ(CalibrateChessboard(blank, 1, 6, 10.0).status().reason(), "pattern");
}

TEST(ParallaxTest, ATwentyMillimetrePartTwoHundredOffCentreIsCorrected) {
  // A camera 800 mm up sees the top of a 20 mm part that lies 200 mm off-centre at
  // 200 * 800 / 780 = 205.1 mm: about 5 mm off. Corrected with the part's height, it is back.
  const Vector2d nadir(10, -5);
  const Vector2d seen = nadir + Vector2d(200, 0) * (800.0 / 780.0);
  EXPECT_NEAR((seen - nadir).norm() - 200, 5.13, 0.01);
  const Vector2d corrected = ParallaxCorrected(seen, nadir, 800, 20);
  EXPECT_NEAR(corrected.x(), nadir.x() + 200, 1e-9);
  EXPECT_NEAR(corrected.y(), nadir.y(), 1e-9);
  EXPECT_EQ(ParallaxCorrected(seen, nadir, 0, 20), seen);  // height unknown: unchanged
}

// A camera whose centre is height_mm above the table, its optical axis tilt_deg from straight
// down towards azimuth_deg, meeting the table at target_T; image right along table +x and image
// down along table -y at tilt 0 (as the synthesiser's CameraOverTable, written again here).
Isometry3d CameraPose(double height_mm, double tilt_deg, double azimuth_deg,
                      const Vector2d& target_T = Vector2d::Zero()) {
  const double t = tilt_deg * kDeg;
  const double a = azimuth_deg * kDeg;
  const Vector3d z_C(std::sin(t) * std::cos(a), std::sin(t) * std::sin(a), -std::cos(t));
  const Vector3d x_C = (Vector3d::UnitX() - z_C.x() * z_C).normalized();
  Isometry3d X_TC = Isometry3d::Identity();
  X_TC.linear().col(0) = x_C;
  X_TC.linear().col(1) = z_C.cross(x_C);
  X_TC.linear().col(2) = z_C;
  X_TC.translation() = Vector3d(target_T.x(), target_T.y(), 0) - z_C * (height_mm / std::cos(t));
  return X_TC.inverse();
}

// The pinhole and OpenCV's lens model (k1, k2, p1, p2, k3), by hand: the continuous pixel (half
// a pixel past OpenCV's) where p_T is seen.
Vector2d HandProjection(const Intrinsics& k, const std::vector<double>& d, const Isometry3d& X_CT,
                        const Vector3d& p_T) {
  const Vector3d p_C = X_CT * p_T;
  const double x = p_C.x() / p_C.z();
  const double y = p_C.y() / p_C.z();
  const double r2 = x * x + y * y;
  const double radial = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
  const double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  return {k.fx * xd + k.cx + 0.5, k.fy * yd + k.cy + 0.5};
}

// cv::projectPoints of p_T, moved to continuous pixels.
Vector2d OpenCvProjection(const Intrinsics& k, const std::vector<double>& d, const Isometry3d& X_CT,
                          const Vector3d& p_T) {
  cv::Mat R(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = X_CT.linear()(r, c);
  }
  cv::Mat rvec;
  cv::Rodrigues(R, rvec);
  const cv::Vec3d tvec(X_CT.translation().x(), X_CT.translation().y(), X_CT.translation().z());
  const cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  std::vector<cv::Point2d> out;
  cv::projectPoints(std::vector<cv::Point3d>{{p_T.x(), p_T.y(), p_T.z()}}, rvec, tvec, K,
                    cv::Mat(d, true), out);
  return {out[0].x + 0.5, out[0].y + 0.5};
}

constexpr int kCellWidth = 1280;
constexpr int kCellHeight = 960;
const Intrinsics kCellLens{1150, 1152, 643.2, 478.9};

// A cell camera: 1280 x 960, barrel or pincushion k1 with a little k2, tangential terms.
CameraCalibration CellCalibration(double height_mm, double tilt_deg, double azimuth_deg,
                                  double k1) {
  CameraCalibration c;
  c.mapping = TableMapping::kPerspective;
  c.intrinsics = kCellLens;
  c.distortion = {k1, 0.1 * k1 * k1, 8e-4, -5e-4, 0};
  c.X_CT = CameraPose(height_mm, tilt_deg, azimuth_deg, {15, -10});
  return c;
}

TEST(PerspectiveCameraTest, BoxCornersProjectAsOpenCvAndByHand) {
  // A 60 x 40 x 30 mm box turned 25 degrees on the table near where the camera looks.
  const Isometry3d X_TM =
      Eigen::Translation3d(-10, 5, 0) * Eigen::AngleAxisd(25 * kDeg, Vector3d::UnitZ());
  std::vector<Vector3d> corners_T;
  for (int n = 0; n < 8; ++n) {
    corners_T.push_back(X_TM * Vector3d((n & 1) ? 60 : 0, (n & 2) ? 40 : 0, (n & 4) ? 30 : 0));
  }
  int cameras = 0;
  for (double height : {300.0, 800.0, 1500.0}) {
    for (double tilt : {0.0, 7.5, 15.0}) {
      for (double k1 : {-0.3, 0.0, 0.3}) {
        const CameraCalibration c = CellCalibration(height, tilt, 40 * cameras, k1);
        const auto camera = CameraModel::Create(c);
        ASSERT_TRUE(camera.ok()) << camera.status();
        ++cameras;
        for (const Vector3d& p_T : corners_T) {
          const Vector2d px = camera->PixelOfPoint(p_T);
          const Vector2d cv_px = OpenCvProjection(*c.intrinsics, c.distortion, c.X_CT, p_T);
          const Vector2d hand_px = HandProjection(*c.intrinsics, c.distortion, c.X_CT, p_T);
          EXPECT_LT((px - cv_px).norm(), 1e-8) << height << " " << tilt << " " << k1;
          EXPECT_LT((px - hand_px).norm(), 1e-9) << height << " " << tilt << " " << k1;
          // In the frame, and back from the pixel at the corner's height.
          EXPECT_GT(px.x(), 0);
          EXPECT_LT(px.x(), kCellWidth);
          EXPECT_GT(px.y(), 0);
          EXPECT_LT(px.y(), kCellHeight);
          EXPECT_LT((camera->TableOfPixelAtHeight(px, p_T.z()) - p_T).norm(), 1e-6);
        }
      }
    }
  }
  // The rational model (8 coefficients) is OpenCV's too.
  CameraCalibration rational = CellCalibration(700, 10, 30, -0.2);
  rational.distortion = {-0.2, 0.03, 5e-4, -3e-4, 0.001, 0.02, -0.004, 0.001};
  const auto camera = CameraModel::Create(rational);
  ASSERT_TRUE(camera.ok());
  for (const Vector3d& p_T : corners_T) {
    EXPECT_LT((camera->PixelOfPoint(p_T) -
               OpenCvProjection(kCellLens, rational.distortion, rational.X_CT, p_T))
                  .norm(),
              1e-8);
  }
}

TEST(PerspectiveCameraTest, BackProjectionInvertsProjectionOverTheField) {
  // Over a 17 x 13 grid of the whole frame, heights 0 to 60 mm above the table, tilts 0 to 15
  // degrees, camera heights 300 to 1500 mm, k1 from -0.3 to 0.3: pixel -> point -> pixel and
  // point -> pixel -> point agree to 1e-6 mm (1e-6 px).
  double worst_mm = 0;
  double worst_px = 0;
  for (double height : {300.0, 700.0, 1500.0}) {
    for (double tilt : {0.0, 5.0, 15.0}) {
      for (double k1 : {-0.3, -0.1, 0.0, 0.15, 0.3}) {
        const auto camera = CameraModel::Create(CellCalibration(height, tilt, 110, k1));
        ASSERT_TRUE(camera.ok()) << camera.status();
        for (double z : {0.0, 20.0, 40.0, 60.0}) {
          for (int i = 0; i <= 16; ++i) {
            for (int j = 0; j <= 12; ++j) {
              const Vector2d px(0.5 + (kCellWidth - 1.0) * i / 16,
                                0.5 + (kCellHeight - 1.0) * j / 12);
              const Vector3d p_T = camera->TableOfPixelAtHeight(px, z);
              ASSERT_TRUE(p_T.allFinite()) << px.transpose();
              EXPECT_NEAR(p_T.z(), z, 1e-9);
              const Vector2d back_px = camera->PixelOfPoint(p_T);
              worst_px = std::max(worst_px, (back_px - px).norm());
              const Vector3d again_T = camera->TableOfPixelAtHeight(back_px, z);
              worst_mm = std::max(worst_mm, (again_T - p_T).norm());
            }
          }
        }
      }
    }
  }
  EXPECT_LT(worst_px, 1e-6);
  EXPECT_LT(worst_mm, 1e-6);
}

TEST(PerspectiveCameraTest, PlaneMappingsCentreAndNadirFollowThePose) {
  const CameraCalibration c = CellCalibration(900, 12, 60, -0.15);
  const auto camera = CameraModel::Create(c);
  ASSERT_TRUE(camera.ok());
  // The centre is where X_CT puts it; the nadir below it; the height is the centre's.
  const Vector3d centre_T = -(c.X_CT.linear().transpose() * c.X_CT.translation());
  ASSERT_TRUE(camera->CameraCentre_T().has_value());
  EXPECT_LT((*camera->CameraCentre_T() - centre_T).norm(), 1e-9);
  EXPECT_NEAR(centre_T.z(), 900, 1e-9);
  EXPECT_LT((camera->NadirTable(kCellWidth, kCellHeight) - centre_T.head<2>()).norm(), 1e-9);
  EXPECT_NEAR(camera->calibration().height_mm, 900, 1e-9);
  // TableOfPixel and PixelOfTable are the z = 0 case.
  for (const Vector2d& px : {Vector2d(10, 20), Vector2d(640, 480), Vector2d(1270, 950)}) {
    EXPECT_LT((camera->TableOfPixel(px) - camera->TableOfPixelAtHeight(px, 0).head<2>()).norm(),
              1e-12);
    EXPECT_LT((camera->PixelOfTable(camera->TableOfPixel(px)) - px).norm(), 1e-7);
  }
  // The parallax of a point 30 mm up is the ray's: the matcher's correction about the nadir at
  // the centre's height is exact for this camera.
  const Vector2d px(1100, 200);
  const Vector3d up_T = camera->TableOfPixelAtHeight(px, 30);
  const Vector2d corrected =
      ParallaxCorrected(camera->TableOfPixel(px), camera->NadirTable(0, 0), 900, 30);
  EXPECT_LT((corrected - up_T.head<2>()).norm(), 1e-9);
  // A straight-down camera without distortion: the principal point (cx + 0.5, cy + 0.5 in
  // continuous pixels) sees the point below the centre, at height / f mm per px.
  CameraCalibration nadir;
  nadir.mapping = TableMapping::kPerspective;
  nadir.intrinsics = Intrinsics{1000, 1000, 319.5, 239.5};
  nadir.X_CT = CameraPose(500, 0, 0, {20, 30});
  const auto straight = CameraModel::Create(nadir);
  ASSERT_TRUE(straight.ok());
  const Vector2d seen = straight->PixelOfPoint({20, 30, 0});
  EXPECT_NEAR(seen.x(), 320, 1e-9);
  EXPECT_NEAR(seen.y(), 240, 1e-9);
  const Eigen::Matrix2d J = straight->Jacobian({320, 240});
  EXPECT_NEAR(J(0, 0), 0.5, 1e-9);
  EXPECT_NEAR(J(1, 1), -0.5, 1e-9);  // image down is table -y
  // Points at or behind the camera's plane, and pixels whose ray misses a plane, are not finite.
  EXPECT_FALSE(straight->PixelOfPoint({20, 30, 600}).allFinite());
  EXPECT_FALSE(straight->TableOfPixelAtHeight({320, 240}, 500).allFinite());
}

TEST(PerspectiveCameraTest, PlaneMappingsSeeHeightsAlongTheRayToTheirCentre) {
  // A scale camera 600 mm up with intrinsics: a point 20 mm up is seen where its ray from the
  // centre meets the table, as ParallaxCorrected undoes.
  CameraCalibration c;
  c.mm_per_px = 0.5;
  c.origin_px = {320, 240};
  c.intrinsics = Intrinsics{1200, 1200, 299.5, 259.5};
  c.height_mm = 600;
  const auto camera = CameraModel::Create(c);
  ASSERT_TRUE(camera.ok());
  const Vector2d nadir = camera->NadirTable(640, 480);
  EXPECT_LT((nadir - Vector2d(-10, -10)).norm(), 1e-9);  // (300 - 320, -(260 - 240)) * 0.5
  ASSERT_TRUE(camera->CameraCentre_T().has_value());
  EXPECT_LT((*camera->CameraCentre_T() - Vector3d(-10, -10, 600)).norm(), 1e-9);
  const Vector3d p_T(100, 50, 20);
  const Vector2d px = camera->PixelOfPoint(p_T);
  EXPECT_LT((camera->TableOfPixelAtHeight(px, 20) - p_T).norm(), 1e-9);
  EXPECT_LT((ParallaxCorrected(camera->TableOfPixel(px), nadir, 600, 20) - p_T.head<2>()).norm(),
            1e-9);
  // Without a height the view is orthographic: heights do not move points.
  c.height_mm = 0;
  const auto flat = CameraModel::Create(c);
  EXPECT_FALSE(flat->CameraCentre_T().has_value());
  EXPECT_LT((flat->PixelOfPoint(p_T) - flat->PixelOfTable(p_T.head<2>())).norm(), 1e-12);
}

TEST(PerspectiveCameraTest, BadPosesNameTheirField) {
  CameraCalibration c = CellCalibration(800, 10, 0, 0);
  EXPECT_TRUE(ValidateCalibration(c).ok());
  CameraCalibration no_lens = c;
  no_lens.intrinsics.reset();
  no_lens.distortion.clear();
  EXPECT_EQ(ValidateCalibration(no_lens).reason(), "intrinsics");
  CameraCalibration scaled = c;
  scaled.X_CT.matrix().topLeftCorner<3, 3>() *= 1.01;
  EXPECT_EQ(ValidateCalibration(scaled).reason(), "X_CT");
  CameraCalibration mirrored = c;
  mirrored.X_CT.matrix().col(0) *= -1;
  EXPECT_EQ(ValidateCalibration(mirrored).reason(), "X_CT");
  // The camera below the table (looking up at it), and above it looking up.
  CameraCalibration below = c;
  below.X_CT = c.X_CT * Eigen::AngleAxisd(M_PI, Vector3d::UnitX());
  EXPECT_EQ(ValidateCalibration(below).code(), core::StatusCode::kInvalidArgument);
  EXPECT_EQ(ValidateCalibration(below).reason(), "X_CT");
  EXPECT_NE(ValidateCalibration(below).message().find("below"), std::string::npos);
  CameraCalibration up = c;
  Isometry3d X_TC = Isometry3d::Identity();
  X_TC.translation() = Vector3d(0, 0, 800);  // camera axes = table axes: z looks up
  up.X_CT = X_TC.inverse();
  EXPECT_EQ(ValidateCalibration(up).reason(), "X_CT");
  EXPECT_NE(ValidateCalibration(up).message().find("optical axis"), std::string::npos);
  // A height that disagrees with the pose's.
  CameraCalibration height = c;
  height.height_mm = 800.2;
  EXPECT_TRUE(ValidateCalibration(height).ok());
  height.height_mm = 750;
  EXPECT_EQ(ValidateCalibration(height).reason(), "height_mm");
  EXPECT_EQ(TableMappingName(TableMapping::kPerspective), "perspective");
}

}  // namespace
}  // namespace posedb::vision
