// Calibrations of vision/camera.h from synthesised cell frames (tests/support/cell_frames.h):
// the camera's pose over a chessboard (cv::solvePnP) and its lens from several chessboard views
// (cv::calibrateCamera), against the synthesiser's known camera.
#include "vision/camera.h"

#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/cell_frames.h"

namespace posedb::vision {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector2d;
using Eigen::Vector3d;
using testing::CameraOverTable;
using testing::CellCamera;
using testing::CellChessboard;
using testing::CellImaging;
using testing::CellScene;

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180 / M_PI;
}

struct PoseCase {
  double height_mm;
  double tilt_deg;
  double azimuth_deg;
  double k1;
};

class ChessboardPoseTest : public ::testing::TestWithParam<PoseCase> {};

TEST_P(ChessboardPoseTest, SolvePnpRecoversTheCameraOverTheBoard) {
  const PoseCase& c = GetParam();
  CellCamera camera;
  camera.intrinsics = {1190, 1188, 641.7, 482.3};
  camera.distortion = {c.k1, 0.08 * c.k1 * c.k1, 3e-4, -2e-4, 0};
  camera.X_CT = CameraOverTable(c.height_mm, c.tilt_deg, c.azimuth_deg, {10, -5}, 0);
  // An 11 x 8 board of squares a thirtieth of the height (about 40 px), turned 4 degrees on the
  // table; its inner corner (0, 0) is its top-left one in the image.
  CellChessboard board;
  board.cols = 11;
  board.rows = 8;
  board.square_mm = c.height_mm / 30;
  board.X_TB = Eigen::Translation3d(-5.3 * board.square_mm, 3.4 * board.square_mm, 0) *
               Eigen::AngleAxisd(4 * M_PI / 180, Vector3d::UnitZ());
  CellScene scene;
  scene.chessboard = board;
  scene.gradient_per_mm = Vector2d(4e-4, 2e-4) * (600 / c.height_mm);
  CellImaging imaging;
  imaging.noise_sigma = 1.5;
  imaging.gain = 0.9;
  imaging.seed = 11;
  const testing::CellFrame frame = testing::RenderCellFrame(camera, scene, imaging);

  const CameraCalibration lens = testing::PerspectiveCalibration(camera);
  const auto fit =
      PoseFromChessboard(frame.image, board.cols, board.rows, board.square_mm, 0, lens);
  ASSERT_TRUE(fit.ok()) << fit.status();
  // The table frame the calibration defines is the board's.
  const Isometry3d expected = camera.X_CT * board.X_TB;
  const double translation_mm = (fit->X_CT.translation() - expected.translation()).norm();
  const double rotation_deg = AngleDeg(fit->X_CT.linear(), expected.linear());
  EXPECT_LT(translation_mm, 1.0);
  EXPECT_LT(rotation_deg, 0.1);
  EXPECT_LT(fit->rms_px, 0.3);
  EXPECT_LT(fit->max_px, 1.0);
  // On the table the same errors are about rms_px times the local mm per px.
  EXPECT_LT(fit->rms_mm, 0.3 * c.height_mm / 1190 * 1.2);
  EXPECT_EQ(fit->corners_px.size(), 88u);
  RecordProperty("translation_mm", std::to_string(translation_mm));
  RecordProperty("rotation_deg", std::to_string(rotation_deg));
  RecordProperty("rms_px", std::to_string(fit->rms_px));
  std::printf(
      "pose h=%g tilt=%g k1=%g: translation %.3f mm, rotation %.4f deg, rms %.3f px "
      "(max %.3f), %.3f mm\n",
      c.height_mm, c.tilt_deg, c.k1, translation_mm, rotation_deg, fit->rms_px, fit->max_px,
      fit->rms_mm);

  // A board 5 mm thick: the same pose over its face, the table 5 mm below.
  const auto thick =
      PoseFromChessboard(frame.image, board.cols, board.rows, board.square_mm, 5, lens);
  ASSERT_TRUE(thick.ok());
  const Isometry3d lowered = fit->X_CT * Eigen::Translation3d(0, 0, -5);
  EXPECT_LT((thick->X_CT.matrix() - lowered.matrix()).norm(), 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Cells, ChessboardPoseTest,
                         ::testing::Values(PoseCase{300, 0, 0, -0.3}, PoseCase{800, 15, 45, 0.2},
                                           PoseCase{1500, 10, 250, -0.25},
                                           PoseCase{600, 15, 160, 0.3}));

TEST(ChessboardPoseTest, ATurnedBoardStillGivesARightHandedTableFrame) {
  // The camera turned 90 degrees about the vertical: the board's rows run down the image, and
  // the frame found is the board's turned so that z is up and the origin is the corner nearest
  // the image's top-left.
  CellCamera camera;
  camera.X_CT = CameraOverTable(700, 5, 0, {0, 0}, 90);
  camera.distortion = {-0.1, 0, 0, 0};
  CellChessboard board;
  board.cols = 9;
  board.rows = 6;
  board.square_mm = 25;
  board.X_TB = Eigen::Translation3d(-100, 60, 0) * Eigen::Isometry3d::Identity();
  CellScene scene;
  scene.chessboard = board;
  const testing::CellFrame frame = testing::RenderCellFrame(camera, scene, {});
  const auto fit =
      PoseFromChessboard(frame.image, 9, 6, 25, 0, testing::PerspectiveCalibration(camera));
  ASSERT_TRUE(fit.ok()) << fit.status();
  const Isometry3d X_TC = fit->X_CT.inverse();
  EXPECT_NEAR(X_TC.translation().z(), 700, 1.0);  // the camera above the board
  EXPECT_GT(X_TC.linear().col(2).dot(-Vector3d::UnitZ()), std::cos(6 * M_PI / 180));
  const auto model = CameraModel::Create([&] {
    CameraCalibration c = testing::PerspectiveCalibration(camera);
    c.X_CT = fit->X_CT;
    return c;
  }());
  ASSERT_TRUE(model.ok());
  // The origin is a board corner, seen at the first corner found.
  EXPECT_LT((model->PixelOfTable({0, 0}) - fit->corners_px.front()).norm(), 0.3);
}

TEST(ChessboardPoseTest, BadInputsAreNamed) {
  CellCamera camera;
  camera.width_px = 320;
  camera.height_px = 240;
  camera.intrinsics = {300, 300, 159.5, 119.5};
  camera.X_CT = CameraOverTable(500, 0, 0);
  const testing::CellFrame blank = testing::RenderCellFrame(camera, {}, {});
  const CameraCalibration lens = testing::PerspectiveCalibration(camera);
  EXPECT_EQ(PoseFromChessboard(blank.image, 9, 6, 20, 0, lens).status().reason(),
            "chessboard_not_found");
  EXPECT_EQ(PoseFromChessboard(blank.image, 9, 6, 20, -1, lens).status().reason(), "pattern");
  EXPECT_EQ(PoseFromChessboard(blank.image, 1, 6, 20, 0, lens).status().reason(), "pattern");
  CameraCalibration no_lens;
  no_lens.mm_per_px = 1;
  EXPECT_EQ(PoseFromChessboard(blank.image, 9, 6, 20, 0, no_lens).status().reason(), "intrinsics");
}

// Views of one board on the table from cameras around it, as a person tilting a board in front
// of a fixed camera would make them.
std::vector<Isometry3d> IntrinsicsViews() {
  std::vector<Isometry3d> views;
  const double tilts[] = {0, 28, 32, 25, 35, 30, 22, 33};
  for (int v = 0; v < 8; ++v) {
    const double azimuth = 45.0 * v + 10;
    const double yaw = (v % 3 - 1) * 12.0;
    views.push_back(CameraOverTable(640 + 30 * (v % 4), tilts[v], azimuth,
                                    {15 * std::cos(v * 1.3), 10 * std::sin(v * 0.7)}, yaw));
  }
  return views;
}

TEST(IntrinsicsTest, EightSynthesisedChessboardViewsRecoverTheLens) {
  CellCamera camera;
  camera.intrinsics = {1210, 1206, 646.4, 471.2};
  camera.distortion = {-0.24, 0.06, 0, 0, 0};
  CellChessboard board;
  board.cols = 13;
  board.rows = 9;
  board.square_mm = 30;
  board.X_TB = Eigen::Translation3d(-6 * 30, 4 * 30, 0) * Eigen::Isometry3d::Identity();
  CellScene scene;
  scene.chessboard = board;
  scene.gradient_per_mm = {3e-4, -1e-4};
  CellImaging imaging;
  imaging.noise_sigma = 1.0;
  std::vector<std::vector<Vector2d>> views;
  int seed = 1;
  for (const Isometry3d& X_CT : IntrinsicsViews()) {
    camera.X_CT = X_CT;
    imaging.seed = static_cast<std::uint32_t>(seed++);
    const testing::CellFrame frame = testing::RenderCellFrame(camera, scene, imaging);
    const auto corners = ChessboardCorners(frame.image, board.cols, board.rows);
    ASSERT_TRUE(corners.ok()) << "view " << views.size() << ": " << corners.status();
    views.push_back(*corners);
  }
  const auto fit = IntrinsicsFromChessboards(views, board.cols, board.rows, board.square_mm,
                                             camera.width_px, camera.height_px);
  ASSERT_TRUE(fit.ok()) << fit.status();
  const Intrinsics& k = fit->intrinsics;
  EXPECT_NEAR(k.fx / camera.intrinsics.fx, 1, 0.01);
  EXPECT_NEAR(k.fy / camera.intrinsics.fy, 1, 0.01);
  EXPECT_NEAR(k.cx, camera.intrinsics.cx, 5);
  EXPECT_NEAR(k.cy, camera.intrinsics.cy, 5);
  ASSERT_EQ(fit->distortion.size(), 5u);
  EXPECT_NEAR(fit->distortion[0], camera.distortion[0], 0.02);
  EXPECT_LT(fit->rms_px, 0.3);
  ASSERT_EQ(fit->view_rms_px.size(), 8u);
  for (double rms : fit->view_rms_px) EXPECT_LT(rms, 0.4);
  EXPECT_GT(fit->view_tilt_deg[1], 20);
  EXPECT_GT(fit->intrinsics_std_dev.fx, 0);
  EXPECT_GT(fit->coverage, 0.35);  // the boards reach about half the frame's cells
  EXPECT_LE(fit->coverage, 1.0);
  std::printf(
      "intrinsics: fx %.2f (%.2f) fy %.2f (%.2f) cx %.2f (%.2f) cy %.2f (%.2f) k1 %.4f "
      "(%.4f) k2 %.4f, rms %.3f px, coverage %.2f\n",
      k.fx, camera.intrinsics.fx, k.fy, camera.intrinsics.fy, k.cx, camera.intrinsics.cx, k.cy,
      camera.intrinsics.cy, fit->distortion[0], camera.distortion[0], fit->distortion[1],
      fit->rms_px, fit->coverage);

  // The same views with the 4-coefficient model (k3 = 0), and too few views.
  IntrinsicsOptions four;
  four.coefficients = 4;
  const auto fit4 = IntrinsicsFromChessboards(views, board.cols, board.rows, board.square_mm,
                                              camera.width_px, camera.height_px, four);
  ASSERT_TRUE(fit4.ok()) << fit4.status();
  EXPECT_EQ(fit4->distortion.size(), 4u);
  EXPECT_NEAR(fit4->distortion[0], camera.distortion[0], 0.02);
  const std::vector<std::vector<Vector2d>> two(views.begin(), views.begin() + 2);
  EXPECT_EQ(IntrinsicsFromChessboards(two, board.cols, board.rows, board.square_mm, 1280, 960)
                .status()
                .reason(),
            "views");
  std::vector<std::vector<Vector2d>> short_view = views;
  short_view[3].pop_back();
  const auto refused =
      IntrinsicsFromChessboards(short_view, board.cols, board.rows, board.square_mm, 1280, 960);
  EXPECT_EQ(refused.status().reason(), "views");
  EXPECT_NE(refused.status().message().find("view 3"), std::string::npos);
  IntrinsicsOptions six;
  six.coefficients = 6;
  EXPECT_EQ(
      IntrinsicsFromChessboards(views, board.cols, board.rows, board.square_mm, 1280, 960, six)
          .status()
          .reason(),
      "pattern");
}

}  // namespace
}  // namespace posedb::vision
