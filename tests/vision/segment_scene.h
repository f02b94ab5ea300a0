#pragma once

#include <cstddef>  // vision/image.h uses size_t
#include <cstdint>
#include <vector>

#include "vision/image.h"

// Synthetic robot-cell frames for the segmentation tests and bench/segment_benchmark.cc: a gray
// table under an illumination gradient, parts with shaded faces (brighter, darker, or both),
// optics blur, a global exposure change between the registered empty table and the frame,
// sensor noise and dust specks, with the exact area of every part.
namespace posedb::testing {

enum class SceneShading {
  kFlat,      // `level` everywhere, plus the gradient along the long axis
  kCylinder,  // a cylinder on its side: `level` on its crest, `edge_level` at the silhouette,
              // varying as sqrt(1 - s^2) across it (s in [-1, 1] across the short axis)
  kTwoFaced,  // a top face at `level` on the first `split` of the short axis, a side face at
              // `edge_level` beyond it (a step between them)
};

// One part, frame pixels (continuous coordinates, pixel (u, v) covers [u, u+1) x [v, v+1)).
struct SceneShape {
  enum class Kind { kRectangle, kEllipse };
  Kind kind = Kind::kRectangle;
  double cx = 0;  // centre
  double cy = 0;
  double half_long = 20;   // half extent (semi-axis) along the long axis
  double half_short = 10;  // ... along the short axis
  double angle_rad = 0;    // of the long axis from +u
  SceneShading shading = SceneShading::kFlat;
  double level = 220;
  double edge_level = 180;
  double split = 0.6;   // kTwoFaced: the top face's share of the short axis
  double gradient = 0;  // gray levels per pixel along the long axis (face shading)
};

struct SceneSpeck {
  double cx = 0;
  double cy = 0;
  double diameter_px = 2.5;
  double level = 60;
};

struct SceneSpec {
  int width = 1280;
  int height = 960;
  double table_level = 150;  // at the frame centre, before the gain
  double ramp = 0.3;         // the illumination varies by +-ramp/2 across the frame
  double ramp_angle_rad = 0.5;
  double blur_sigma_px = 1.0;         // Gaussian point spread
  double noise_sigma = 3;             // frame noise, gray levels
  double background_noise_sigma = 3;  // noise of the registered empty-table frame
  double gain = 1;                    // frame = gain * scene + offset + noise
  double offset = 0;                  // (the background has gain 1, offset 0)
  std::vector<SceneShape> shapes;     // drawn in order, later ones on top
  std::vector<SceneSpeck> specks;     // in the frame only
  int supersample = 6;                // samples per pixel side for exact coverage
};

struct Scene {
  vision::GrayImage frame;
  vision::GrayImage background;  // the empty table (no parts, no specks)
  std::vector<double> area_px;   // exact area of each shape (shapes do not overlap)
  std::vector<double> perimeter_px;
  // The standard deviation of frame - (gain * background + offset) on the table, with both
  // frames' noise and 8-bit rounding.
  double difference_sigma = 0;
};

// Draws the scene. Thread-safe; the same seed gives the same frames.
Scene MakeScene(const SceneSpec& spec, std::uint32_t seed);

// A cell with seven parts: a bright box, a bright cylinder on its side darkening to its
// silhouette, a dark disc, a two-faced part brighter and darker than the table, a dark
// cylinder, a small bright box and a long thin bar; eight dust specks of 2 to 3 px.
SceneSpec CellSpec(int width, int height);

}  // namespace posedb::testing
