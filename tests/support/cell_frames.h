#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "geometry/mesh.h"
#include "vision/camera.h"
#include "vision/image.h"

// Realistic frames of a robot cell's camera, for tests and benchmarks: a perspective camera
// (intrinsics, OpenCV's lens distortion, its pose X_CT over the table) looking at a table with
// an illumination gradient and an optional chessboard, and triangle meshes lying on it, drawn
// by a z-buffer rasteriser of its own (not posedb's render/ layer, so that templates and test
// frames share no mistake) with Lambert shading under a directional light and ambient light (no
// cast shadows). The undistorted image is drawn supersampled, distorted with cv::remap (the map
// from cv::undistortPoints), averaged to pixels, blurred, scaled by the exposure and given
// sensor noise. The ground-truth mask of the parts comes with it.
namespace posedb::testing {

// The camera: frame size, OpenCV's camera matrix (pixel centres at integer coordinates, as
// vision::Intrinsics), distortion (k1, k2, p1, p2[, k3[, k4, k5, k6]]) and the table frame T in
// the camera frame C (OpenCV's axes: x right, y down, z forward; mm).
struct CellCamera {
  int width_px = 1280;
  int height_px = 960;
  vision::Intrinsics intrinsics{1200, 1200, 639.5, 479.5};
  std::vector<double> distortion;
  Eigen::Isometry3d X_CT = Eigen::Isometry3d::Identity();
};

// X_CT of a camera whose centre is `height_mm` above the table and whose optical axis meets the
// table at target_T, `tilt_deg` from straight down, leaning towards the table direction
// `azimuth_deg` (0: +x, 90: +y). Its image x axis follows the table direction `yaw_deg` as far
// as the tilt allows, and image down is the table's -y turned by yaw_deg (at tilt 0 and yaw 0,
// image right is table +x and image down table -y, as posedb's scale mapping).
Eigen::Isometry3d CameraOverTable(double height_mm, double tilt_deg, double azimuth_deg = 0,
                                  const Eigen::Vector2d& target_T = Eigen::Vector2d::Zero(),
                                  double yaw_deg = 0);

// The camera as a posedb calibration of the perspective mapping.
vision::CameraCalibration PerspectiveCalibration(const CellCamera& camera);

// A solid on the table: a mesh (its frame M, mm) at X_TM, of reflectance `albedo` (0 to 1).
struct CellPart {
  const geometry::TriangleMesh* mesh = nullptr;
  Eigen::Isometry3d X_TM = Eigen::Isometry3d::Identity();
  double albedo = 0.3;
};

// A chessboard printed on the table: `cols` x `rows` inner corners of `square_mm` squares, in
// its frame B on the table (z = 0), inner corner (i, j) at (i, -j) * square_mm in B, the square
// next to corner (0, 0) towards -x and +y dark; `margin_squares` of light border around.
struct CellChessboard {
  int cols = 9;
  int rows = 6;
  double square_mm = 20;
  Eigen::Isometry3d X_TB = Eigen::Isometry3d::Identity();
  double margin_squares = 1;
  double dark_albedo = 0.08;
  double light_albedo = 0.85;
};

struct CellScene {
  std::vector<CellPart> parts;
  double table_albedo = 0.75;
  std::optional<CellChessboard> chessboard;
  Eigen::Vector3d light_T = Eigen::Vector3d(0.35, -0.25, 1).normalized();  // towards the light
  double light = 0.7;     // directional irradiance on a face turned to the light
  double ambient = 0.35;  // on every face
  // The illumination over the table: a factor 1 + gradient_per_mm . (x, y) at each point.
  Eigen::Vector2d gradient_per_mm = Eigen::Vector2d::Zero();
};

struct CellImaging {
  double white = 230;          // gray level of albedo 1 under irradiance 1 at gain 1
  double gain = 1;             // the exposure, a global factor
  double blur_sigma_px = 0.7;  // Gaussian point spread
  double noise_sigma = 1.0;    // additive Gaussian sensor noise, gray levels
  int supersample = 3;         // samples per pixel side
  std::uint32_t seed = 1;
};

struct CellFrame {
  vision::GrayImage image;  // 8-bit gray, width_px x height_px
  vision::GrayImage mask;   // each pixel's coverage by the parts, 0 to 255 (not blurred)
};

// Draws the scene as the camera sees it. Parts must lie in front of the camera (every vertex
// more than 1 mm ahead of its centre; triangles that are not are skipped). Deterministic for a
// seed. Thread-safe.
CellFrame RenderCellFrame(const CellCamera& camera, const CellScene& scene,
                          const CellImaging& imaging = {});

}  // namespace posedb::testing
