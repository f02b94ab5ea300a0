#include "render/top_view.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <tuple>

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

// Where a pixel centre's vertical line crosses the part's surface (AddColumnGaps).
struct Crossing {
  std::uint32_t pixel = 0;
  double z_mm = 0;
  int enters = 0;  // +1: a face turned down (the line enters material going up), -1: one turned up
  bool operator<(const Crossing& o) const {
    return std::tie(pixel, z_mm) < std::tie(o.pixel, o.z_mm);
  }
};

// The side of edge (a, b) that p lies on, computed with the end points in one fixed order, so
// that the two triangles sharing an edge get exactly opposite values for p.
double CanonicalEdgeSide(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                         const Eigen::Vector2d& p) {
  const bool ordered = std::tie(a.x(), a.y()) < std::tie(b.x(), b.y());
  const Eigen::Vector2d& lo = ordered ? a : b;
  const Eigen::Vector2d& hi = ordered ? b : a;
  return (hi.x() - lo.x()) * (p.y() - lo.y()) - (hi.y() - lo.y()) * (p.x() - lo.x());
}

// A triangle in image pixels, with its heights, for testing pixel centres against it.
struct ImageTriangle {
  std::array<Eigen::Vector2d, 3> p;
  std::array<double, 3> z;
  std::array<double, 3> interior{};  // per edge (k, k+1): the sign of its inner side

  // Whether p lies inside: on the inner side of every edge, a point on an edge going to the
  // triangle whose inner side is the edge's positive one (each point to exactly one of two
  // neighbours).
  bool Covers(const Eigen::Vector2d& q) const {
    for (int k = 0; k < 3; ++k) {
      const double e = CanonicalEdgeSide(p[k], p[(k + 1) % 3], q);
      if (e * interior[k] < 0 || (e == 0 && interior[k] < 0)) return false;
    }
    return true;
  }
  double HeightAt(const Eigen::Vector2d& q) const {
    auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
      return u.x() * v.y() - u.y() * v.x();
    };
    const double area = cross(p[1] - p[0], p[2] - p[0]);
    const double w1 = cross(q - p[0], p[2] - p[0]) / area;
    const double w2 = cross(p[1] - p[0], q - p[0]) / area;
    return z[0] + w1 * (z[1] - z[0]) + w2 * (z[2] - z[0]);
  }
};

// Every crossing of the covered pixels' centre lines with the mesh's faces that are not
// vertical.
std::vector<Crossing> CrossingsOf(const geometry::TriangleMesh& mesh_M,
                                  const Eigen::Isometry3d& X_RM, const TopView& view) {
  const RenderInfo& info = view.info;
  std::vector<Eigen::Vector3d> p_R;
  p_R.reserve(mesh_M.vertices.size());
  for (const Eigen::Vector3d& p : mesh_M.vertices) p_R.push_back(X_RM * p);
  std::vector<Crossing> crossings;
  for (const geometry::Triangle& tri : mesh_M.triangles) {
    ImageTriangle t;
    for (int k = 0; k < 3; ++k) {
      t.p[k] = PixelOf(info, p_R[static_cast<size_t>(tri[k])]);
      t.z[k] = p_R[static_cast<size_t>(tri[k])].z();
    }
    const Eigen::Vector3d& a = p_R[static_cast<size_t>(tri[0])];
    const double normal_z =
        (p_R[static_cast<size_t>(tri[1])] - a).cross(p_R[static_cast<size_t>(tri[2])] - a).z();
    bool flat = false;
    for (int k = 0; k < 3; ++k) {
      const double inner = CanonicalEdgeSide(t.p[k], t.p[(k + 1) % 3], t.p[(k + 2) % 3]);
      flat = flat || inner == 0;
      t.interior[k] = inner > 0 ? 1 : -1;
    }
    if (flat || normal_z == 0) continue;  // a vertical face: no pixel centre line crosses it
    const int enters = normal_z < 0 ? 1 : -1;
    Eigen::AlignedBox2d box;
    for (const Eigen::Vector2d& q : t.p) box.extend(q);
    // Pixels whose centres (i + 0.5, j + 0.5) can lie in the box.
    const int i0 = std::max(0, static_cast<int>(std::ceil(box.min().x() - 0.5)));
    const int i1 = std::min(info.width_px - 1, static_cast<int>(std::floor(box.max().x() - 0.5)));
    const int j0 = std::max(0, static_cast<int>(std::ceil(box.min().y() - 0.5)));
    const int j1 = std::min(info.height_px - 1, static_cast<int>(std::floor(box.max().y() - 0.5)));
    for (int j = j0; j <= j1; ++j) {
      for (int i = i0; i <= i1; ++i) {
        const auto pixel = static_cast<std::uint32_t>(j * info.width_px + i);
        if (!view.mask.pixels[pixel]) continue;
        const Eigen::Vector2d centre(i + 0.5, j + 0.5);
        if (!t.Covers(centre)) continue;
        crossings.push_back({pixel, t.HeightAt(centre), enters});
      }
    }
  }
  std::sort(crossings.begin(), crossings.end());
  return crossings;
}

// The widest gap between two intervals of material along one pixel's crossings (sorted by
// height), as (top of the lower, underside of the upper) in mm; (0, 0) without one.
std::pair<double, double> WidestGap(const Crossing* begin, const Crossing* end) {
  std::pair<double, double> widest{0, 0};
  int depth = 0;
  double left_at = 0;
  bool left = false;  // material was entered and left again below
  for (const Crossing* c = begin; c != end; ++c) {
    const int before = depth;
    depth += c->enters;
    if (before > 0 && depth <= 0) {
      left_at = c->z_mm;
      left = true;
    } else if (before <= 0 && depth > 0 && left &&
               c->z_mm - left_at > widest.second - widest.first) {
      widest = {left_at, c->z_mm};
    }
  }
  return widest;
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

void AddColumnGaps(const geometry::TriangleMesh& mesh_M, const Eigen::Isometry3d& X_RM,
                   TopView* view) {
  const int w = view->info.width_px, h = view->info.height_px;
  view->gap_low = HeightImage(w, h);
  view->gap_high = HeightImage(w, h);
  if (view->mask.pixels.size() != static_cast<size_t>(w) * h) return;
  const std::vector<Crossing> crossings = CrossingsOf(mesh_M, X_RM, *view);
  constexpr int kLeastGapCmm = 5;
  for (size_t a = 0; a < crossings.size();) {
    size_t b = a;
    while (b < crossings.size() && crossings[b].pixel == crossings[a].pixel) ++b;
    const auto [low_mm, high_mm] = WidestGap(&crossings[a], crossings.data() + b);
    const std::uint32_t pixel = crossings[a].pixel;
    a = b;
    if (high_mm <= low_mm) continue;
    // Within the column the renders saw: the codes of the same rounding as theirs.
    const int low = std::max<int>(BottomCode(low_mm), view->bottom.pixels[pixel]);
    const int high = std::min<int>(HeightCode(high_mm), view->height.pixels[pixel]);
    if (low <= 0 || high - low < kLeastGapCmm) continue;
    view->gap_low.pixels[pixel] = static_cast<std::uint16_t>(low);
    view->gap_high.pixels[pixel] = static_cast<std::uint16_t>(high);
  }
}

}  // namespace posedb::render
