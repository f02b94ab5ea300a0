#include "tests/vision/segment_scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace posedb::testing {
namespace {

constexpr double kPi = std::numbers::pi;

// The illumination at (x, y): 1 at the centre, +-ramp/2 at the frame's extremes along the ramp.
struct Illumination {
  double cx, cy, c, s, extent, ramp;
  double At(double x, double y) const { return 1 + ramp * ((x - cx) * c + (y - cy) * s) / extent; }
};

// Reflected level of a shape at a point in its own axes (a along the long axis, b across), or
// a negative value when the point is outside it.
double ShapeLevel(const SceneShape& shape, double a, double b) {
  const double s = b / shape.half_short;
  if (shape.kind == SceneShape::Kind::kRectangle) {
    if (std::abs(a) > shape.half_long || std::abs(b) > shape.half_short) return -1;
  } else {
    const double t = a / shape.half_long;
    if (t * t + s * s > 1) return -1;
  }
  switch (shape.shading) {
    case SceneShading::kFlat:
      return shape.level + shape.gradient * a;
    case SceneShading::kCylinder:
      return shape.edge_level +
             (shape.level - shape.edge_level) * std::sqrt(std::max(0.0, 1 - s * s)) +
             shape.gradient * a;
    case SceneShading::kTwoFaced:
      return ((s + 1) / 2 < shape.split ? shape.level : shape.edge_level) + shape.gradient * a;
  }
  return -1;
}

// Draws one region (given by its level function) over `radiance` with supersampled coverage.
template <typename LevelFn>
void Draw(cv::Mat& radiance, const Illumination& light, int supersample, double x0, double y0,
          double x1, double y1, LevelFn level_at) {
  const int i0 = std::max(0, static_cast<int>(std::floor(x0)));
  const int j0 = std::max(0, static_cast<int>(std::floor(y0)));
  const int i1 = std::min(radiance.cols - 1, static_cast<int>(std::ceil(x1)));
  const int j1 = std::min(radiance.rows - 1, static_cast<int>(std::ceil(y1)));
  const int n = supersample;
  for (int j = j0; j <= j1; ++j) {
    float* row = radiance.ptr<float>(j);
    for (int i = i0; i <= i1; ++i) {
      double inside = 0;
      int count = 0;
      for (int sj = 0; sj < n; ++sj) {
        for (int si = 0; si < n; ++si) {
          const double x = i + (si + 0.5) / n;
          const double y = j + (sj + 0.5) / n;
          const double level = level_at(x, y);
          if (level < 0) continue;
          inside += level * light.At(x, y);
          ++count;
        }
      }
      if (count == 0) continue;
      row[i] = static_cast<float>((inside + row[i] * (n * n - count)) / (n * n));
    }
  }
}

vision::GrayImage Quantized(const cv::Mat& image) {
  vision::GrayImage out(image.cols, image.rows);
  for (int j = 0; j < image.rows; ++j) {
    const float* row = image.ptr<float>(j);
    for (int i = 0; i < image.cols; ++i) {
      out.at(i, j) = static_cast<std::uint8_t>(std::clamp(std::lround(row[i]), 0L, 255L));
    }
  }
  return out;
}

}  // namespace

Scene MakeScene(const SceneSpec& spec, std::uint32_t seed) {
  Scene scene;
  const double c = std::cos(spec.ramp_angle_rad);
  const double s = std::sin(spec.ramp_angle_rad);
  const Illumination light{spec.width / 2.0,
                           spec.height / 2.0,
                           c,
                           s,
                           std::abs(spec.width * c) + std::abs(spec.height * s),
                           spec.ramp};
  cv::Mat table(spec.height, spec.width, CV_32F);
  for (int j = 0; j < spec.height; ++j) {
    float* row = table.ptr<float>(j);
    for (int i = 0; i < spec.width; ++i) {
      row[i] = static_cast<float>(spec.table_level * light.At(i + 0.5, j + 0.5));
    }
  }
  cv::Mat radiance = table.clone();
  for (const SceneShape& shape : spec.shapes) {
    const double ca = std::cos(shape.angle_rad);
    const double sa = std::sin(shape.angle_rad);
    const double ex = std::abs(shape.half_long * ca) + std::abs(shape.half_short * sa);
    const double ey = std::abs(shape.half_long * sa) + std::abs(shape.half_short * ca);
    Draw(radiance, light, spec.supersample, shape.cx - ex - 1, shape.cy - ey - 1, shape.cx + ex + 1,
         shape.cy + ey + 1, [&](double x, double y) {
           const double du = x - shape.cx;
           const double dv = y - shape.cy;
           return ShapeLevel(shape, du * ca + dv * sa, -du * sa + dv * ca);
         });
    const double a = shape.half_long;
    const double b = shape.half_short;
    if (shape.kind == SceneShape::Kind::kRectangle) {
      scene.area_px.push_back(4 * a * b);
      scene.perimeter_px.push_back(4 * (a + b));
    } else {
      const double h = (a - b) * (a - b) / ((a + b) * (a + b));
      scene.area_px.push_back(kPi * a * b);
      scene.perimeter_px.push_back(kPi * (a + b) * (1 + 3 * h / (10 + std::sqrt(4 - 3 * h))));
    }
  }
  for (const SceneSpeck& speck : spec.specks) {
    const double r = speck.diameter_px / 2;
    Draw(radiance, light, spec.supersample, speck.cx - r - 1, speck.cy - r - 1, speck.cx + r + 1,
         speck.cy + r + 1, [&](double x, double y) {
           return std::hypot(x - speck.cx, y - speck.cy) <= r ? speck.level : -1.0;
         });
  }
  if (spec.blur_sigma_px > 0) {
    cv::GaussianBlur(radiance, radiance, cv::Size(0, 0), spec.blur_sigma_px, spec.blur_sigma_px,
                     cv::BORDER_REPLICATE);
  }
  std::mt19937 rng(seed);
  std::normal_distribution<float> frame_noise(0.0f, static_cast<float>(spec.noise_sigma));
  std::normal_distribution<float> table_noise(0.0f,
                                              static_cast<float>(spec.background_noise_sigma));
  cv::Mat frame(spec.height, spec.width, CV_32F);
  for (int j = 0; j < spec.height; ++j) {
    const float* in = radiance.ptr<float>(j);
    const float* t = table.ptr<float>(j);
    float* out = frame.ptr<float>(j);
    float* bg = table.ptr<float>(j);
    for (int i = 0; i < spec.width; ++i) {
      out[i] = static_cast<float>(spec.gain * in[i] + spec.offset) + frame_noise(rng);
      bg[i] = t[i] + table_noise(rng);
    }
  }
  scene.frame = Quantized(frame);
  scene.background = Quantized(table);
  const double g = spec.gain;
  scene.difference_sigma =
      std::sqrt(spec.noise_sigma * spec.noise_sigma + 1.0 / 12 +
                g * g * (spec.background_noise_sigma * spec.background_noise_sigma + 1.0 / 12));
  return scene;
}

SceneSpec CellSpec(int width, int height) {
  SceneSpec spec;
  spec.width = width;
  spec.height = height;
  spec.table_level = 120;
  const double k = width / 1280.0;  // sizes scale with the frame
  using Kind = SceneShape::Kind;
  auto at = [&](double fx, double fy, Kind kind, double half_long, double half_short, double angle,
                SceneShading shading, double level, double edge_level, double gradient) {
    SceneShape shape;
    shape.kind = kind;
    shape.cx = fx * width;
    shape.cy = fy * height;
    shape.half_long = half_long * k;
    shape.half_short = half_short * k;
    shape.angle_rad = angle;
    shape.shading = shading;
    shape.level = level;
    shape.edge_level = edge_level;
    shape.gradient = gradient / k;
    shape.split = 0.55;
    spec.shapes.push_back(shape);
  };
  at(0.2, 0.25, Kind::kRectangle, 70, 45, 0.3, SceneShading::kFlat, 185, 0, 0.15);
  at(0.5, 0.22, Kind::kRectangle, 110, 28, -0.2, SceneShading::kCylinder, 190, 150, -0.1);
  at(0.8, 0.25, Kind::kEllipse, 45, 45, 0, SceneShading::kFlat, 50, 0, 0.1);
  at(0.25, 0.7, Kind::kRectangle, 80, 40, 0.9, SceneShading::kTwoFaced, 180, 65, 0.2);
  at(0.55, 0.65, Kind::kRectangle, 90, 22, 1.2, SceneShading::kCylinder, 80, 40, 0);
  at(0.8, 0.7, Kind::kRectangle, 22, 14, -0.6, SceneShading::kFlat, 185, 0, 0);
  at(0.5, 0.9, Kind::kRectangle, 120, 6, 0.05, SceneShading::kFlat, 50, 0, 0);
  const double specks[][3] = {{0.1, 0.5, 2}, {0.35, 0.45, 3},   {0.65, 0.45, 2.5}, {0.9, 0.5, 3},
                              {0.1, 0.9, 2}, {0.95, 0.92, 2.5}, {0.45, 0.05, 3},   {0.7, 0.9, 2}};
  int n = 0;
  for (const auto& p : specks) {
    spec.specks.push_back({p[0] * width, p[1] * height, p[2], n++ % 2 == 0 ? 40.0 : 200.0});
  }
  return spec;
}

}  // namespace posedb::testing
