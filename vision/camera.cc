#include "vision/camera.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace posedb::vision {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool Finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

Eigen::Vector2d Apply(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = H * Eigen::Vector3d(p.x(), p.y(), 1.0);
  return q.head<2>() / q.z();
}

// A rotation and a translation, last row 0 0 0 1.
bool Rigid(const Eigen::Isometry3d& X) {
  const Eigen::Matrix4d T = X.matrix();
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  return Finite(T) && (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() <= 1e-6 &&
         R.determinant() > 0 && T.row(3).head<3>().norm() <= 1e-9 && std::abs(T(3, 3) - 1) <= 1e-9;
}

// OpenCV's lens model, k1, k2, p1, p2, k3, k4, k5, k6 (absent ones 0).
struct LensTerms {
  double k[8] = {0, 0, 0, 0, 0, 0, 0, 0};
};

LensTerms TermsOf(const std::vector<double>& distortion) {
  LensTerms terms;
  for (size_t i = 0; i < distortion.size() && i < 8; ++i) terms.k[i] = distortion[i];
  return terms;
}

// The distorted normalised point of an ideal one, and the map's Jacobian there (the
// cv::projectPoints formula without the thin-prism and tilt terms).
Eigen::Vector2d Distort(const LensTerms& lens, const Eigen::Vector2d& p,
                        Eigen::Matrix2d* jacobian = nullptr) {
  const double* d = lens.k;
  const double x = p.x();
  const double y = p.y();
  const double r2 = x * x + y * y;
  const double a = 1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  const double b = 1 + r2 * (d[5] + r2 * (d[6] + r2 * d[7]));
  const double radial = a / b;
  const Eigen::Vector2d out(x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x),
                            y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y);
  if (jacobian != nullptr) {
    const double da = d[0] + r2 * (2 * d[1] + 3 * d[4] * r2);
    const double db = d[5] + r2 * (2 * d[6] + 3 * d[7] * r2);
    const double dradial = (da * b - a * db) / (b * b);  // d radial / d r2
    const double cross = 2 * x * y * dradial + 2 * d[2] * x + 2 * d[3] * y;
    *jacobian << radial + 2 * x * x * dradial + 2 * d[2] * y + 6 * d[3] * x, cross, cross,
        radial + 2 * y * y * dradial + 6 * d[2] * y + 2 * d[3] * x;
  }
  return out;
}

// The ideal normalised point that Distort takes to `distorted`: Newton's method from the
// distorted point, halving a step that does not reduce the residual. Converges to rounding
// error wherever the lens map is monotonic (every lens OpenCV calibrates, inside its frame).
Eigen::Vector2d Undistort(const LensTerms& lens, const Eigen::Vector2d& distorted) {
  Eigen::Vector2d p = distorted;
  Eigen::Matrix2d J;
  Eigen::Vector2d residual = Distort(lens, p, &J) - distorted;
  for (int it = 0; it < 50 && residual.norm() > 1e-16; ++it) {
    const double det = J.determinant();
    if (!(std::abs(det) > 1e-12)) break;
    const Eigen::Vector2d step = J.inverse() * residual;
    double scale = 1;
    for (int halving = 0; halving < 30; ++halving, scale *= 0.5) {
      const Eigen::Vector2d q = p - scale * step;
      Eigen::Matrix2d Jq;
      const Eigen::Vector2d rq = Distort(lens, q, &Jq) - distorted;
      if (rq.norm() < residual.norm() || halving == 29) {
        p = q;
        J = Jq;
        residual = rq;
        break;
      }
    }
    if ((scale * step).norm() < 1e-17) break;
  }
  return p;
}

// The extreme inner corner nearest the image's top-left of `key` (cols x rows, OpenCV's
// order): the permutation that lists the corners row by row from it.
std::vector<int> OrderFromTopLeft(const std::vector<Eigen::Vector2d>& key, int cols, int rows) {
  bool flip_i = false;
  bool flip_j = false;
  double best = std::numeric_limits<double>::infinity();
  for (int fi = 0; fi < 2; ++fi) {
    for (int fj = 0; fj < 2; ++fj) {
      const double d =
          key[static_cast<size_t>((fj ? rows - 1 : 0) * cols + (fi ? cols - 1 : 0))].norm();
      if (d < best) {
        best = d;
        flip_i = fi == 1;
        flip_j = fj == 1;
      }
    }
  }
  std::vector<int> order;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      order.push_back((flip_j ? rows - 1 - j : j) * cols + (flip_i ? cols - 1 - i : i));
    }
  }
  return order;
}

double MeanSquarePx(const std::vector<Eigen::Vector2d>& corners, int cols, int rows) {
  double side = 0;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i + 1 < cols; ++i) {
      side += (corners[static_cast<size_t>(j * cols + i + 1)] -
               corners[static_cast<size_t>(j * cols + i)])
                  .norm();
    }
  }
  return side / (rows * (cols - 1));
}

core::Status CheckPattern(int cols, int rows, double square_mm) {
  if (cols < 2 || rows < 2 || !(square_mm > 0) || !std::isfinite(square_mm)) {
    return core::InvalidArgumentError(
        "pattern", "a chessboard needs at least 2 x 2 inner corners and a positive square size");
  }
  return core::OkStatus();
}

cv::Mat CameraMatrixOf(const Intrinsics& k) {
  return (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
}

Eigen::Isometry3d IsometryOf(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.matrix()(r, c) = R.at<double>(r, c);
    X.matrix()(r, 3) = tvec.at<double>(r);
  }
  return X;
}

}  // namespace

std::string_view TableMappingName(TableMapping mapping) {
  switch (mapping) {
    case TableMapping::kHomography:
      return "homography";
    case TableMapping::kPerspective:
      return "perspective";
    case TableMapping::kScale:
      break;
  }
  return "scale";
}

std::string_view PolarityName(Polarity polarity) {
  switch (polarity) {
    case Polarity::kDarkOnLight:
      return "dark_on_light";
    case Polarity::kLightOnDark:
      return "light_on_dark";
    case Polarity::kAuto:
      break;
  }
  return "auto";
}

std::optional<Polarity> PolarityFromName(std::string_view name) {
  if (name == "auto") return Polarity::kAuto;
  if (name == "dark_on_light") return Polarity::kDarkOnLight;
  if (name == "light_on_dark") return Polarity::kLightOnDark;
  return std::nullopt;
}

core::Status ValidateCalibration(const CameraCalibration& c) {
  if (c.mapping == TableMapping::kScale) {
    if (!(c.mm_per_px > 0) || !std::isfinite(c.mm_per_px)) {
      return core::InvalidArgumentError("mm_per_px", "mm_per_px must be positive and finite");
    }
    if (!c.origin_px.allFinite()) {
      return core::InvalidArgumentError("origin_px", "origin_px must be two finite numbers");
    }
  } else if (c.mapping == TableMapping::kHomography) {
    const double norm = c.H_TP.norm();
    if (!Finite(c.H_TP) || !(norm > 0) ||
        std::abs(c.H_TP.determinant()) <= 1e-12 * norm * norm * norm) {
      return core::InvalidArgumentError("homography",
                                        "the homography must be finite and invertible");
    }
  }
  if (c.intrinsics) {
    const Intrinsics& k = *c.intrinsics;
    if (!(k.fx > 0) || !(k.fy > 0) || !std::isfinite(k.fx) || !std::isfinite(k.fy) ||
        !std::isfinite(k.cx) || !std::isfinite(k.cy)) {
      return core::InvalidArgumentError("intrinsics",
                                        "intrinsics need positive fx, fy and finite cx, cy");
    }
  }
  if (!c.distortion.empty()) {
    const size_t n = c.distortion.size();
    if (n != 4 && n != 5 && n != 8) {
      return core::InvalidArgumentError(
          "distortion",
          "distortion takes 4, 5 or 8 coefficients (k1, k2, p1, p2[, k3[, k4, k5, "
          "k6]]), not " +
              std::to_string(n));
    }
    if (!c.intrinsics) {
      return core::InvalidArgumentError("distortion", "distortion needs intrinsics");
    }
    for (double d : c.distortion) {
      if (!std::isfinite(d)) {
        return core::InvalidArgumentError("distortion", "distortion coefficients must be finite");
      }
    }
  }
  if (!(c.height_mm >= 0) || !std::isfinite(c.height_mm)) {
    return core::InvalidArgumentError("height_mm", "height_mm must be zero or positive");
  }
  if (c.mapping == TableMapping::kPerspective) {
    if (!c.intrinsics) {
      return core::InvalidArgumentError("intrinsics",
                                        "a perspective camera (X_CT) needs intrinsics");
    }
    if (!Rigid(c.X_CT)) {
      return core::InvalidArgumentError("X_CT",
                                        "X_CT must be a rigid transform (rotation and "
                                        "translation, last row 0 0 0 1)");
    }
    const Eigen::Matrix3d R_TC = c.X_CT.linear().transpose();
    const Eigen::Vector3d centre_T = -R_TC * c.X_CT.translation();
    if (!(centre_T.z() > 0)) {
      return core::InvalidArgumentError(
          "X_CT", "X_CT puts the camera centre at or below the table (z = " +
                      std::to_string(centre_T.z()) + " mm in the table frame)");
    }
    if (!(R_TC.col(2).z() < 0)) {
      return core::InvalidArgumentError("X_CT",
                                        "X_CT turns the optical axis away from the table (its z "
                                        "axis must point down, towards the table)");
    }
    if (c.height_mm > 0 && std::abs(c.height_mm - centre_T.z()) > 0.5) {
      return core::InvalidArgumentError(
          "height_mm", "height_mm (" + std::to_string(c.height_mm) +
                           ") disagrees with the camera centre's height from X_CT (" +
                           std::to_string(centre_T.z()) + " mm); leave it out");
    }
  }
  if (!Rigid(c.X_WT)) {
    return core::InvalidArgumentError("T_cam_table",
                                      "T_cam_table must be a rigid transform (rotation and "
                                      "translation, last row 0 0 0 1)");
  }
  return core::OkStatus();
}

core::Result<CameraModel> CameraModel::Create(const CameraCalibration& calibration) {
  POSEDB_RETURN_IF_ERROR(ValidateCalibration(calibration));
  return CameraModel(calibration);
}

CameraModel::CameraModel(const CameraCalibration& calibration) : calibration_(calibration) {
  if (calibration.mapping == TableMapping::kScale) {
    const double m = calibration.mm_per_px;
    const Eigen::Vector2d o = calibration.origin_px;
    H_TP_ << m, 0, -o.x() * m, 0, -m, o.y() * m, 0, 0, 1;
    H_PT_ = H_TP_.inverse();
  } else if (calibration.mapping == TableMapping::kHomography) {
    H_TP_ = calibration.H_TP / calibration.H_TP(2, 2);
    H_PT_ = H_TP_.inverse();
  } else {
    // The table plane z = 0 to undistorted pixels: K [r1 r2 t] (Hartley and Zisserman, "Multiple
    // View Geometry", 2nd ed., section 8.1.1), K with the half pixel of the convention.
    const Intrinsics& k = *calibration.intrinsics;
    R_TC_ = calibration.X_CT.linear().transpose();
    centre_T_ = -R_TC_ * calibration.X_CT.translation();
    calibration_.height_mm = centre_T_.z();
    Eigen::Matrix3d K;
    K << k.fx, 0, k.cx + 0.5, 0, k.fy, k.cy + 0.5, 0, 0, 1;
    Eigen::Matrix3d Rt;
    Rt.col(0) = calibration.X_CT.linear().col(0);
    Rt.col(1) = calibration.X_CT.linear().col(1);
    Rt.col(2) = calibration.X_CT.translation();
    H_PT_ = K * Rt;
    H_TP_ = H_PT_.inverse();
    H_TP_ /= H_TP_(2, 2);
  }
}

Eigen::Vector2d CameraModel::PixelOfNormalised(const Eigen::Vector2d& xy) const {
  const Intrinsics& k = *calibration_.intrinsics;
  const Eigen::Vector2d d = has_distortion() ? Distort(TermsOf(calibration_.distortion), xy) : xy;
  return {k.fx * d.x() + k.cx + 0.5, k.fy * d.y() + k.cy + 0.5};
}

Eigen::Vector2d CameraModel::NormalisedOfPixel(const Eigen::Vector2d& p_px) const {
  const Intrinsics& k = *calibration_.intrinsics;
  const Eigen::Vector2d d((p_px.x() - 0.5 - k.cx) / k.fx, (p_px.y() - 0.5 - k.cy) / k.fy);
  return has_distortion() ? Undistort(TermsOf(calibration_.distortion), d) : d;
}

// An undistorted pixel of the plane mappings, distorted by the lens.
Eigen::Vector2d CameraModel::Distorted(const Eigen::Vector2d& p_px) const {
  if (!has_distortion()) return p_px;
  const Intrinsics& k = *calibration_.intrinsics;
  return PixelOfNormalised({(p_px.x() - 0.5 - k.cx) / k.fx, (p_px.y() - 0.5 - k.cy) / k.fy});
}

// The inverse of Distorted.
Eigen::Vector2d CameraModel::Undistorted(const Eigen::Vector2d& p_px) const {
  if (!has_distortion()) return p_px;
  const Intrinsics& k = *calibration_.intrinsics;
  const Eigen::Vector2d xy = NormalisedOfPixel(p_px);
  return {k.fx * xy.x() + k.cx + 0.5, k.fy * xy.y() + k.cy + 0.5};
}

Eigen::Vector2d CameraModel::TableOfPixel(const Eigen::Vector2d& p_px) const {
  if (calibration_.mapping == TableMapping::kPerspective) {
    return TableOfPixelAtHeight(p_px, 0).head<2>();
  }
  return Apply(H_TP_, Undistorted(p_px));
}

Eigen::Vector2d CameraModel::PixelOfTable(const Eigen::Vector2d& p_T) const {
  if (calibration_.mapping == TableMapping::kPerspective) {
    return PixelOfPoint({p_T.x(), p_T.y(), 0});
  }
  return Distorted(Apply(H_PT_, p_T));
}

Eigen::Vector2d CameraModel::PixelOfPoint(const Eigen::Vector3d& p_T) const {
  if (calibration_.mapping == TableMapping::kPerspective) {
    const Eigen::Vector3d p_C = calibration_.X_CT * p_T;
    if (!(p_C.z() > 0)) return {kNaN, kNaN};
    return PixelOfNormalised(p_C.head<2>() / p_C.z());
  }
  const std::optional<Eigen::Vector3d> centre_T = CameraCentre_T();
  if (!centre_T || p_T.z() == 0) return PixelOfTable(p_T.head<2>());
  if (!(p_T.z() < centre_T->z())) return {kNaN, kNaN};
  // Where the ray from the centre through p_T meets the table.
  const double s = centre_T->z() / (centre_T->z() - p_T.z());
  return PixelOfTable(centre_T->head<2>() + (p_T.head<2>() - centre_T->head<2>()) * s);
}

Eigen::Vector3d CameraModel::TableOfPixelAtHeight(const Eigen::Vector2d& p_px, double z_mm) const {
  if (calibration_.mapping == TableMapping::kPerspective) {
    const Eigen::Vector2d xy = NormalisedOfPixel(p_px);
    const Eigen::Vector3d ray_T = R_TC_ * Eigen::Vector3d(xy.x(), xy.y(), 1);
    const double s = (z_mm - centre_T_.z()) / ray_T.z();
    if (!(s > 0) || !std::isfinite(s)) return Eigen::Vector3d::Constant(kNaN);
    return centre_T_ + s * ray_T;
  }
  const Eigen::Vector2d q_T = TableOfPixel(p_px);
  const std::optional<Eigen::Vector3d> centre_T = CameraCentre_T();
  if (!centre_T || z_mm == 0) return {q_T.x(), q_T.y(), z_mm};
  if (!(z_mm < centre_T->z())) return Eigen::Vector3d::Constant(kNaN);
  // Similar triangles along the ray from the centre (ParallaxCorrected, at any height).
  const Eigen::Vector2d p =
      centre_T->head<2>() + (q_T - centre_T->head<2>()) * ((centre_T->z() - z_mm) / centre_T->z());
  return {p.x(), p.y(), z_mm};
}

std::optional<Eigen::Vector3d> CameraModel::CameraCentre_T() const {
  if (calibration_.mapping == TableMapping::kPerspective) return centre_T_;
  if (!(calibration_.height_mm > 0) || !calibration_.intrinsics) return std::nullopt;
  const Eigen::Vector2d nadir = NadirTable(0, 0);
  return Eigen::Vector3d(nadir.x(), nadir.y(), calibration_.height_mm);
}

Eigen::Matrix2d CameraModel::Jacobian(const Eigen::Vector2d& p_px) const {
  constexpr double h = 0.5;
  Eigen::Matrix2d J;
  J.col(0) =
      (TableOfPixel(p_px + Eigen::Vector2d(h, 0)) - TableOfPixel(p_px - Eigen::Vector2d(h, 0))) /
      (2 * h);
  J.col(1) =
      (TableOfPixel(p_px + Eigen::Vector2d(0, h)) - TableOfPixel(p_px - Eigen::Vector2d(0, h))) /
      (2 * h);
  return J;
}

Eigen::Vector2d CameraModel::NadirTable(int width_px, int height_px) const {
  if (calibration_.mapping == TableMapping::kPerspective) return centre_T_.head<2>();
  if (calibration_.intrinsics) {
    return TableOfPixel({calibration_.intrinsics->cx + 0.5, calibration_.intrinsics->cy + 0.5});
  }
  return TableOfPixel({width_px / 2.0, height_px / 2.0});
}

Eigen::Vector2d ParallaxCorrected(const Eigen::Vector2d& p_T, const Eigen::Vector2d& nadir_T,
                                  double height_mm, double z_mm) {
  if (!(height_mm > 0) || z_mm <= 0 || height_mm <= z_mm) return p_T;
  return nadir_T + (p_T - nadir_T) * ((height_mm - z_mm) / height_mm);
}

core::Result<HomographyFit> HomographyFromPoints(std::span<const Eigen::Vector2d> p_px,
                                                 std::span<const Eigen::Vector2d> p_T) {
  if (p_px.size() != p_T.size()) {
    return core::InvalidArgumentError("points", "as many table points as pixels are needed");
  }
  if (p_px.size() < 4) {
    return core::InvalidArgumentError(
        "points", "a homography needs at least 4 point pairs, got " + std::to_string(p_px.size()));
  }
  std::vector<cv::Point2d> src;
  std::vector<cv::Point2d> dst;
  for (size_t i = 0; i < p_px.size(); ++i) {
    if (!p_px[i].allFinite() || !p_T[i].allFinite()) {
      return core::InvalidArgumentError("points", "point coordinates must be finite");
    }
    src.emplace_back(p_px[i].x(), p_px[i].y());
    dst.emplace_back(p_T[i].x(), p_T[i].y());
  }
  // No three of the first points may be collinear for the fit to be determined: check that the
  // points span two dimensions on both sides.
  for (std::vector<cv::Point2d>* points : {&src, &dst}) {
    cv::Mat data(static_cast<int>(points->size()), 2, CV_64F, points->data());
    cv::PCA pca(data, cv::noArray(), cv::PCA::DATA_AS_ROW);
    const double major = pca.eigenvalues.at<double>(0);
    const double minor = pca.eigenvalues.rows > 1 ? pca.eigenvalues.at<double>(1) : 0;
    if (!(major > 0) || minor < 1e-8 * major) {
      return core::InvalidArgumentError("points", "the points lie on a line");
    }
  }
  cv::Mat H;
  try {
    H = cv::findHomography(src, dst, 0);
  } catch (const cv::Exception& e) {
    return core::InvalidArgumentError("points", std::string("no homography fits: ") + e.what());
  }
  if (H.empty()) {
    return core::InvalidArgumentError("points", "no homography fits these points (degenerate)");
  }
  HomographyFit fit;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) fit.H_TP(r, c) = H.at<double>(r, c);
  }
  fit.H_TP /= fit.H_TP(2, 2);
  double sum = 0;
  for (size_t i = 0; i < p_px.size(); ++i) {
    const double e = (Apply(fit.H_TP, p_px[i]) - p_T[i]).norm();
    sum += e * e;
    fit.max_mm = std::max(fit.max_mm, e);
  }
  fit.rms_mm = std::sqrt(sum / static_cast<double>(p_px.size()));
  return fit;
}

core::Result<std::vector<Eigen::Vector2d>> ChessboardCorners(GrayView image, int cols, int rows) {
  if (cols < 2 || rows < 2) {
    return core::InvalidArgumentError("pattern", "a chessboard needs at least 2 x 2 inner corners");
  }
  if (image.empty()) return core::InvalidContentError("undecodable_frame", "the image is empty");
  const cv::Mat mat(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.data),
                    static_cast<size_t>(image.stride));
  std::vector<cv::Point2f> found;
  try {
    const bool ok =
        cv::findChessboardCorners(mat, cv::Size(cols, rows), found,
                                  cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (!ok || found.size() != static_cast<size_t>(cols * rows)) {
      return core::InvalidContentError("chessboard_not_found",
                                       "no " + std::to_string(cols) + " x " + std::to_string(rows) +
                                           " chessboard (inner corners) was found in the image");
    }
    // The refinement window: about a third of a square, at least 2 px.
    double side = 0;
    for (int j = 0; j < rows; ++j) {
      for (int i = 0; i + 1 < cols; ++i) {
        side += cv::norm(found[j * cols + i + 1] - found[j * cols + i]);
      }
    }
    side /= rows * (cols - 1);
    const int half = std::clamp(static_cast<int>(side / 3), 2, 15);
    cv::cornerSubPix(mat, found, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  } catch (const cv::Exception& e) {
    return core::InvalidContentError("undecodable_frame",
                                     std::string("chessboard detection failed: ") + e.what());
  }
  // OpenCV's corners are continuous coordinates with pixel centres at integers.
  std::vector<Eigen::Vector2d> corners;
  corners.reserve(found.size());
  for (const cv::Point2f& p : found) corners.emplace_back(p.x + 0.5, p.y + 0.5);
  return corners;
}

core::Result<ChessboardFit> CalibrateChessboard(GrayView image, int cols, int rows,
                                                double square_mm, const CameraCalibration* lens) {
  POSEDB_RETURN_IF_ERROR(CheckPattern(cols, rows, square_mm));
  POSEDB_ASSIGN_OR_RETURN(const std::vector<Eigen::Vector2d> found,
                          ChessboardCorners(image, cols, rows));
  std::optional<CameraModel> lens_model;
  if (lens != nullptr && lens->intrinsics) {
    CameraCalibration only_lens = *lens;
    only_lens.mapping = TableMapping::kHomography;
    only_lens.H_TP = Eigen::Matrix3d::Identity();
    only_lens.height_mm = 0;
    POSEDB_ASSIGN_OR_RETURN(CameraModel model, CameraModel::Create(only_lens));
    lens_model = model;
  }
  // Undistorted, and ordered from the extreme corner nearest the image's top-left.
  std::vector<Eigen::Vector2d> undistorted;
  for (const Eigen::Vector2d& p : found) {
    undistorted.push_back(lens_model ? lens_model->TableOfPixel(p) : p);
  }
  ChessboardFit fit;
  std::vector<Eigen::Vector2d> board;
  const std::vector<int> order = OrderFromTopLeft(undistorted, cols, rows);
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      fit.corners_px.push_back(undistorted[static_cast<size_t>(order[j * cols + i])]);
      board.emplace_back(i * square_mm, -j * square_mm);
    }
  }
  POSEDB_ASSIGN_OR_RETURN(fit.homography, HomographyFromPoints(fit.corners_px, board));
  // Right-handed seen from above: image down is table -y, so the map's determinant is negative.
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const auto& p : fit.corners_px) centre += p;
  centre /= static_cast<double>(fit.corners_px.size());
  const Eigen::Vector3d q = fit.homography.H_TP * Eigen::Vector3d(centre.x(), centre.y(), 1);
  const Eigen::Vector3d qu = fit.homography.H_TP * Eigen::Vector3d(centre.x() + 1, centre.y(), 1);
  const Eigen::Vector3d qv = fit.homography.H_TP * Eigen::Vector3d(centre.x(), centre.y() + 1, 1);
  Eigen::Matrix2d J;
  J.col(0) = qu.head<2>() / qu.z() - q.head<2>() / q.z();
  J.col(1) = qv.head<2>() / qv.z() - q.head<2>() / q.z();
  if (J.determinant() > 0) {
    for (auto& b : board) b.y() = -b.y();
    POSEDB_ASSIGN_OR_RETURN(fit.homography, HomographyFromPoints(fit.corners_px, board));
  }
  fit.square_px = MeanSquarePx(fit.corners_px, cols, rows);
  return fit;
}

core::Result<ChessboardPoseFit> PoseFromChessboard(GrayView image, int cols, int rows,
                                                   double square_mm, double thickness_mm,
                                                   const CameraCalibration& lens) {
  POSEDB_RETURN_IF_ERROR(CheckPattern(cols, rows, square_mm));
  if (!(thickness_mm >= 0) || !std::isfinite(thickness_mm)) {
    return core::InvalidArgumentError("pattern", "the board's thickness must be zero or positive");
  }
  if (!lens.intrinsics) {
    return core::InvalidArgumentError("intrinsics",
                                      "the camera's pose needs its intrinsics (calibrate them, or "
                                      "give them with the camera)");
  }
  CameraCalibration only_lens = lens;
  only_lens.mapping = TableMapping::kHomography;
  only_lens.H_TP = Eigen::Matrix3d::Identity();
  only_lens.height_mm = 0;
  POSEDB_ASSIGN_OR_RETURN(const CameraModel lens_model, CameraModel::Create(only_lens));
  POSEDB_ASSIGN_OR_RETURN(const std::vector<Eigen::Vector2d> found,
                          ChessboardCorners(image, cols, rows));
  std::vector<Eigen::Vector2d> undistorted;
  for (const Eigen::Vector2d& p : found) undistorted.push_back(lens_model.TableOfPixel(p));
  const std::vector<int> order = OrderFromTopLeft(undistorted, cols, rows);

  // The board frame B: the ordered corners at (i, -j) squares; solved, then turned over when
  // that puts the camera below the board (the board's rows ran the other way).
  ChessboardPoseFit fit;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> pixels;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      const Eigen::Vector2d& p = found[static_cast<size_t>(order[j * cols + i])];
      fit.corners_px.push_back(p);
      object.emplace_back(i * square_mm, -j * square_mm, 0);
      pixels.emplace_back(p.x() - 0.5, p.y() - 0.5);
    }
  }
  const cv::Mat K = CameraMatrixOf(*lens.intrinsics);
  const cv::Mat D(lens.distortion, true);
  cv::Mat rvec;
  cv::Mat tvec;
  try {
    if (!cv::solvePnP(object, pixels, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
      return core::InvalidContentError("pose", "no camera pose fits the chessboard's corners");
    }
    cv::solvePnPRefineLM(
        object, pixels, K, D, rvec, tvec,
        cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-12));
  } catch (const cv::Exception& e) {
    return core::InvalidContentError("pose", std::string("solvePnP failed: ") + e.what());
  }
  Eigen::Isometry3d X_CB = IsometryOf(rvec, tvec);
  double y_sign = -1;
  if ((X_CB.inverse().translation()).z() < 0) {
    X_CB = X_CB * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX());
    y_sign = 1;
  }
  // The table lies thickness_mm below the board's face: p_B = p_T - (0, 0, thickness).
  fit.X_CT = X_CB * Eigen::Translation3d(0, 0, -thickness_mm);
  CameraCalibration posed = lens;
  posed.mapping = TableMapping::kPerspective;
  posed.X_CT = fit.X_CT;
  posed.height_mm = 0;
  auto model = CameraModel::Create(posed);
  if (!model.ok()) {
    return core::InvalidContentError(
        "pose",
        "the chessboard gives no camera pose above the table (" + model.status().message() + ")");
  }
  double sum_px = 0;
  double sum_mm = 0;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      const size_t n = static_cast<size_t>(j * cols + i);
      const Eigen::Vector3d p_T(i * square_mm, y_sign * j * square_mm, thickness_mm);
      const double e_px = (model->PixelOfPoint(p_T) - fit.corners_px[n]).norm();
      const double e_mm =
          (model->TableOfPixelAtHeight(fit.corners_px[n], thickness_mm) - p_T).norm();
      sum_px += e_px * e_px;
      sum_mm += e_mm * e_mm;
      fit.max_px = std::max(fit.max_px, e_px);
      fit.max_mm = std::max(fit.max_mm, e_mm);
    }
  }
  const double n = static_cast<double>(cols * rows);
  fit.rms_px = std::sqrt(sum_px / n);
  fit.rms_mm = std::sqrt(sum_mm / n);
  fit.square_px = MeanSquarePx(fit.corners_px, cols, rows);
  return fit;
}

core::Result<IntrinsicsFit> IntrinsicsFromChessboards(
    std::span<const std::vector<Eigen::Vector2d>> views, int cols, int rows, double square_mm,
    int width_px, int height_px, const IntrinsicsOptions& options) {
  POSEDB_RETURN_IF_ERROR(CheckPattern(cols, rows, square_mm));
  const int n = options.coefficients;
  if (n != 4 && n != 5 && n != 8) {
    return core::InvalidArgumentError(
        "pattern", "the lens model takes 4, 5 or 8 coefficients, not " + std::to_string(n));
  }
  if (width_px <= 0 || height_px <= 0) {
    return core::InvalidContentError("frame_size", "the frames need a positive size");
  }
  if (views.size() < static_cast<size_t>(kMinIntrinsicsViews)) {
    return core::InvalidArgumentError(
        "views", "a lens calibration needs at least " + std::to_string(kMinIntrinsicsViews) +
                     " views of the chessboard (8 or more, tilted differently, are better), got " +
                     std::to_string(views.size()));
  }
  const size_t corners = static_cast<size_t>(cols * rows);
  std::vector<cv::Point3f> board;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      board.emplace_back(static_cast<float>(i * square_mm), static_cast<float>(j * square_mm), 0);
    }
  }
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> pixels;
  constexpr int kGridX = 8;
  constexpr int kGridY = 6;
  std::vector<bool> covered(kGridX * kGridY, false);
  for (size_t v = 0; v < views.size(); ++v) {
    if (views[v].size() != corners) {
      return core::InvalidArgumentError("views", "view " + std::to_string(v) + " has " +
                                                     std::to_string(views[v].size()) +
                                                     " corners, not " + std::to_string(corners));
    }
    std::vector<cv::Point2f> image;
    for (const Eigen::Vector2d& p : views[v]) {
      if (!p.allFinite()) {
        return core::InvalidArgumentError("views",
                                          "view " + std::to_string(v) + " has a non-finite corner");
      }
      image.emplace_back(static_cast<float>(p.x() - 0.5), static_cast<float>(p.y() - 0.5));
      const int gx = std::clamp(static_cast<int>(p.x() * kGridX / width_px), 0, kGridX - 1);
      const int gy = std::clamp(static_cast<int>(p.y() * kGridY / height_px), 0, kGridY - 1);
      covered[static_cast<size_t>(gy * kGridX + gx)] = true;
    }
    object.push_back(board);
    pixels.push_back(std::move(image));
  }
  int flags = 0;
  if (n == 4) flags |= cv::CALIB_FIX_K3;
  if (n == 8) flags |= cv::CALIB_RATIONAL_MODEL;
  if (options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  if (options.zero_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  if (options.fix_principal_point) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat D;
  std::vector<cv::Mat> rvecs;
  std::vector<cv::Mat> tvecs;
  cv::Mat std_intrinsics;
  cv::Mat std_extrinsics;
  cv::Mat view_errors;
  IntrinsicsFit fit;
  try {
    fit.rms_px = cv::calibrateCamera(
        object, pixels, cv::Size(width_px, height_px), K, D, rvecs, tvecs, std_intrinsics,
        std_extrinsics, view_errors, flags,
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
  } catch (const cv::Exception& e) {
    return core::InvalidContentError("calibration_failed",
                                     std::string("the lens calibration failed: ") + e.what());
  }
  fit.intrinsics = {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2)};
  for (int i = 0; i < n && i < static_cast<int>(D.total()); ++i) {
    fit.distortion.push_back(D.at<double>(i));
  }
  auto sd = [&](int i) {
    return i < static_cast<int>(std_intrinsics.total()) ? std_intrinsics.at<double>(i) : 0.0;
  };
  fit.intrinsics_std_dev = {sd(0), sd(1), sd(2), sd(3)};
  for (int i = 0; i < n; ++i) fit.distortion_std_dev.push_back(sd(4 + i));
  for (size_t v = 0; v < views.size(); ++v) {
    fit.view_rms_px.push_back(view_errors.at<double>(static_cast<int>(v)));
    const Eigen::Isometry3d X_CB = IsometryOf(rvecs[v], tvecs[v]);
    fit.X_CB.push_back(X_CB);
    const double c = std::clamp(std::abs(X_CB.linear().col(2).z()), 0.0, 1.0);
    fit.view_tilt_deg.push_back(std::acos(c) * 180 / M_PI);
  }
  fit.coverage = static_cast<double>(std::count(covered.begin(), covered.end(), true)) /
                 static_cast<double>(covered.size());
  const bool finite = std::isfinite(fit.rms_px) && std::isfinite(fit.intrinsics.fx) &&
                      std::isfinite(fit.intrinsics.fy) && std::isfinite(fit.intrinsics.cx) &&
                      std::isfinite(fit.intrinsics.cy) &&
                      std::all_of(fit.distortion.begin(), fit.distortion.end(),
                                  [](double d) { return std::isfinite(d); });
  if (!finite || !(fit.intrinsics.fx > 0) || !(fit.intrinsics.fy > 0) ||
      static_cast<int>(fit.distortion.size()) != n) {
    return core::InvalidContentError("calibration_failed",
                                     "the lens calibration found no finite lens (are the views "
                                     "all alike? tilt the board differently in each)");
  }
  return fit;
}

}  // namespace posedb::vision
