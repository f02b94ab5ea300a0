#include "render/top_view.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace posedb::render {
namespace {

// The light of the shaded top views (rest frame): from above, a little toward image top-left.
constexpr double kAmbient = 0.2;
constexpr double kDiffuse = 0.75;
const Eigen::Vector3d kTowardLight_R = Eigen::Vector3d(-0.25, 0.35, 1.0).normalized();

// Rest-frame extent of the projected hull of one pose.
struct Extent {
  Eigen::Vector2d lo;
  Eigen::Vector2d hi;
  Eigen::Vector2d size() const { return hi - lo; }
};

Extent ExtentOf(std::span<const Eigen::Vector3d> hull_M, const Eigen::Isometry3d& X_RM) {
  Extent e{Eigen::Vector2d::Constant(INFINITY), Eigen::Vector2d::Constant(-INFINITY)};
  for (const Eigen::Vector3d& p_M : hull_M) {
    const Eigen::Vector2d p = (X_RM * p_M).head<2>();
    e.lo = e.lo.cwiseMin(p);
    e.hi = e.hi.cwiseMax(p);
  }
  return e;
}

core::Status CheckSide(int side_px, int margin_px, const char* what) {
  if (side_px < 2 * margin_px + 1 || side_px > kMaxImageSide) {
    return core::InvalidArgumentError(
        "bad_size", std::string(what) + " " + std::to_string(side_px) + " px is outside " +
                        std::to_string(2 * margin_px + 1) + ".." + std::to_string(kMaxImageSide));
  }
  return core::OkStatus();
}

core::Status ValidateOptions(const TopViewOptions& o) {
  if (o.margin_px < 0) return core::InvalidArgumentError("bad_size", "the margin is negative");
  if ((o.width_px == 0) != (o.height_px == 0)) {
    return core::InvalidArgumentError("bad_size", "give both width and height, or neither");
  }
  if (o.px_per_mm != 0 && !(std::isfinite(o.px_per_mm) && o.px_per_mm > 0)) {
    return core::InvalidArgumentError("bad_scale", "px per mm must be positive");
  }
  if (o.width_px != 0) {
    POSEDB_RETURN_IF_ERROR(CheckSide(o.width_px, o.margin_px, "width"));
    POSEDB_RETURN_IF_ERROR(CheckSide(o.height_px, o.margin_px, "height"));
  } else if (o.px_per_mm == 0) {
    POSEDB_RETURN_IF_ERROR(CheckSide(o.fit_px, o.margin_px, "fit size"));
  }
  return core::OkStatus();
}

// The image side that holds `extent_px` plus margins (a whole number of pixels).
int SideFor(double extent_px, int margin_px) {
  if (!(extent_px <= kMaxImageSide)) return kMaxImageSide + 1;  // refused by CheckSide
  return static_cast<int>(std::ceil(extent_px - 1e-9)) + 2 * margin_px;
}

// The largest frame a thread keeps for its next top view (2048 x 2048: 28 MB).
constexpr std::size_t kKeptFramePixels = std::size_t{1} << 22;

// Height in units of 0.01 mm, rounded half up, clamped to [1, 65535] (0 is the background).
// The same as std::lround for these values at half its cost (0.4 against 0.9 ms a 512 x 512
// frame).
std::uint16_t HeightCode(double z_mm) {
  const double hundredths = z_mm * 100;
  if (!(hundredths >= 1)) return 1;
  if (hundredths >= 65535) return 65535;
  return static_cast<std::uint16_t>(hundredths + 0.5);
}

// The same code for an underside: 0 (on the table) allowed.
std::uint16_t BottomCode(double z_mm) {
  const double hundredths = z_mm * 100;
  if (!(hundredths >= 0.5)) return 0;
  return hundredths >= 65535 ? 65535 : static_cast<std::uint16_t>(hundredths + 0.5);
}

}  // namespace

Eigen::Vector2d PixelOf(const RenderInfo& info, const Eigen::Vector3d& p_R) {
  return {info.origin_px.x() + p_R.x() * info.px_per_mm,
          info.origin_px.y() - p_R.y() * info.px_per_mm};
}

core::Result<std::vector<RenderInfo>> PlanTopViews(std::span<const Eigen::Vector3d> hull_M,
                                                   std::span<const geometry::Pose> poses,
                                                   const TopViewOptions& options) {
  if (hull_M.empty() || poses.empty()) {
    return core::InvalidArgumentError("no_poses", "nothing to render: no hull or no poses");
  }
  POSEDB_RETURN_IF_ERROR(ValidateOptions(options));
  std::vector<Extent> extents;
  Eigen::Vector2d largest = Eigen::Vector2d::Zero();
  for (const geometry::Pose& pose : poses) {
    extents.push_back(ExtentOf(hull_M, pose.X_RM));
    largest = largest.cwiseMax(extents.back().size());
  }
  largest = largest.cwiseMax(Eigen::Vector2d::Constant(1e-6));

  // Scale first (given, or the one that fits), then the size it needs unless one was given.
  const int m = options.margin_px;
  double scale = options.px_per_mm;
  int width = options.width_px, height = options.height_px;
  if (scale == 0 && width != 0) {
    scale = std::min((width - 2 * m) / largest.x(), (height - 2 * m) / largest.y());
  } else if (scale == 0) {
    scale = (options.fit_px - 2 * m) / largest.maxCoeff();
  }
  if (width == 0) {
    width = SideFor(largest.x() * scale, m);
    height = SideFor(largest.y() * scale, m);
    POSEDB_RETURN_IF_ERROR(CheckSide(width, m, "width"));
    POSEDB_RETURN_IF_ERROR(CheckSide(height, m, "height"));
  } else if (largest.x() * scale > width - 2 * m + 1e-9 ||
             largest.y() * scale > height - 2 * m + 1e-9) {
    return core::InvalidArgumentError(
        "does_not_fit", "the part needs " + std::to_string(largest.x() * scale + 2 * m) + " x " +
                            std::to_string(largest.y() * scale + 2 * m) + " px at this scale");
  }

  // Each pose's projected hull centred in its picture.
  std::vector<RenderInfo> infos;
  for (const Extent& e : extents) {
    RenderInfo info;
    info.width_px = width;
    info.height_px = height;
    info.px_per_mm = scale;
    const Eigen::Vector2d mid = 0.5 * (e.lo + e.hi);
    info.origin_px = {0.5 * width - mid.x() * scale, 0.5 * height + mid.y() * scale};
    infos.push_back(info);
  }
  return infos;
}

// Maps u = u0 + s x and v = v0 - s y onto OpenGL's x_ndc = 2u/W - 1, y_ndc = 1 - 2v/H, and z
// linearly onto depth (orthographic: depth is an exact affine function of height).
Camera TopViewCamera(const RenderInfo& info, double z_min_mm, double z_max_mm) {
  const double w = info.width_px, h = info.height_px, s = info.px_per_mm;
  const double range = z_max_mm - z_min_mm;
  Camera camera;
  camera.width_px = info.width_px;
  camera.height_px = info.height_px;
  Eigen::Matrix4d& p = camera.clip_from_world;
  p.setZero();
  p(0, 0) = 2 * s / w;
  p(0, 3) = 2 * info.origin_px.x() / w - 1;
  p(1, 1) = 2 * s / h;
  p(1, 3) = 1 - 2 * info.origin_px.y() / h;
  p(2, 2) = -2 / range;
  p(2, 3) = (z_max_mm + z_min_mm) / range;
  p(3, 3) = 1;
  camera.toward_viewer_W = Eigen::Vector3d::UnitZ();
  return camera;
}

Camera BottomViewCamera(const RenderInfo& info, double z_min_mm, double z_max_mm) {
  Camera camera = TopViewCamera(info, z_min_mm, z_max_mm);
  // Image y and depth both reversed: a rotation, not a mirror, so the culled faces stay the
  // back faces.
  Eigen::Matrix4d& p = camera.clip_from_world;
  p.row(1) *= -1;
  p(2, 2) = -p(2, 2);
  p(2, 3) = -(z_max_mm + z_min_mm) / (z_max_mm - z_min_mm);
  camera.toward_viewer_W = -Eigen::Vector3d::UnitZ();
  return camera;
}

core::Result<TopView> RenderTopView(Renderer& renderer, const MeshHandle& mesh,
                                    const Eigen::Isometry3d& X_RM, const RenderInfo& info) {
  // A depth range that holds the whole mesh, whatever the pose, with a millimetre to spare.
  const double z_center = (X_RM * mesh.center_M).z();
  const double z_min = z_center - mesh.radius_mm - 1, z_max = z_center + mesh.radius_mm + 1;
  Scene scene;
  scene.camera = TopViewCamera(info, z_min, z_max);
  scene.lighting.ambient = kAmbient;
  scene.lighting.lights = {{kTowardLight_R, kDiffuse}};
  scene.items.push_back({.mesh = mesh, .X_WM = X_RM});
  // One frame per thread, reused: renderers belong to one thread, and a worker draws all the
  // poses of a part, and part after part, at the same few sizes.
  thread_local Frame frame;
  POSEDB_RETURN_IF_ERROR(renderer.DrawInto(scene, Readback::kColorAndDepth, frame));

  TopView view;
  view.info = info;
  view.shaded = GrayImage(info.width_px, info.height_px);
  view.mask = GrayImage(info.width_px, info.height_px);
  view.height = HeightImage(info.width_px, info.height_px);
  view.bottom = HeightImage(info.width_px, info.height_px);
  // The part's top in this pose: no pixel reads above it, nor below the table (exact depth in
  // the renderer keeps them there already; this holds whatever the backend).
  double top_mm = z_max;
  if (mesh.vertices_M != nullptr && !mesh.vertices_M->empty()) {
    top_mm = -INFINITY;
    for (const Eigen::Vector3d& p_M : *mesh.vertices_M) top_mm = std::max(top_mm, (X_RM * p_M).z());
  }
  const double range = z_max - z_min;
  for (size_t i = 0; i < frame.depth.size(); ++i) {
    const float d = frame.depth[i];
    if (d >= 1.0f) continue;
    view.shaded.pixels[i] = frame.color.pixels[3 * i];
    view.mask.pixels[i] = 255;
    view.height.pixels[i] = HeightCode(std::clamp(z_max - d * range, 0.0, top_mm));
  }
  scene.camera = BottomViewCamera(info, z_min, z_max);
  POSEDB_RETURN_IF_ERROR(renderer.DrawInto(scene, Readback::kColorAndDepth, frame));
  const size_t width = static_cast<size_t>(info.width_px);
  for (int j = 0; j < info.height_px; ++j) {
    const float* d = &frame.depth[static_cast<size_t>(info.height_px - 1 - j) * width];
    const size_t row = static_cast<size_t>(j) * width;
    for (size_t i = 0; i < width; ++i) {
      if (d[i] >= 1.0f || !view.mask.pixels[row + i]) continue;
      // Below the table plane (the face it rests on) is on it; never above the top.
      const double z = std::clamp(z_min + d[i] * range, 0.0, top_mm);
      view.bottom.pixels[row + i] = std::min(view.height.pixels[row + i], BottomCode(z));
    }
  }
  if (frame.depth.size() > kKeptFramePixels) frame = Frame();  // not megabytes held for good
  return view;
}

}  // namespace posedb::render
