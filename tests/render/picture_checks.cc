#include "tests/render/picture_checks.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <gtest/gtest.h>

#include "geometry/mesh_io.h"
#include "tests/support/stl_writer.h"

namespace posedb::render::testing {
namespace {

using Eigen::Vector2d;

double Cross(const Vector2d& a, const Vector2d& b, const Vector2d& p) {
  return (b - a).x() * (p - a).y() - (b - a).y() * (p - a).x();
}

// Pixel centres exactly on an edge (common: shapes centred in an odd-sized image) count for
// the shape on their right and below, as the rasterizer's top-left rule has it.
constexpr double kNudge = 1e-7;

// Calls visit(u, v, z) for every pixel centre inside or on triangle (a, b, c) in pixel
// coordinates, z interpolated from the corners' heights. Zero-area triangles cover nothing.
template <typename Visit>
void ForEachCoveredPixel(const std::array<Eigen::Vector3d, 3>& tri, int width, int height,
                         Visit visit) {
  const Vector2d a = tri[0].head<2>(), b = tri[1].head<2>(), c = tri[2].head<2>();
  const double area = Cross(a, b, c);
  if (std::abs(area) < 1e-12) return;
  const int u_lo = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
  const int u_hi =
      std::min(width - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
  const int v_lo = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
  const int v_hi =
      std::min(height - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
  for (int v = v_lo; v <= v_hi; ++v) {
    for (int u = u_lo; u <= u_hi; ++u) {
      const Vector2d p(u + 0.5 + kNudge, v + 0.5 + kNudge);
      const double wa = Cross(b, c, p) / area, wb = Cross(c, a, p) / area,
                   wc = Cross(a, b, p) / area;
      if (wa < 0 || wb < 0 || wc < 0) continue;
      // Inside a triangle the height is a mean of its corners'; on a sliver the weights'
      // rounding alone would carry it outside them.
      const double z = wa * tri[0].z() + wb * tri[1].z() + wc * tri[2].z();
      visit(u, v,
            std::clamp(z, std::min({tri[0].z(), tri[1].z(), tri[2].z()}),
                       std::max({tri[0].z(), tri[1].z(), tri[2].z()})));
    }
  }
}

// Each triangle of the mesh in pixel coordinates (u, v) with its rest-frame heights as z.
std::vector<std::array<Eigen::Vector3d, 3>> ProjectedTriangles(const geometry::TriangleMesh& mesh,
                                                               const Eigen::Isometry3d& X_RM,
                                                               const RenderInfo& info) {
  std::vector<std::array<Eigen::Vector3d, 3>> out;
  for (const geometry::Triangle& t : mesh.triangles) {
    std::array<Eigen::Vector3d, 3> tri;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p_R = X_RM * mesh.vertices[t[k]];
      const Vector2d px = PixelOf(info, p_R);
      tri[k] = {px.x(), px.y(), p_R.z()};
    }
    out.push_back(tri);
  }
  return out;
}

}  // namespace

geometry::PartAnalysis AnalyzeShape(const geometry::TriangleMesh& mesh) {
  geometry::LoadOptions options;
  options.format_hint = "stl";
  auto loaded = geometry::ReadMeshFromMemory(posedb::testing::EncodeBinaryStl(mesh), options);
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  if (!loaded.ok()) return {};
  auto analysis = geometry::AnalyzePart(std::move(*loaded), geometry::PartOptions{});
  EXPECT_TRUE(analysis.ok()) << analysis.status();
  if (!analysis.ok()) return {};
  return std::move(*analysis);
}

std::unique_ptr<Renderer> NewRenderer() {
  auto renderer = CreateOsMesaRenderer();
  EXPECT_TRUE(renderer.ok()) << renderer.status();
  return renderer.ok() ? std::move(*renderer) : nullptr;
}

GrayImage ProjectedSilhouette(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& X_RM,
                              const RenderInfo& info) {
  GrayImage image(info.width_px, info.height_px);
  for (const auto& tri : ProjectedTriangles(mesh, X_RM, info)) {
    ForEachCoveredPixel(tri, image.width, image.height,
                        [&](int u, int v, double) { image.at(u, v) = 255; });
  }
  return image;
}

HeightImage ProjectedHeights(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& X_RM,
                             const RenderInfo& info) {
  std::vector<double> top(static_cast<size_t>(info.width_px) * info.height_px, -INFINITY);
  for (const auto& tri : ProjectedTriangles(mesh, X_RM, info)) {
    ForEachCoveredPixel(tri, info.width_px, info.height_px, [&](int u, int v, double z) {
      double& best = top[static_cast<size_t>(v) * info.width_px + u];
      best = std::max(best, z);
    });
  }
  HeightImage image(info.width_px, info.height_px);
  for (size_t i = 0; i < top.size(); ++i) {
    if (std::isfinite(top[i])) {
      image.pixels[i] =
          static_cast<std::uint16_t>(std::clamp(std::lround(top[i] * 100), 1L, 65535L));
    }
  }
  return image;
}

// Andrew's monotone chain, then the pixel-centre test against every hull edge.
GrayImage ProjectedConvexHull(const std::vector<Eigen::Vector3d>& points_M,
                              const Eigen::Isometry3d& X_RM, const RenderInfo& info) {
  std::vector<Vector2d> pts;
  pts.reserve(points_M.size());
  for (const Eigen::Vector3d& p : points_M) pts.push_back(PixelOf(info, X_RM * p));
  std::sort(pts.begin(), pts.end(), [](const Vector2d& a, const Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  std::vector<Vector2d> hull(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && Cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && Cross(hull[k - 2], hull[k - 1], pts[i - 1]) <= 0) --k;
    hull[k++] = pts[i - 1];
  }
  hull.resize(k - 1);
  GrayImage image(info.width_px, info.height_px);
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      const Vector2d p(u + 0.5 + kNudge, v + 0.5 + kNudge);
      bool inside = true;
      for (size_t i = 0; i < hull.size() && inside; ++i) {
        inside = Cross(hull[i], hull[(i + 1) % hull.size()], p) >= 0;
      }
      if (inside) image.at(u, v) = 255;
    }
  }
  return image;
}

GrayImage Mirrored(const GrayImage& image) {
  GrayImage out(image.width, image.height);
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) out.at(u, v) = image.at(image.width - 1 - u, v);
  }
  return out;
}

int CountNonZero(const GrayImage& image) {
  return static_cast<int>(std::count_if(image.pixels.begin(), image.pixels.end(),
                                        [](std::uint8_t p) { return p != 0; }));
}

double IoU(const GrayImage& a, const GrayImage& b) {
  int both = 0, either = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    both += a.pixels[i] != 0 && b.pixels[i] != 0;
    either += a.pixels[i] != 0 || b.pixels[i] != 0;
  }
  return either == 0 ? 1.0 : static_cast<double>(both) / either;
}

}  // namespace posedb::render::testing
