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
// half-integers). The camera frame C has OpenCV's axes: x right, y down, z along the optical
// axis, in mm.
namespace posedb::vision {

// Which way parts differ from the table in a frame.
enum class Polarity { kAuto, kDarkOnLight, kLightOnDark };
std::string_view PolarityName(Polarity polarity);  // "auto", "dark_on_light", "light_on_dark"
std::optional<Polarity> PolarityFromName(std::string_view name);

// Pinhole intrinsics in pixels, as OpenCV's camera matrix gives them: its pixel centres are at
// integer coordinates, so the continuous pixel of a normalised point (x, y) is
// (fx * x + cx + 0.5, fy * y + cy + 0.5).
struct Intrinsics {
  double fx = 0;
  double fy = 0;
  double cx = 0;
  double cy = 0;
};

// How undistorted pixels map to table millimetres.
enum class TableMapping {
  kScale,        // table (x, y) is at pixel (u0 + x / mm_per_px, v0 - y / mm_per_px)
  kHomography,   // p_T ~ H_TP * (u, v, 1): a plane-to-plane projective map
  kPerspective,  // a pinhole camera at X_CT over the table, with intrinsics (and distortion)
};
std::string_view TableMappingName(TableMapping mapping);  // "scale", "homography", "perspective"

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
  // kPerspective: 0 or the height of X_CT's camera centre (CameraModel uses the latter).
  double height_mm = 0;
  // kPerspective: the table frame T in the camera frame C (p_C = X_CT * p_T, mm). Needs
  // intrinsics; the camera centre must be above the table and the optical axis point down.
  Eigen::Isometry3d X_CT = Eigen::Isometry3d::Identity();
  // T_cam_table of the API: the table frame in the robot's world frame W.
  Eigen::Isometry3d X_WT = Eigen::Isometry3d::Identity();
  Polarity polarity = Polarity::kAuto;
};

// kInvalidArgument naming the field: "mm_per_px" (not positive and finite), "homography"
// (singular or not finite), "intrinsics" (non-positive focal length, or missing for
// kPerspective), "distortion" (not 4, 5 or 8 coefficients, or given without intrinsics),
// "height_mm" (negative, or for kPerspective neither 0 nor within 0.5 mm of the camera
// centre's height), "X_CT" (kPerspective: not a rigid transform, the camera centre at or below
// the table, or an optical axis that does not point down to it), "T_cam_table" (not a rigid
// transform).
core::Status ValidateCalibration(const CameraCalibration& calibration);

// The pixel-to-table mapping of one calibration. Immutable after Create; thread-safe.
class CameraModel {
 public:
  // Errors of ValidateCalibration.
  static core::Result<CameraModel> Create(const CameraCalibration& calibration);

  // The calibration as given, except that kPerspective's height_mm is its camera centre's.
  const CameraCalibration& calibration() const { return calibration_; }
  bool has_distortion() const { return !calibration_.distortion.empty(); }

  // The table point (mm, z = 0) seen at continuous pixel position p_px. Non-finite where the
  // pixel's ray misses the table (kPerspective: at or above the horizon).
  Eigen::Vector2d TableOfPixel(const Eigen::Vector2d& p_px) const;
  // The continuous pixel position where table point p_T is seen.
  Eigen::Vector2d PixelOfTable(const Eigen::Vector2d& p_T) const;
  // The continuous pixel position where point p_T (mm, any height) is seen. kPerspective:
  // distort(K * X_CT * p_T), exactly cv::projectPoints plus the half pixel of the intrinsics'
  // convention; non-finite for a point at or behind the camera's plane. The plane mappings see
  // along the ray to CameraCentre_T() when it is known, else straight down (z is ignored).
  Eigen::Vector2d PixelOfPoint(const Eigen::Vector3d& p_T) const;
  // The point at height z_mm (in T) seen at continuous pixel p_px: the pixel is undistorted, its
  // ray back-projected and intersected with the plane z = z_mm. Non-finite when the ray does not
  // meet that plane in front of the camera (the plane at or above the camera centre, or the
  // pixel above its horizon). Inverts PixelOfPoint; z_mm = 0 gives TableOfPixel.
  Eigen::Vector3d TableOfPixelAtHeight(const Eigen::Vector2d& p_px, double z_mm) const;
  // The centre of projection in T (mm): X_CT's for kPerspective; for the plane mappings the
  // point height_mm above NadirTable when both height_mm and intrinsics are known; else none
  // (an orthographic view).
  std::optional<Eigen::Vector3d> CameraCentre_T() const;
  // d p_T / d p_px at p_px (mm per px), by central differences of half a pixel.
  Eigen::Matrix2d Jacobian(const Eigen::Vector2d& p_px) const;
  // The table point straight below the camera centre: kPerspective's exactly; for the plane
  // mappings the table point seen at the principal point when intrinsics are given, else at
  // the centre of a width_px x height_px frame.
  Eigen::Vector2d NadirTable(int width_px, int height_px) const;

 private:
  explicit CameraModel(const CameraCalibration& calibration);
  // Continuous pixel of a normalised image point and back (OpenCV's lens model).
  Eigen::Vector2d PixelOfNormalised(const Eigen::Vector2d& xy) const;
  Eigen::Vector2d NormalisedOfPixel(const Eigen::Vector2d& p_px) const;
  Eigen::Vector2d Undistorted(const Eigen::Vector2d& p_px) const;
  Eigen::Vector2d Distorted(const Eigen::Vector2d& p_px) const;

  CameraCalibration calibration_;
  Eigen::Matrix3d H_TP_;  // table from undistorted pixel, for every mapping
  Eigen::Matrix3d H_PT_;
  Eigen::Matrix3d R_TC_ = Eigen::Matrix3d::Identity();  // kPerspective: camera axes in T
  Eigen::Vector3d centre_T_ = Eigen::Vector3d::Zero();  // kPerspective: camera centre in T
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

// The `cols` x `rows` inner corners of a chessboard in `image`, found by
// cv::findChessboardCorners and refined to sub-pixel precision by cv::cornerSubPix (a window of
// a third of a square), in continuous pixel coordinates, in OpenCV's order (row by row).
// kInvalidArgument "pattern" for fewer than 2 x 2 corners, "undecodable_frame" for an empty
// image; kNotFound "chessboard_not_found". Thread-safe.
core::Result<std::vector<Eigen::Vector2d>> ChessboardCorners(GrayView image, int cols, int rows);

// The camera's pose over a chessboard lying on the table (cv::solvePnP: IPPE, then
// Levenberg-Marquardt), for a camera of known intrinsics and distortion. The table frame is
// the board's, as CalibrateChessboard chooses it: origin at the inner corner nearest the
// image's top-left (undistorted), x along its row, z up towards the camera; the board's top
// face lies `thickness_mm` above the table. Reprojection errors: corners as found against the
// board's corners projected (px), and corners back-projected onto the board's plane against the
// board's corners (mm). kInvalidArgument "pattern" (as CalibrateChessboard, or a negative
// thickness), "intrinsics" when `lens` has none; the errors of ChessboardCorners;
// kInvalidArgument "pose" when no pose is found. Thread-safe.
struct ChessboardPoseFit {
  Eigen::Isometry3d X_CT = Eigen::Isometry3d::Identity();
  std::vector<Eigen::Vector2d> corners_px;  // as found, row by row from the origin
  double square_px = 0;                     // mean square side in the image
  double rms_px = 0;
  double max_px = 0;
  double rms_mm = 0;
  double max_mm = 0;
};
core::Result<ChessboardPoseFit> PoseFromChessboard(GrayView image, int cols, int rows,
                                                   double square_mm, double thickness_mm,
                                                   const CameraCalibration& lens);

// Lens calibration (cv::calibrateCamera, Zhang's method: "A flexible new technique for camera
// calibration", PAMI 2000) from the corners of one chessboard of `cols` x `rows` inner corners
// and `square_mm` squares seen in several frames of width_px x height_px, each view's corners
// as ChessboardCorners gives them. The distortion model has `coefficients` terms: 4 (k1, k2,
// p1, p2), 5 (+ k3) or 8 (+ k4, k5, k6, the rational model). kInvalidArgument "pattern" (as
// CalibrateChessboard, or coefficients not 4, 5 or 8), "views" for fewer than kMinIntrinsicsViews
// views or a view with a different number of corners (named in the message), "frame_size" for
// a non-positive size, "calibration_failed" when the solver fails or finds no finite lens.
// Thread-safe.
inline constexpr int kMinIntrinsicsViews = 3;
struct IntrinsicsOptions {
  int coefficients = 5;
  bool fix_aspect_ratio = false;     // fx = fy
  bool zero_tangential = false;      // p1 = p2 = 0
  bool fix_principal_point = false;  // at the frame centre
};
struct IntrinsicsFit {
  Intrinsics intrinsics;
  std::vector<double> distortion;  // `coefficients` values, OpenCV's order
  Intrinsics intrinsics_std_dev;   // the estimates' standard deviations
  std::vector<double> distortion_std_dev;
  double rms_px = 0;                    // over every corner of every view
  std::vector<double> view_rms_px;      // per view
  std::vector<double> view_tilt_deg;    // angle between each board's normal and the optical axis
  std::vector<Eigen::Isometry3d> X_CB;  // each board B (origin at OpenCV's first corner, z=0)
  double coverage = 0;  // fraction of an 8 x 6 grid of frame cells that hold a corner
};
core::Result<IntrinsicsFit> IntrinsicsFromChessboards(
    std::span<const std::vector<Eigen::Vector2d>> views, int cols, int rows, double square_mm,
    int width_px, int height_px, const IntrinsicsOptions& options = {});

}  // namespace posedb::vision
