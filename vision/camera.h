#pragma once

#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/result.h"
#include "vision/image.h"

// Cell cameras: how a frame's pixels map to the table (docs/DESIGN.md sections 3 and 5), and the
// calibrations that find that mapping. The table frame T is right-handed, z up, the table at
// z = 0; pixels are continuous image coordinates (top-left corner (0, 0), centres at
// half-integers).
namespace posedb::vision {

// Which way parts differ from the table in a frame.
enum class Polarity { kAuto, kDarkOnLight, kLightOnDark };
std::string_view PolarityName(Polarity polarity);  // "auto", "dark_on_light", "light_on_dark"
std::optional<Polarity> PolarityFromName(std::string_view name);

// Pinhole intrinsics in pixels.
struct Intrinsics {
  double fx = 0;
  double fy = 0;
  double cx = 0;
  double cy = 0;
};

// How undistorted pixels map to table millimetres.
enum class TableMapping {
  kScale,       // table (x, y) is at pixel (u0 + x / mm_per_px, v0 - y / mm_per_px)
  kHomography,  // p_T ~ H_TP * (u, v, 1): a plane-to-plane projective map
};

struct CameraCalibration {
  TableMapping mapping = TableMapping::kScale;
  double mm_per_px = 0;                                 // kScale, > 0
  Eigen::Vector2d origin_px = Eigen::Vector2d::Zero();  // kScale: the pixel of the table origin
  Eigen::Matrix3d H_TP = Eigen::Matrix3d::Identity();   // kHomography: table mm from pixel
  // Optional lens model: pixels are undistorted (OpenCV's model: k1, k2, p1, p2[, k3[, k4, k5,
  // k6]]) before the mapping above. Distortion needs intrinsics.
  std::optional<Intrinsics> intrinsics;
  std::vector<double> distortion;
  // Height of the camera's centre above the table (mm); 0: unknown, no parallax correction.
  double height_mm = 0;
  // T_cam_table of the API: the table frame in the robot's world frame W.
  Eigen::Isometry3d X_WT = Eigen::Isometry3d::Identity();
  Polarity polarity = Polarity::kAuto;
};

// kInvalidArgument naming the field: "mm_per_px" (not positive and finite), "homography"
// (singular or not finite), "intrinsics" (non-positive focal length), "distortion" (not 4, 5
// or 8 coefficients, or given without intrinsics), "height_mm" (negative), "T_cam_table" (not
// a rigid transform).
core::Status ValidateCalibration(const CameraCalibration& calibration);

// The pixel-to-table mapping of one calibration. Immutable after Create; thread-safe.
class CameraModel {
 public:
  // Errors of ValidateCalibration.
  static core::Result<CameraModel> Create(const CameraCalibration& calibration);

  const CameraCalibration& calibration() const { return calibration_; }
  bool has_distortion() const { return !calibration_.distortion.empty(); }

  // The table point (mm, z = 0) seen at continuous pixel position p_px.
  Eigen::Vector2d TableOfPixel(const Eigen::Vector2d& p_px) const;
  // The continuous pixel position where table point p_T is seen.
  Eigen::Vector2d PixelOfTable(const Eigen::Vector2d& p_T) const;
  // d p_T / d p_px at p_px (mm per px), by central differences of half a pixel.
  Eigen::Matrix2d Jacobian(const Eigen::Vector2d& p_px) const;
  // Where the camera looks straight down on the table: the principal point when intrinsics
  // are given, else the centre of a width_px x height_px frame.
  Eigen::Vector2d NadirTable(int width_px, int height_px) const;

 private:
  explicit CameraModel(const CameraCalibration& calibration);
  Eigen::Vector2d Undistorted(const Eigen::Vector2d& p_px) const;
  Eigen::Vector2d Distorted(const Eigen::Vector2d& p_px) const;

  CameraCalibration calibration_;
  Eigen::Matrix3d H_TP_;  // table from undistorted pixel, for either mapping
  Eigen::Matrix3d H_PT_;
};

// Corrects a table point for the parallax of a part's height: what a camera `height_mm` above
// nadir_T sees at p_T for a silhouette whose effective height is z_mm lies at nadir +
// (p - nadir) * (height - z) / height. Returns p_T unchanged when height_mm <= z_mm or is 0.
Eigen::Vector2d ParallaxCorrected(const Eigen::Vector2d& p_T, const Eigen::Vector2d& nadir_T,
                                  double height_mm, double z_mm);

// The homography mapping pixels p_px[i] to table points p_T[i] (least squares over all pairs
// after OpenCV's normalisation), and its RMS residual in mm. kInvalidArgument "points" for
// fewer than 4 pairs, sizes that differ, non-finite values, or a degenerate configuration
// (three or more collinear, all on a line). Thread-safe.
struct HomographyFit {
  Eigen::Matrix3d H_TP = Eigen::Matrix3d::Identity();
  double rms_mm = 0;
  double max_mm = 0;
};
core::Result<HomographyFit> HomographyFromPoints(std::span<const Eigen::Vector2d> p_px,
                                                 std::span<const Eigen::Vector2d> p_T);

// A chessboard calibration: `cols` x `rows` inner corners, squares of `square_mm`. The table
// origin is the inner corner nearest the image's top-left corner, x runs along its row, y is
// chosen so that the frame is right-handed seen from above (z up). Corners are refined to
// sub-pixel precision; with `camera` given, they are undistorted by its lens model first.
// kInvalidArgument "pattern" for fewer than 2 x 2 corners or a non-positive square,
// kInvalidContent "chessboard_not_found" when the pattern is not in the image. Thread-safe.
struct ChessboardFit {
  HomographyFit homography;
  std::vector<Eigen::Vector2d> corners_px;  // as found, row by row from the origin
  double square_px = 0;                     // mean square side in the image
};
core::Result<ChessboardFit> CalibrateChessboard(GrayView image, int cols, int rows,
                                                double square_mm,
                                                const CameraCalibration* lens = nullptr);

}  // namespace posedb::vision
