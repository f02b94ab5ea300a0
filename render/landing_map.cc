#include "render/landing_map.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace posedb::render {
namespace {

// Stops of a sequential yellow-orange-red scale (ColorBrewer YlOrRd), readable on gray and
// in print; the most frequent face is the darkest.
constexpr std::array<Rgb, 5> kHeatStops = {
    {{255, 237, 160}, {254, 178, 76}, {240, 59, 32}, {189, 0, 38}, {110, 0, 30}}};

std::string Percent(double fraction) {
  char text[32];
  std::snprintf(text, sizeof text, fraction < 0.001 && fraction > 0 ? "%.2f %%" : "%.1f %%",
                100 * fraction);
  return text;
}

std::string LabelOf(const LandedFace& face) {
  const std::string measured = face.count == 0 ? "never" : Percent(face.frequency);
  if (!face.computed) return "missed  " + measured + " (not computed)";
  return "pose " + std::to_string(face.face.index) + "  " + measured + " (calc " +
         Percent(face.probability) + ")";
}

OverviewStyle LandingStyle(std::span<const LandedFace> faces, int at_rest) {
  double most = 0;
  for (const LandedFace& face : faces) most = std::max(most, face.frequency);
  OverviewStyle style;
  for (const LandedFace& face : faces) {
    style.colors.push_back(face.count == 0 ? kNeverLandedColor
                                           : HeatColor(most > 0 ? face.frequency / most : 0));
    style.labels.push_back(LabelOf(face));
  }
  style.title = "Landing frequencies, " + std::to_string(at_rest) + " drops at rest";
  style.footnote = "measured (computed); darkest = most frequent (" + Percent(most) +
                   "), slate = computed but never landed";
  return style;
}

}  // namespace

Rgb HeatColor(double fraction) {
  const double t = std::clamp(std::isfinite(fraction) ? fraction : 0.0, 0.0, 1.0) *
                   static_cast<double>(kHeatStops.size() - 1);
  const size_t i = std::min(static_cast<size_t>(t), kHeatStops.size() - 2);
  const double w = t - static_cast<double>(i);
  auto mix = [w](int a, int b) {
    return static_cast<unsigned char>(std::lround((1 - w) * a + w * b));
  };
  const Rgb& a = kHeatStops[i];
  const Rgb& b = kHeatStops[i + 1];
  return {mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b)};
}

core::Result<RgbImage> LandingMap(Renderer& renderer, const geometry::TriangleMesh& mesh_M,
                                  const geometry::ConvexHull& hull_M,
                                  std::span<const LandedFace> faces, int at_rest,
                                  const LandingMapOptions& options) {
  std::vector<geometry::Pose> poses;
  for (const LandedFace& face : faces) poses.push_back(face.face);
  const OverviewStyle style = LandingStyle(faces, at_rest);
  const std::vector<Rgb> colors =
      SupportFaceColors(mesh_M, hull_M, poses, style.colors, options.overview);
  POSEDB_ASSIGN_OR_RETURN(const MeshHandle mesh, renderer.AddMesh(mesh_M, colors, options.upload));
  core::Result<RgbImage> picture = Overview(renderer, mesh, hull_M, poses, style, options.overview);
  const core::Status removed = renderer.RemoveMesh(mesh);
  if (picture.ok() && !removed.ok()) return removed;
  return picture;
}

}  // namespace posedb::render
