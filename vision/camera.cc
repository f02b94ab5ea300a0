#include "vision/camera.h"

#include <cmath>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace posedb::vision {
namespace {

bool Finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

Eigen::Vector2d Apply(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = H * Eigen::Vector3d(p.x(), p.y(), 1.0);
  return q.head<2>() / q.z();
}

}  // namespace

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
  } else {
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
  const Eigen::Matrix4d T = c.X_WT.matrix();
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if (!Finite(T) || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
      R.determinant() < 0 || T.row(3).head<3>().norm() > 1e-9 || std::abs(T(3, 3) - 1) > 1e-9) {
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
  } else {
    H_TP_ = calibration.H_TP / calibration.H_TP(2, 2);
  }
  H_PT_ = H_TP_.inverse();
}

// OpenCV's lens model (k1, k2, p1, p2, k3, k4, k5, k6) on normalised coordinates.
Eigen::Vector2d CameraModel::Distorted(const Eigen::Vector2d& p_px) const {
  if (!has_distortion()) return p_px;
  const Intrinsics& K = *calibration_.intrinsics;
  double d[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  for (size_t i = 0; i < calibration_.distortion.size(); ++i) d[i] = calibration_.distortion[i];
  const double x = (p_px.x() - K.cx) / K.fx;
  const double y = (p_px.y() - K.cy) / K.fy;
  const double r2 = x * x + y * y;
  const double radial =
      (1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]))) / (1 + r2 * (d[5] + r2 * (d[6] + r2 * d[7])));
  const double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  return {K.cx + K.fx * xd, K.cy + K.fy * yd};
}

// The inverse of Distorted by fixed-point iteration (as OpenCV's undistortPoints).
Eigen::Vector2d CameraModel::Undistorted(const Eigen::Vector2d& p_px) const {
  if (!has_distortion()) return p_px;
  const Intrinsics& K = *calibration_.intrinsics;
  double d[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  for (size_t i = 0; i < calibration_.distortion.size(); ++i) d[i] = calibration_.distortion[i];
  const double xd = (p_px.x() - K.cx) / K.fx;
  const double yd = (p_px.y() - K.cy) / K.fy;
  double x = xd;
  double y = yd;
  for (int it = 0; it < 30; ++it) {
    const double r2 = x * x + y * y;
    const double icdist =
        (1 + r2 * (d[5] + r2 * (d[6] + r2 * d[7]))) / (1 + r2 * (d[0] + r2 * (d[1] + r2 * d[4])));
    const double dx = 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
    const double dy = d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
    x = (xd - dx) * icdist;
    y = (yd - dy) * icdist;
  }
  return {K.cx + K.fx * x, K.cy + K.fy * y};
}

Eigen::Vector2d CameraModel::TableOfPixel(const Eigen::Vector2d& p_px) const {
  return Apply(H_TP_, Undistorted(p_px));
}

Eigen::Vector2d CameraModel::PixelOfTable(const Eigen::Vector2d& p_T) const {
  return Distorted(Apply(H_PT_, p_T));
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
  if (calibration_.intrinsics) {
    return TableOfPixel({calibration_.intrinsics->cx, calibration_.intrinsics->cy});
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

core::Result<ChessboardFit> CalibrateChessboard(GrayView image, int cols, int rows,
                                                double square_mm, const CameraCalibration* lens) {
  if (cols < 2 || rows < 2 || !(square_mm > 0) || !std::isfinite(square_mm)) {
    return core::InvalidArgumentError(
        "pattern", "a chessboard needs at least 2 x 2 inner corners and a positive square size");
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
  std::optional<CameraModel> lens_model;
  if (lens != nullptr && lens->intrinsics) {
    CameraCalibration only_lens = *lens;
    only_lens.mapping = TableMapping::kHomography;
    only_lens.H_TP = Eigen::Matrix3d::Identity();
    POSEDB_ASSIGN_OR_RETURN(CameraModel model, CameraModel::Create(only_lens));
    lens_model = model;
  }
  auto corner = [&](int i, int j) {
    // OpenCV's corners are continuous coordinates with pixel centres at integers.
    const cv::Point2f p = found[static_cast<size_t>(j * cols + i)];
    Eigen::Vector2d p_px(p.x + 0.5, p.y + 0.5);
    return lens_model ? lens_model->TableOfPixel(p_px) : p_px;
  };
  // The origin: the extreme corner nearest the image's top-left.
  bool flip_i = false;
  bool flip_j = false;
  double best = std::numeric_limits<double>::infinity();
  for (int fi = 0; fi < 2; ++fi) {
    for (int fj = 0; fj < 2; ++fj) {
      const double d = corner(fi ? cols - 1 : 0, fj ? rows - 1 : 0).norm();
      if (d < best) {
        best = d;
        flip_i = fi == 1;
        flip_j = fj == 1;
      }
    }
  }
  ChessboardFit fit;
  std::vector<Eigen::Vector2d> board;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i < cols; ++i) {
      fit.corners_px.push_back(corner(flip_i ? cols - 1 - i : i, flip_j ? rows - 1 - j : j));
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
  double side = 0;
  for (int j = 0; j < rows; ++j) {
    for (int i = 0; i + 1 < cols; ++i) {
      side += (fit.corners_px[j * cols + i + 1] - fit.corners_px[j * cols + i]).norm();
    }
  }
  fit.square_px = side / (rows * (cols - 1));
  return fit;
}

}  // namespace posedb::vision
