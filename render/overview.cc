#include "render/overview.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <exception>
#include <numbers>
#include <string>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "render/opencv_image.h"

namespace posedb::render {
namespace {

constexpr Rgb kPartGray{200, 200, 204};
constexpr Rgb kBackground{250, 250, 250};
constexpr double kFovYDeg = 30;
constexpr double kViewFill = 0.86;  // fraction of the view the part spans
constexpr double kFaceOpacity = 0.4;
constexpr int kTitleHeight = 30;
constexpr int kLegendRowHeight = 26;
constexpr int kLegendEntryWidth = 170;

// Tableau-like hues, strong enough to read against the gray part.
constexpr std::array<Rgb, 12> kPalette = {{{31, 119, 180},
                                           {255, 127, 14},
                                           {44, 160, 44},
                                           {214, 39, 40},
                                           {148, 103, 189},
                                           {23, 190, 207},
                                           {227, 119, 194},
                                           {188, 189, 34},
                                           {140, 86, 75},
                                           {255, 187, 120},
                                           {152, 223, 138},
                                           {174, 199, 232}}};

// A pose's support normals: the family members, or its own normal.
std::vector<Eigen::Vector3d> SupportNormals(const geometry::Pose& pose) {
  if (pose.family_normals_M.empty()) return {pose.normal_M.normalized()};
  std::vector<Eigen::Vector3d> normals;
  for (const Eigen::Vector3d& n : pose.family_normals_M) normals.push_back(n.normalized());
  return normals;
}

// The support plane with outward normal n: n.p = max over the hull of n.p.
double PlaneOffset(const geometry::ConvexHull& hull, const Eigen::Vector3d& n) {
  double offset = -INFINITY;
  for (const Eigen::Vector3d& p : hull.vertices) offset = std::max(offset, n.dot(p));
  return offset;
}

double RadiusOf(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d lo = points[0], hi = points[0];
  for (const Eigen::Vector3d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return std::max(0.5 * (hi - lo).norm(), 1e-9);
}

// Whether triangle `tri` of `points` faces along n and lies on the plane n.p = offset.
bool OnSupportPlane(const std::vector<Eigen::Vector3d>& points, const geometry::Triangle& tri,
                    const Eigen::Vector3d& n, double offset, double cos_angle, double tolerance) {
  const Eigen::Vector3d& a = points[tri[0]];
  const Eigen::Vector3d normal = (points[tri[1]] - a).cross(points[tri[2]] - a);
  const double norm = normal.norm();
  if (norm == 0 || normal.dot(n) < cos_angle * norm) return false;
  for (int v : tri) {
    if (n.dot(points[v]) < offset - tolerance) return false;
  }
  return true;
}

// Translucent overlay: each pose's support polygon (a fan), and the hull triangles of its other
// family members, lifted off the surface a little so they never fight the mesh for depth.
geometry::TriangleMesh SupportOverlay(const geometry::ConvexHull& hull,
                                      std::span<const geometry::Pose> poses,
                                      std::span<const Rgb> pose_colors,
                                      const OverviewOptions& options, std::vector<Rgb>* colors) {
  const double radius = RadiusOf(hull.vertices);
  const double lift = 0.004 * radius;
  const double cos_angle = std::cos(options.support_angle_deg * std::numbers::pi / 180);
  const double tolerance = options.support_distance * radius;
  geometry::TriangleMesh overlay;
  auto add_triangle = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                          const Eigen::Vector3d& c, const Eigen::Vector3d& n, Rgb color) {
    const int first = static_cast<int>(overlay.vertices.size());
    for (const Eigen::Vector3d* p : {&a, &b, &c}) overlay.vertices.push_back(*p + lift * n);
    overlay.triangles.push_back({first, first + 1, first + 2});
    colors->push_back(color);
  };
  for (size_t p = 0; p < poses.size(); ++p) {
    const geometry::Pose& pose = poses[p];
    const Rgb color = pose_colors[p];
    const Eigen::Vector3d own = pose.normal_M.normalized();
    const auto& polygon = pose.support_polygon_M;
    for (size_t i = 1; i + 1 < polygon.size(); ++i) {
      add_triangle(polygon[0], polygon[i], polygon[i + 1], own, color);
    }
    for (const Eigen::Vector3d& n : SupportNormals(pose)) {
      if (n.dot(own) > std::cos(1e-4) && polygon.size() >= 3) continue;
      const double offset = PlaneOffset(hull, n);
      for (const geometry::Triangle& tri : hull.triangles) {
        if (!OnSupportPlane(hull.vertices, tri, n, offset, cos_angle, tolerance)) continue;
        add_triangle(hull.vertices[tri[0]], hull.vertices[tri[1]], hull.vertices[tri[2]], n, color);
      }
    }
  }
  return overlay;
}

// The picture's right and up directions for a camera looking along -from, model +z up.
std::pair<Eigen::Vector3d, Eigen::Vector3d> ScreenAxes(const Eigen::Vector3d& from) {
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (std::abs(from.dot(up)) > 0.99) up = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d right = (-from).cross(up).normalized();
  return {right, right.cross(-from)};
}

// A perspective camera on the sphere (center, radius) from direction `from` (unit), model +z up
// on the picture, zoomed and shifted so that `points` fill the picture but a margin.
Camera PerspectiveCamera(const Eigen::Vector3d& center, double radius, const Eigen::Vector3d& from,
                         std::span<const Eigen::Vector3d> points, int size_px) {
  const double half_fov = 0.5 * kFovYDeg * std::numbers::pi / 180;
  const double distance = 1.08 * radius / std::sin(half_fov);
  const Eigen::Vector3d eye = center + distance * from;
  const Eigen::Vector3d forward = -from;
  const auto [right, up] = ScreenAxes(from);
  Eigen::Matrix4d view = Eigen::Matrix4d::Identity();
  view.block<1, 3>(0, 0) = right.transpose();
  view.block<1, 3>(1, 0) = up.transpose();
  view.block<1, 3>(2, 0) = -forward.transpose();
  view.block<3, 1>(0, 3) = -view.block<3, 3>(0, 0) * eye;
  const double near = std::max(distance - 1.5 * radius, 0.01 * radius);
  const double far = distance + 1.5 * radius;
  const double f = 1 / std::tan(half_fov);
  Eigen::Matrix4d projection = Eigen::Matrix4d::Zero();
  projection(0, 0) = f;
  projection(1, 1) = f;
  projection(2, 2) = (far + near) / (near - far);
  projection(2, 3) = 2 * far * near / (near - far);
  projection(3, 2) = -1;
  Eigen::Matrix4d clip_from_world = projection * view;

  // Zoom about the points' projected box: x_ndc' = a x_ndc + b, so x_c' = a x_c + b w_c.
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY), hi = -lo;
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector4d c = clip_from_world * p.homogeneous();
    lo = lo.cwiseMin(c.head<2>() / c.w());
    hi = hi.cwiseMax(c.head<2>() / c.w());
  }
  if (!points.empty() && (hi - lo).maxCoeff() > 0) {
    const double a = 2 * kViewFill / (hi - lo).maxCoeff();
    const Eigen::Vector2d b = -a * 0.5 * (lo + hi);
    clip_from_world.row(0) = a * clip_from_world.row(0) + b.x() * clip_from_world.row(3);
    clip_from_world.row(1) = a * clip_from_world.row(1) + b.y() * clip_from_world.row(3);
  }
  Camera camera;
  camera.width_px = size_px;
  camera.height_px = size_px;
  camera.clip_from_world = clip_from_world;
  camera.toward_viewer_W = from;
  return camera;
}

// A key light from the viewer's upper left and a weaker fill from the right, fixed to the
// camera so both views are lit alike.
Lighting StudioLighting(const Eigen::Vector3d& from) {
  const auto [right, up] = ScreenAxes(from);
  const Eigen::Vector3d& back = from;
  Lighting lighting;
  lighting.ambient = 0.45;
  lighting.lights = {{(-0.5 * right + 0.8 * up + 0.7 * back).normalized(), 0.5},
                     {(0.8 * right - 0.2 * up + 0.6 * back).normalized(), 0.3}};
  lighting.specular = 0.1;
  lighting.shininess = 40;
  return lighting;
}

void PutText(cv::Mat& canvas, const std::string& text, cv::Point origin, double scale,
             const cv::Scalar& color) {
  cv::putText(canvas, text, origin, cv::FONT_HERSHEY_SIMPLEX, scale, color, 1, cv::LINE_AA);
}

// The legend's column width: the longest label decides, so longer lines (the landing map's)
// never overlap.
int LegendEntryWidth(const OverviewStyle& style) {
  int widest = 0;
  for (const std::string& label : style.labels) {
    int baseline = 0;
    widest =
        std::max(widest, cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &baseline).width);
  }
  return std::max(kLegendEntryWidth, widest + 24 + 16);
}

int LegendColumns(int width, const OverviewStyle& style) {
  return std::max(1, width / LegendEntryWidth(style));
}

// The legend under the views: a swatch and a label per pose.
void DrawLegend(cv::Mat& canvas, int top, const OverviewStyle& style) {
  const int columns = LegendColumns(canvas.cols, style);
  const int entry_width = LegendEntryWidth(style);
  for (size_t i = 0; i < style.labels.size(); ++i) {
    const int x = 16 + static_cast<int>(i % columns) * entry_width;
    const int y = top + static_cast<int>(i / columns) * kLegendRowHeight;
    const Rgb c = style.colors[i];
    cv::rectangle(canvas, cv::Rect(x, y + 4, 16, 16), cv::Scalar(c.r, c.g, c.b), cv::FILLED);
    PutText(canvas, style.labels[i], cv::Point(x + 24, y + 17), 0.5, cv::Scalar(40, 40, 40));
  }
}

int LegendRows(int width, const OverviewStyle& style) {
  const int columns = LegendColumns(width, style);
  return static_cast<int>((style.labels.size() + columns - 1) / columns);
}

}  // namespace

Rgb PoseColor(int index) {
  return kPalette[static_cast<size_t>(std::abs(index)) % kPalette.size()];
}

OverviewStyle PoseProbabilityStyle(std::span<const geometry::Pose> poses) {
  OverviewStyle style;
  for (const geometry::Pose& pose : poses) {
    style.colors.push_back(PoseColor(pose.index));
    char text[64];
    std::snprintf(text, sizeof(text), "pose %d  %.1f %%", pose.index, 100 * pose.probability);
    style.labels.push_back(text);
  }
  return style;
}

std::vector<Rgb> SupportFaceColors(const geometry::TriangleMesh& mesh_M,
                                   const geometry::ConvexHull& hull_M,
                                   std::span<const geometry::Pose> poses,
                                   const OverviewOptions& options) {
  return SupportFaceColors(mesh_M, hull_M, poses, PoseProbabilityStyle(poses).colors, options);
}

std::vector<Rgb> SupportFaceColors(const geometry::TriangleMesh& mesh_M,
                                   const geometry::ConvexHull& hull_M,
                                   std::span<const geometry::Pose> poses,
                                   std::span<const Rgb> pose_colors,
                                   const OverviewOptions& options) {
  std::vector<Rgb> colors(mesh_M.triangles.size(), kPartGray);
  if (mesh_M.vertices.empty() || hull_M.vertices.empty()) return colors;
  std::vector<bool> taken(mesh_M.triangles.size(), false);
  const double cos_angle = std::cos(options.support_angle_deg * std::numbers::pi / 180);
  const double tolerance = options.support_distance * RadiusOf(hull_M.vertices);
  for (size_t p = 0; p < poses.size() && p < pose_colors.size(); ++p) {
    for (const Eigen::Vector3d& n : SupportNormals(poses[p])) {
      const double offset = PlaneOffset(hull_M, n);
      for (size_t t = 0; t < mesh_M.triangles.size(); ++t) {
        if (taken[t] || !OnSupportPlane(mesh_M.vertices, mesh_M.triangles[t], n, offset, cos_angle,
                                        tolerance)) {
          continue;
        }
        taken[t] = true;
        colors[t] = pose_colors[p];
      }
    }
  }
  return colors;
}

core::Result<RgbImage> Overview(Renderer& renderer, const MeshHandle& colored_mesh,
                                const geometry::ConvexHull& hull_M,
                                std::span<const geometry::Pose> poses,
                                const OverviewOptions& options) {
  return Overview(renderer, colored_mesh, hull_M, poses, PoseProbabilityStyle(poses), options);
}

core::Result<RgbImage> Overview(Renderer& renderer, const MeshHandle& colored_mesh,
                                const geometry::ConvexHull& hull_M,
                                std::span<const geometry::Pose> poses, const OverviewStyle& style,
                                const OverviewOptions& options) {
  if (options.view_px < 64 || options.view_px > 4096) {
    return core::InvalidArgumentError("bad_size", "the overview's view size must lie in 64..4096");
  }
  if (style.colors.size() != poses.size() || style.labels.size() != poses.size()) {
    return core::InvalidArgumentError("bad_style",
                                      "the overview needs a colour and a label per pose");
  }
  // The support polygons, uploaded for this picture only.
  std::vector<Rgb> overlay_colors;
  const geometry::TriangleMesh overlay =
      SupportOverlay(hull_M, poses, style.colors, options, &overlay_colors);
  MeshHandle overlay_handle;
  if (!overlay.triangles.empty()) {
    POSEDB_ASSIGN_OR_RETURN(overlay_handle,
                            renderer.AddMesh(overlay, overlay_colors, {.crease_angle_deg = 0}));
  }

  const int size = options.view_px;
  const Eigen::Vector3d from_above = Eigen::Vector3d(0.95, -1.35, 0.9).normalized();
  std::vector<Frame> views;
  core::Status status;
  for (int i = 0; i < 2 && status.ok(); ++i) {
    Scene scene;
    const Eigen::Vector3d from = i == 0 ? from_above : Eigen::Vector3d(-from_above);
    scene.camera = PerspectiveCamera(colored_mesh.center_M, colored_mesh.radius_mm, from,
                                     hull_M.vertices, size);
    scene.lighting = StudioLighting(from);
    scene.background = kBackground;
    scene.samples = 4;
    scene.items.push_back({.mesh = colored_mesh, .coloring = Coloring::kPerTriangle});
    if (overlay_handle.id >= 0) {
      scene.items.push_back({.mesh = overlay_handle,
                             .coloring = Coloring::kPerTriangle,
                             .blend = Blend::kTranslucent,
                             .opacity = kFaceOpacity});
    }
    core::Result<Frame> frame = renderer.Draw(scene, Readback::kColor);
    status = frame.status();
    if (frame.ok()) views.push_back(std::move(*frame));
  }
  if (overlay_handle.id >= 0) {
    const core::Status removed = renderer.RemoveMesh(overlay_handle);
    if (status.ok()) status = removed;
  }
  POSEDB_RETURN_IF_ERROR(status);

  // Two views side by side, titles above, the legend below.
  const int title_top = style.title.empty() ? 0 : kTitleHeight;
  const int views_top = title_top + kTitleHeight;
  const int legend_top = views_top + size + 8;
  const int footnote_top = legend_top + LegendRows(2 * size, style) * kLegendRowHeight;
  const int height = footnote_top + (style.footnote.empty() ? 0 : kLegendRowHeight) + 8;
  try {
    cv::Mat canvas(height, 2 * size, CV_8UC3,
                   cv::Scalar(kBackground.r, kBackground.g, kBackground.b));
    if (!style.title.empty()) {
      PutText(canvas, style.title, cv::Point(16, 22), 0.6, cv::Scalar(30, 30, 30));
    }
    for (int i = 0; i < 2; ++i) {
      internal::MatView(views[i].color).copyTo(canvas(cv::Rect(i * size, views_top, size, size)));
      PutText(canvas, i == 0 ? "from above" : "from below",
              cv::Point(i * size + 16, title_top + 21), 0.55, cv::Scalar(90, 90, 90));
    }
    cv::line(canvas, cv::Point(size, views_top + 8), cv::Point(size, views_top + size - 8),
             cv::Scalar(220, 220, 220));
    DrawLegend(canvas, legend_top, style);
    if (!style.footnote.empty()) {
      PutText(canvas, style.footnote, cv::Point(16, footnote_top + 17), 0.45,
              cv::Scalar(90, 90, 90));
    }
    return internal::RgbFromMat(canvas);
  } catch (const std::exception& e) {
    return core::InternalError("draw_text",
                               std::string("composing the overview failed: ") + e.what());
  }
}

}  // namespace posedb::render
