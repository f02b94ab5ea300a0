// Camera models and calibrations: the scale mapping of docs/DESIGN.md section 5, homographies from
// point pairs and from a chessboard drawn with OpenCV, lens distortion, parallax.
#include "vision/camera.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace posedb::vision {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector2d;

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

}  // namespace
}  // namespace posedb::vision
