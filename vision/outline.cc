#include "vision/outline.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace posedb::vision {
namespace {

constexpr double kMaxSpacingPx = 0.7;  // projection.cc's sample spacing for a hole-free mask
constexpr int kMaxRegionSide = 1500;   // cells; a coarser grid past this
constexpr int kBorderCells = 2;

}  // namespace

namespace {

// The largest external contour of a 0/1 mask, through its boundary pixels.
std::vector<cv::Point> LargestContour(int width, int height, std::uint8_t* mask) {
  const cv::Mat image(height, width, CV_8UC1, mask);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(image, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  const auto largest =
      std::max_element(contours.begin(), contours.end(), [](const auto& a, const auto& b) {
        return std::abs(cv::contourArea(a)) < std::abs(cv::contourArea(b));
      });
  return largest == contours.end() ? std::vector<cv::Point>() : std::move(*largest);
}

// Table points through the camera, point by point (distortion bends straight edges), then
// simplified in frame pixels: at least `tolerance_px`, more until max_points remain.
std::vector<Eigen::Vector2d> FramePolygon(const std::vector<Eigen::Vector2d>& p_T,
                                          const CameraModel& camera, double tolerance_px,
                                          int max_points) {
  std::vector<cv::Point2f> frame_px;
  frame_px.reserve(p_T.size());
  for (const Eigen::Vector2d& p : p_T) {
    const Eigen::Vector2d q = camera.PixelOfTable(p);
    if (q.allFinite()) frame_px.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()));
  }
  std::vector<Eigen::Vector2d> outline;
  if (frame_px.size() < 3) return outline;
  std::vector<cv::Point2f> simplified;
  cv::approxPolyDP(frame_px, simplified, tolerance_px, /*closed=*/true);
  while (max_points >= 3 && simplified.size() > static_cast<size_t>(max_points)) {
    tolerance_px *= 1.5;
    cv::approxPolyDP(frame_px, simplified, tolerance_px, /*closed=*/true);
  }
  outline.reserve(simplified.size());
  for (const cv::Point2f& p : simplified) outline.emplace_back(p.x, p.y);
  return outline;
}

}  // namespace

core::Result<std::vector<Eigen::Vector2d>> ProjectedOutlinePx(const PoseTemplate& t,
                                                              const TablePose& pose,
                                                              const CameraModel& camera,
                                                              const OutlineOptions& options) {
  std::vector<Eigen::Vector2d> outline;
  if (t.mask.empty() || !(t.px_per_mm > 0) || t.mask_width <= 0 || t.mask_height <= 0) {
    return outline;
  }
  const Eigen::Rotation2Dd R(pose.theta);
  const double s = t.px_per_mm;
  const Eigen::Vector2d at_px = camera.PixelOfTable(pose.origin_T);
  if (!at_px.allFinite()) return outline;
  const double frame_mm = std::sqrt(std::abs(camera.Jacobian(at_px).determinant()));
  if (!std::isfinite(frame_mm) || !(frame_mm > 0)) return outline;
  // The projection's centre, as the matcher verifies with it; none (or a part without heights)
  // gives the footprint.
  const std::optional<Eigen::Vector3d> centre = camera.CameraCentre_T();
  const bool heights = t.height_cmm.size() == t.mask.size() && t.top_height_mm > 0;
  const Eigen::Vector3d* centre_T =
      heights && centre && centre->z() > t.top_height_mm + 1 ? &*centre : nullptr;
  try {
    if (centre_T == nullptr) {
      // The footprint: the template's own outline, placed. Its boundary pixels' centres lie
      // half a template pixel inside the edge and step by a pixel; the simplification
      // tolerates a template pixel (below the template's resolution there is nothing to keep).
      std::vector<std::uint8_t> mask = t.mask;
      const std::vector<cv::Point> contour =
          LargestContour(t.mask_width, t.mask_height, mask.data());
      std::vector<Eigen::Vector2d> p_T;
      p_T.reserve(contour.size());
      for (const cv::Point& q : contour) {
        const Eigen::Vector2d rest((q.x + 0.5 - t.origin_px.x()) / s,
                                   (t.origin_px.y() - (q.y + 0.5)) / s);
        p_T.push_back(pose.origin_T + R * rest);
      }
      const double template_px = 1 / (s * frame_mm);  // a template pixel in frame pixels
      return FramePolygon(p_T, camera, std::max(options.tolerance_px, template_px),
                          options.max_points);
    }
    const double magnification = centre_T->z() / (centre_T->z() - t.top_height_mm);
    // The table box that holds the placed template's crop, and its tops seen from the centre.
    Eigen::AlignedBox2d box;
    for (const Eigen::Vector2d& corner_px :
         {Eigen::Vector2d(0, 0), Eigen::Vector2d(t.mask_width, 0),
          Eigen::Vector2d(0, t.mask_height), Eigen::Vector2d(t.mask_width, t.mask_height)}) {
      const Eigen::Vector2d rest((corner_px.x() - t.origin_px.x()) / s,
                                 (t.origin_px.y() - corner_px.y()) / s);
      const Eigen::Vector2d p_T = pose.origin_T + R * rest;
      const Eigen::Vector2d nadir = centre_T->head<2>();
      box.extend(p_T);
      box.extend(nadir + magnification * (p_T - nadir));
    }
    // The silhouette of the columns seen from the centre (projection.h), on cells of half a
    // frame pixel at the part, no finer than the template's samples allow without holes
    // (projection.cc spaces its points at most kMaxSpacingPx cells apart), and coarse enough
    // that the projection samples every step-th template pixel, at most max_samples of them:
    // its cost is one point per sample.
    const double silhouette_px = t.area_mm2 * s * s;  // template pixels
    const int step = std::max(
        1,
        static_cast<int>(std::ceil(std::sqrt(silhouette_px / std::max(1, options.max_samples)))));
    double cell_mm = std::max(0.5 * frame_mm, step * magnification / (kMaxSpacingPx * s));
    cell_mm = std::max(cell_mm, box.sizes().maxCoeff() / kMaxRegionSide);
    RegionGeometry region;
    region.A << cell_mm, 0, 0, -cell_mm;
    region.b = {box.min().x() - kBorderCells * cell_mm, box.max().y() + kBorderCells * cell_mm};
    region.width = static_cast<int>(std::ceil(box.sizes().x() / cell_mm)) + 2 * kBorderCells;
    region.height = static_cast<int>(std::ceil(box.sizes().y() / cell_mm)) + 2 * kBorderCells;
    ProjectedSilhouette silhouette;
    ProjectSilhouette(t, pose, centre_T, region, &silhouette, options.lattices);
    // Through the boundary cells' centres: the mask is biased outwards by under half a cell
    // (projection.h), the centres lie half a cell inside; they step by a cell, which the
    // simplification tolerates.
    const std::vector<cv::Point> contour =
        LargestContour(region.width, region.height, silhouette.mask.data());
    std::vector<Eigen::Vector2d> p_T;
    p_T.reserve(contour.size());
    for (const cv::Point& q : contour) {
      p_T.push_back(region.A * Eigen::Vector2d(q.x + 0.5, q.y + 0.5) + region.b);
    }
    const double cell_px = cell_mm / frame_mm;
    return FramePolygon(p_T, camera, std::max(options.tolerance_px, cell_px), options.max_points);
  } catch (const cv::Exception& e) {
    return core::InternalError("opencv", std::string("outline: ") + e.what());
  }
}

}  // namespace posedb::vision
