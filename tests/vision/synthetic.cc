#include "tests/vision/synthetic.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "geometry/mesh_io.h"
#include "render/renderer.h"
#include "tests/support/stl_writer.h"

namespace posedb::testing {
namespace {

RenderedPart RenderLoaded(geometry::LoadedMesh loaded, double px_per_mm) {
  RenderedPart part;
  auto analysis = geometry::AnalyzePart(std::move(loaded), geometry::PartOptions{});
  if (!analysis.ok()) {
    ADD_FAILURE() << analysis.status();
    return part;
  }
  part.analysis = std::move(*analysis);
  auto renderer = render::CreateOsMesaRenderer();
  if (!renderer.ok()) {
    ADD_FAILURE() << renderer.status();
    return part;
  }
  render::PartRenderOptions options;
  options.top_view.px_per_mm = px_per_mm;
  auto renders = render::RenderPart(**renderer, part.analysis, options);
  if (!renders.ok()) {
    ADD_FAILURE() << renders.status();
    return part;
  }
  part.renders = std::move(*renders);
  for (size_t i = 0; i < part.renders.poses.size(); ++i) {
    part.pose_renders.push_back(PoseRendersOf(part.analysis.poses.poses[i], part.renders.poses[i]));
  }
  return part;
}

struct Sampler {
  const vision::PoseRenders* pose;
  Eigen::Matrix2d R_inv;  // rotation by -theta
  Eigen::Vector2d origin;
  double scale;

  // The render pixel (or -1) under table point p_T.
  bool At(const Eigen::Vector2d& p_T, int* shade) const {
    const Eigen::Vector2d r = R_inv * (p_T - origin) / scale;
    const double u = pose->origin_px.x() + r.x() * pose->px_per_mm;
    const double v = pose->origin_px.y() - r.y() * pose->px_per_mm;
    if (u < 0 || v < 0) return false;
    const int i = static_cast<int>(u);
    const int j = static_cast<int>(v);
    if (i >= pose->mask.width || j >= pose->mask.height || pose->mask.at(i, j) == 0) return false;
    *shade = pose->shaded.empty() ? 255 : pose->shaded.at(i, j);
    return true;
  }
};

Sampler SamplerOf(const RenderedPart& part, const Placement& p) {
  Sampler s;
  s.pose = &part.pose_renders.at(static_cast<size_t>(p.pose));
  s.R_inv = Eigen::Rotation2Dd(-p.theta_rad).toRotationMatrix();
  s.origin = {p.x_mm, p.y_mm};
  s.scale = p.scale;
  return s;
}

}  // namespace

vision::PoseTemplate BoxTemplate(double sx, double sy, double height_mm, double s) {
  vision::PoseTemplate t;
  t.px_per_mm = s;
  t.mask_width = static_cast<int>(std::lround(sx * s)) + 4;
  t.mask_height = static_cast<int>(std::lround(sy * s)) + 4;
  t.origin_px = {t.mask_width / 2.0, t.mask_height / 2.0};
  t.mask.assign(static_cast<size_t>(t.mask_width) * t.mask_height, 0);
  t.height_cmm.assign(t.mask.size(), 0);
  for (int j = 2; j < t.mask_height - 2; ++j) {
    for (int i = 2; i < t.mask_width - 2; ++i) {
      t.mask[static_cast<size_t>(j) * t.mask_width + i] = 1;
      t.height_cmm[static_cast<size_t>(j) * t.mask_width + i] =
          static_cast<std::uint16_t>(std::lround(height_mm * 100));
    }
  }
  t.top_height_mm = height_mm;
  t.mean_height_mm = vision::MeanHeightMm(t);
  return t;
}

vision::PoseRenders PoseRendersOf(const geometry::Pose& pose, const render::TopView& view) {
  vision::PoseRenders r;
  r.pose_index = pose.index;
  r.X_RM = pose.X_RM;
  r.symmetry_class = pose.symmetry_class;
  r.px_per_mm = view.info.px_per_mm;
  r.origin_px = view.info.origin_px;
  r.mask = view.mask;
  r.shaded = view.shaded;
  r.height = view.height.pixels;
  r.bottom = view.bottom.pixels;
  r.gap_low = view.gap_low.pixels;
  r.gap_high = view.gap_high.pixels;
  std::uint16_t top = 0;
  for (std::uint16_t h : view.height.pixels) top = std::max(top, h);
  r.top_height_mm = top * 0.01;
  return r;
}

RenderedPart RenderMesh(const geometry::TriangleMesh& mesh, double px_per_mm) {
  geometry::LoadOptions options;
  options.format_hint = "stl";
  auto loaded = geometry::ReadMeshFromMemory(EncodeBinaryStl(mesh), options);
  if (!loaded.ok()) {
    ADD_FAILURE() << loaded.status();
    return {};
  }
  return RenderLoaded(std::move(*loaded), px_per_mm);
}

RenderedPart RenderMeshFile(const std::string& path, double px_per_mm) {
  auto loaded = geometry::ReadMeshFile(path, {});
  if (!loaded.ok()) {
    ADD_FAILURE() << loaded.status();
    return {};
  }
  return RenderLoaded(std::move(*loaded), px_per_mm);
}

Eigen::AlignedBox2d FootprintPx(const vision::CameraModel& camera, const RenderedPart& part,
                                const Placement& placement) {
  const vision::PoseRenders& pose = part.pose_renders.at(static_cast<size_t>(placement.pose));
  const cv::Mat mask(pose.mask.height, pose.mask.width, CV_8UC1,
                     const_cast<std::uint8_t*>(pose.mask.pixels.data()));
  const cv::Rect box = cv::boundingRect(mask);
  Eigen::AlignedBox2d out;
  const Eigen::Rotation2Dd R(placement.theta_rad);
  for (int k = 0; k < 4; ++k) {
    const double u = box.x + ((k & 1) ? box.width : 0);
    const double v = box.y + ((k & 2) ? box.height : 0);
    const Eigen::Vector2d r((u - pose.origin_px.x()) / pose.px_per_mm,
                            (pose.origin_px.y() - v) / pose.px_per_mm);
    const Eigen::Vector2d p_T =
        Eigen::Vector2d(placement.x_mm, placement.y_mm) + placement.scale * (R * r);
    out.extend(camera.PixelOfTable(p_T));
  }
  return out;
}

vision::GrayImage SynthesizeScene(int width, int height, const vision::CameraModel& camera,
                                  const std::vector<PlacedPart>& parts, const FrameStyle& style,
                                  std::uint32_t seed) {
  cv::Mat ideal(height, width, CV_32F, cv::Scalar(style.table_level));
  const int ss = std::max(1, style.supersample);
  for (const PlacedPart& placed : parts) {
    const Sampler sampler = SamplerOf(*placed.part, placed.placement);
    Eigen::AlignedBox2d box = FootprintPx(camera, *placed.part, placed.placement);
    const int u0 = std::max(0, static_cast<int>(std::floor(box.min().x())) - 2);
    const int v0 = std::max(0, static_cast<int>(std::floor(box.min().y())) - 2);
    const int u1 = std::min(width - 1, static_cast<int>(std::ceil(box.max().x())) + 2);
    const int v1 = std::min(height - 1, static_cast<int>(std::ceil(box.max().y())) + 2);
    for (int v = v0; v <= v1; ++v) {
      float* row = ideal.ptr<float>(v);
      for (int u = u0; u <= u1; ++u) {
        int hits = 0;
        double shade_sum = 0;
        for (int b = 0; b < ss; ++b) {
          for (int a = 0; a < ss; ++a) {
            const Eigen::Vector2d q(u + (a + 0.5) / ss, v + (b + 0.5) / ss);
            int shade = 0;
            if (sampler.At(camera.TableOfPixel(q), &shade)) {
              ++hits;
              shade_sum += shade;
            }
          }
        }
        if (hits == 0) continue;
        const double coverage = static_cast<double>(hits) / (ss * ss);
        const double shade = shade_sum / hits / 255.0;
        const double part_value =
            style.part_level - style.shading * (style.part_level - style.table_level) * (1 - shade);
        row[u] = static_cast<float>(row[u] * (1 - coverage) + part_value * coverage);
      }
    }
  }
  if (style.blur_sigma_px > 0) {
    cv::GaussianBlur(ideal, ideal, cv::Size(0, 0), style.blur_sigma_px, style.blur_sigma_px,
                     cv::BORDER_REPLICATE);
  }
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 1);
  const double diag = std::hypot(width, height);
  const Eigen::Vector2d dir(std::cos(style.ramp_angle_rad), std::sin(style.ramp_angle_rad));
  vision::GrayImage out(width, height);
  for (int v = 0; v < height; ++v) {
    const float* row = ideal.ptr<float>(v);
    for (int u = 0; u < width; ++u) {
      const double along =
          (Eigen::Vector2d(u + 0.5 - width / 2.0, v + 0.5 - height / 2.0)).dot(dir);
      double value = row[u] * (1 + style.ramp * along / diag);
      value = value * style.gain + style.offset;
      if (style.noise_sigma > 0) value += style.noise_sigma * noise(rng);
      out.at(u, v) = static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));
    }
  }
  if (style.polarity == vision::Polarity::kLightOnDark && style.table_level > style.part_level) {
    ADD_FAILURE() << "light-on-dark frames need a part brighter than the table";
  }
  return out;
}

vision::GrayImage SynthesizeFrame(int width, int height, const vision::CameraModel& camera,
                                  const RenderedPart& part,
                                  const std::vector<Placement>& placements, const FrameStyle& style,
                                  std::uint32_t seed) {
  std::vector<PlacedPart> parts;
  for (const Placement& p : placements) parts.push_back({&part, p});
  return SynthesizeScene(width, height, camera, parts, style, seed);
}

vision::ModelIndex IndexOf(const RenderedPart& part, const std::string& model_id) {
  auto index = vision::BuildModelIndex(model_id, "test", part.pose_renders);
  if (!index.ok()) {
    ADD_FAILURE() << index.status();
    return {};
  }
  return std::move(*index);
}

vision::CameraModel ScaleCamera(double mm_per_px, int width, int height) {
  vision::CameraCalibration c;
  c.mapping = vision::TableMapping::kScale;
  c.mm_per_px = mm_per_px;
  c.origin_px = {width / 2.0, height / 2.0};
  return *vision::CameraModel::Create(c);
}

}  // namespace posedb::testing
