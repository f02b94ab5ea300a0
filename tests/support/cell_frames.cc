#include "tests/support/cell_frames.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace posedb::testing {
namespace {

constexpr double kPi = 3.14159265358979323846;

cv::Mat CameraMatrix(const vision::Intrinsics& k) {
  return (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
}

// OpenCV's ideal (undistorted) pixel coordinates of distorted ones, converged far below what
// the frames resolve; the map is checked against cv::projectPoints.
std::vector<cv::Point2d> Undistorted(const CellCamera& camera,
                                     const std::vector<cv::Point2d>& distorted) {
  if (camera.distortion.empty()) return distorted;
  const cv::Mat K = CameraMatrix(camera.intrinsics);
  const cv::Mat D(camera.distortion, true);
  std::vector<cv::Point2d> ideal;
  cv::undistortPoints(distorted, ideal, K, D, cv::noArray(), K,
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-9));
  return ideal;
}

// The supersampled undistorted image: canvas pixel (i, j) has its centre at OpenCV ideal pixel
// origin + (i + 0.5, j + 0.5) / scale - 0.5.
struct Canvas {
  int width = 0;
  int height = 0;
  int scale = 1;
  cv::Point2d origin;  // ideal OpenCV pixel coordinates of the canvas's top-left corner + 0.5
  cv::Mat radiance;    // CV_32F
  cv::Mat depth;       // CV_32F, camera z (mm)
  cv::Mat cover;       // CV_32F, 1 where a part is seen

  cv::Point2d IdealOf(double i, double j) const {
    return {origin.x + i / scale - 0.5, origin.y + j / scale - 0.5};
  }
  // Continuous canvas coordinates (centres at half-integers) of an ideal OpenCV pixel.
  cv::Point2d CanvasOf(const cv::Point2d& ideal) const {
    return {(ideal.x + 0.5 - origin.x) * scale, (ideal.y + 0.5 - origin.y) * scale};
  }
};

double Illumination(const CellScene& scene, const Eigen::Vector3d& normal_T,
                    const Eigen::Vector3d& p_T) {
  const double lambert = std::max(0.0, normal_T.dot(scene.light_T));
  return (scene.ambient + scene.light * lambert) *
         std::max(0.0, 1 + scene.gradient_per_mm.dot(p_T.head<2>()));
}

double TableAlbedo(const CellScene& scene, const Eigen::Isometry3d& X_BT,
                   const Eigen::Vector3d& p_T) {
  if (!scene.chessboard) return scene.table_albedo;
  const CellChessboard& board = *scene.chessboard;
  const Eigen::Vector3d p_B = X_BT * p_T;
  const double a = p_B.x() / board.square_mm;
  const double b = -p_B.y() / board.square_mm;
  const double m = board.margin_squares;
  if (a < -1 - m || a > board.cols + m || b < -1 - m || b > board.rows + m) {
    return scene.table_albedo;
  }
  if (a < -1 || a >= board.cols || b < -1 || b >= board.rows) return board.light_albedo;
  const int ia = static_cast<int>(std::floor(a));
  const int ib = static_cast<int>(std::floor(b));
  return ((ia + ib) & 1) == 0 ? board.dark_albedo : board.light_albedo;
}

// The table under every canvas pixel centre, by ray casting.
void DrawTable(const CellCamera& camera, const CellScene& scene, Canvas* canvas) {
  const vision::Intrinsics& k = camera.intrinsics;
  const Eigen::Matrix3d R_TC = camera.X_CT.linear().transpose();
  const Eigen::Vector3d centre_T = -R_TC * camera.X_CT.translation();
  const Eigen::Vector3d up(0, 0, 1);
  const Eigen::Isometry3d X_BT =
      scene.chessboard ? scene.chessboard->X_TB.inverse() : Eigen::Isometry3d::Identity();
  for (int j = 0; j < canvas->height; ++j) {
    float* radiance = canvas->radiance.ptr<float>(j);
    float* depth = canvas->depth.ptr<float>(j);
    for (int i = 0; i < canvas->width; ++i) {
      const cv::Point2d ideal = canvas->IdealOf(i + 0.5, j + 0.5);
      const Eigen::Vector3d ray_T =
          R_TC * Eigen::Vector3d((ideal.x - k.cx) / k.fx, (ideal.y - k.cy) / k.fy, 1);
      const double s = -centre_T.z() / ray_T.z();
      if (!(s > 0)) {
        radiance[i] = 0;
        depth[i] = std::numeric_limits<float>::infinity();
        continue;
      }
      const Eigen::Vector3d p_T = centre_T + s * ray_T;
      radiance[i] =
          static_cast<float>(TableAlbedo(scene, X_BT, p_T) * Illumination(scene, up, p_T));
      depth[i] = static_cast<float>(s);  // the ray's camera z grows by 1 per unit of s
    }
  }
}

// One triangle by edge functions over its bounding box, depth-tested with perspective-correct
// depth (1/z is affine in the image) and shaded per pixel at its perspective-correct point.
void DrawTriangle(const CellScene& scene, const CellPart& part, const Eigen::Vector3d (&p_T)[3],
                  const Eigen::Vector3d (&p_C)[3], const Eigen::Vector3d& centre_T,
                  const vision::Intrinsics& k, Canvas* canvas) {
  cv::Point2d q[3];
  for (int v = 0; v < 3; ++v) {
    const cv::Point2d ideal(k.fx * p_C[v].x() / p_C[v].z() + k.cx,
                            k.fy * p_C[v].y() / p_C[v].z() + k.cy);
    q[v] = canvas->CanvasOf(ideal);
  }
  const double area = (q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[1].y - q[0].y) * (q[2].x - q[0].x);
  if (std::abs(area) < 1e-12) return;
  Eigen::Vector3d normal_T = (p_T[1] - p_T[0]).cross(p_T[2] - p_T[0]).normalized();
  if (normal_T.dot(centre_T - p_T[0]) < 0) normal_T = -normal_T;  // the side the camera sees
  const int i0 = std::max(0, static_cast<int>(std::floor(std::min({q[0].x, q[1].x, q[2].x}))));
  const int i1 =
      std::min(canvas->width - 1, static_cast<int>(std::ceil(std::max({q[0].x, q[1].x, q[2].x}))));
  const int j0 = std::max(0, static_cast<int>(std::floor(std::min({q[0].y, q[1].y, q[2].y}))));
  const int j1 =
      std::min(canvas->height - 1, static_cast<int>(std::ceil(std::max({q[0].y, q[1].y, q[2].y}))));
  const double inv_z[3] = {1 / p_C[0].z(), 1 / p_C[1].z(), 1 / p_C[2].z()};
  for (int j = j0; j <= j1; ++j) {
    float* radiance = canvas->radiance.ptr<float>(j);
    float* depth = canvas->depth.ptr<float>(j);
    float* cover = canvas->cover.ptr<float>(j);
    const double y = j + 0.5;
    for (int i = i0; i <= i1; ++i) {
      const double x = i + 0.5;
      // Barycentric weights: the sub-triangle opposite each vertex over the whole.
      const double w0 = ((q[1].x - x) * (q[2].y - y) - (q[1].y - y) * (q[2].x - x)) / area;
      const double w1 = ((q[2].x - x) * (q[0].y - y) - (q[2].y - y) * (q[0].x - x)) / area;
      const double w2 = 1 - w0 - w1;
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      const double inv = w0 * inv_z[0] + w1 * inv_z[1] + w2 * inv_z[2];
      const double z = 1 / inv;
      if (!(z < depth[i])) continue;
      const Eigen::Vector3d p =
          z * (w0 * inv_z[0] * p_T[0] + w1 * inv_z[1] * p_T[1] + w2 * inv_z[2] * p_T[2]);
      depth[i] = static_cast<float>(z);
      radiance[i] = static_cast<float>(part.albedo * Illumination(scene, normal_T, p));
      cover[i] = 1;
    }
  }
}

void DrawParts(const CellCamera& camera, const CellScene& scene, Canvas* canvas) {
  const Eigen::Vector3d centre_T = -camera.X_CT.linear().transpose() * camera.X_CT.translation();
  for (const CellPart& part : scene.parts) {
    if (part.mesh == nullptr) continue;
    std::vector<Eigen::Vector3d> vertices_T;
    vertices_T.reserve(part.mesh->vertices.size());
    for (const Eigen::Vector3d& p_M : part.mesh->vertices) vertices_T.push_back(part.X_TM * p_M);
    for (const geometry::Triangle& t : part.mesh->triangles) {
      Eigen::Vector3d p_T[3];
      Eigen::Vector3d p_C[3];
      bool in_front = true;
      for (int v = 0; v < 3; ++v) {
        p_T[v] = vertices_T[static_cast<size_t>(t[static_cast<size_t>(v)])];
        p_C[v] = camera.X_CT * p_T[v];
        in_front = in_front && p_C[v].z() > 1;
      }
      if (in_front) DrawTriangle(scene, part, p_T, p_C, centre_T, camera.intrinsics, canvas);
    }
  }
}

}  // namespace

Eigen::Isometry3d CameraOverTable(double height_mm, double tilt_deg, double azimuth_deg,
                                  const Eigen::Vector2d& target_T, double yaw_deg) {
  const double tilt = tilt_deg * kPi / 180;
  const double azimuth = azimuth_deg * kPi / 180;
  const double yaw = yaw_deg * kPi / 180;
  // The optical axis, from the camera to the target.
  const Eigen::Vector3d z_C(std::sin(tilt) * std::cos(azimuth), std::sin(tilt) * std::sin(azimuth),
                            -std::cos(tilt));
  const Eigen::Vector3d target(target_T.x(), target_T.y(), 0);
  const Eigen::Vector3d centre_T = target - z_C * (height_mm / std::cos(tilt));
  const Eigen::Vector3d hint(std::cos(yaw), std::sin(yaw), 0);
  const Eigen::Vector3d x_C = (hint - hint.dot(z_C) * z_C).normalized();
  const Eigen::Vector3d y_C = z_C.cross(x_C);
  Eigen::Matrix3d R_TC;
  R_TC.col(0) = x_C;
  R_TC.col(1) = y_C;
  R_TC.col(2) = z_C;
  Eigen::Isometry3d X_TC = Eigen::Isometry3d::Identity();
  X_TC.linear() = R_TC;
  X_TC.translation() = centre_T;
  return X_TC.inverse();
}

vision::CameraCalibration PerspectiveCalibration(const CellCamera& camera) {
  vision::CameraCalibration c;
  c.mapping = vision::TableMapping::kPerspective;
  c.intrinsics = camera.intrinsics;
  c.distortion = camera.distortion;
  c.X_CT = camera.X_CT;
  return c;
}

CellFrame RenderCellFrame(const CellCamera& camera, const CellScene& scene,
                          const CellImaging& imaging) {
  const int W = camera.width_px;
  const int H = camera.height_px;
  const int S = std::max(1, imaging.supersample);

  // The undistorted region the frame sees: the ideal positions of its border.
  std::vector<cv::Point2d> border;
  for (int i = 0; i <= 64; ++i) {
    const double u = -0.5 + W * i / 64.0;
    const double v = -0.5 + H * i / 64.0;
    border.emplace_back(u, -0.5);
    border.emplace_back(u, H - 0.5);
    border.emplace_back(-0.5, v);
    border.emplace_back(W - 0.5, v);
  }
  const std::vector<cv::Point2d> ideal_border = Undistorted(camera, border);
  double u0 = std::numeric_limits<double>::infinity();
  double v0 = u0;
  double u1 = -u0;
  double v1 = -u0;
  for (const cv::Point2d& p : ideal_border) {
    u0 = std::min(u0, p.x);
    v0 = std::min(v0, p.y);
    u1 = std::max(u1, p.x);
    v1 = std::max(v1, p.y);
  }
  Canvas canvas;
  canvas.scale = S;
  canvas.origin = {std::floor(u0) - 3, std::floor(v0) - 3};
  canvas.width = static_cast<int>(std::ceil(u1 + 4 - canvas.origin.x)) * S;
  canvas.height = static_cast<int>(std::ceil(v1 + 4 - canvas.origin.y)) * S;
  canvas.radiance = cv::Mat(canvas.height, canvas.width, CV_32F, cv::Scalar(0));
  canvas.depth = cv::Mat(canvas.height, canvas.width, CV_32F, cv::Scalar(0));
  canvas.cover = cv::Mat(canvas.height, canvas.width, CV_32F, cv::Scalar(0));
  DrawTable(camera, scene, &canvas);
  DrawParts(camera, scene, &canvas);

  // Distortion: every output sample (S x S per pixel) takes the canvas at its ideal position.
  // The ideal positions are exact on a grid of nodes every kNodePx pixels and bilinear between
  // them: the map's curvature (under 1e-3 px per px^2 for |k1| <= 0.3) leaves under 1e-3 px.
  constexpr int kNodePx = 2;
  const int nodes_x = (W + kNodePx - 1) / kNodePx + 1;
  const int nodes_y = (H + kNodePx - 1) / kNodePx + 1;
  std::vector<cv::Point2d> node_px;
  for (int j = 0; j < nodes_y; ++j) {
    for (int i = 0; i < nodes_x; ++i) node_px.emplace_back(i * kNodePx - 0.5, j * kNodePx - 0.5);
  }
  const std::vector<cv::Point2d> node_ideal = Undistorted(camera, node_px);
  cv::Mat map_x(H * S, W * S, CV_32F);
  cv::Mat map_y(H * S, W * S, CV_32F);
  for (int b = 0; b < H * S; ++b) {
    const double y = (b + 0.5) / S / kNodePx;  // in nodes
    const int j = std::min(static_cast<int>(y), nodes_y - 2);
    const double fy = y - j;
    float* mx = map_x.ptr<float>(b);
    float* my = map_y.ptr<float>(b);
    for (int a = 0; a < W * S; ++a) {
      const double x = (a + 0.5) / S / kNodePx;
      const int i = std::min(static_cast<int>(x), nodes_x - 2);
      const double fx = x - i;
      const size_t n = static_cast<size_t>(j) * nodes_x + i;
      const cv::Point2d ideal =
          (1 - fx) * (1 - fy) * node_ideal[n] + fx * (1 - fy) * node_ideal[n + 1] +
          (1 - fx) * fy * node_ideal[n + nodes_x] + fx * fy * node_ideal[n + nodes_x + 1];
      // remap's coordinates put pixel centres at integers.
      const cv::Point2d q = canvas.CanvasOf(ideal);
      mx[a] = static_cast<float>(q.x - 0.5);
      my[a] = static_cast<float>(q.y - 0.5);
    }
  }
  if (!camera.distortion.empty()) {
    // The inverse is checked against OpenCV's forward model on a grid of samples.
    std::vector<cv::Point2d> distorted;
    std::vector<cv::Point3d> rays;
    const vision::Intrinsics& k = camera.intrinsics;
    for (int b = 0; b < H * S; b += H * S / 20) {
      for (int a = 0; a < W * S; a += W * S / 20) {
        distorted.emplace_back((a + 0.5) / S - 0.5, (b + 0.5) / S - 0.5);
        const cv::Point2d ideal =
            canvas.IdealOf(map_x.at<float>(b, a) + 0.5, map_y.at<float>(b, a) + 0.5);
        rays.emplace_back((ideal.x - k.cx) / k.fx, (ideal.y - k.cy) / k.fy, 1);
      }
    }
    std::vector<cv::Point2d> back;
    cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), CameraMatrix(k),
                      cv::Mat(camera.distortion, true), back);
    for (size_t m = 0; m < back.size(); ++m) {
      // The interpolated float map holds positions to about 1e-3 px.
      if (cv::norm(back[m] - distorted[m]) > 3e-3) {
        throw std::runtime_error("RenderCellFrame: the lens cannot be inverted over the frame");
      }
    }
  }
  cv::Mat radiance_hi;
  cv::Mat cover_hi;
  cv::remap(canvas.radiance, radiance_hi, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::remap(canvas.cover, cover_hi, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(0));
  cv::Mat radiance;
  cv::Mat cover;
  cv::resize(radiance_hi, radiance, cv::Size(W, H), 0, 0, cv::INTER_AREA);
  cv::resize(cover_hi, cover, cv::Size(W, H), 0, 0, cv::INTER_AREA);
  if (imaging.blur_sigma_px > 0) {
    cv::GaussianBlur(radiance, radiance, cv::Size(0, 0), imaging.blur_sigma_px,
                     imaging.blur_sigma_px, cv::BORDER_REPLICATE);
  }

  CellFrame frame;
  frame.image = vision::GrayImage(W, H);
  frame.mask = vision::GrayImage(W, H);
  std::mt19937 rng(imaging.seed);
  std::normal_distribution<double> noise(0, 1);
  for (int v = 0; v < H; ++v) {
    const float* r = radiance.ptr<float>(v);
    const float* c = cover.ptr<float>(v);
    for (int u = 0; u < W; ++u) {
      double value = r[u] * imaging.white * imaging.gain;
      if (imaging.noise_sigma > 0) value += imaging.noise_sigma * noise(rng);
      frame.image.at(u, v) = static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));
      frame.mask.at(u, v) =
          static_cast<std::uint8_t>(std::clamp(std::lround(c[u] * 255.0), 0L, 255L));
    }
  }
  return frame;
}

}  // namespace posedb::testing
