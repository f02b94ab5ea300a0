#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "geometry/mesh.h"
#include "geometry/part_analysis.h"
#include "render/part_renders.h"
#include "vision/camera.h"
#include "vision/image.h"
#include "vision/pose_index.h"

// Synthetic camera frames made from the renders of real parts, with exact ground truth: the
// tests and bench/match_benchmark.cc share them.
namespace posedb::testing {

// A part analysed and rendered on OSMesa, with the index's inputs.
struct RenderedPart {
  geometry::PartAnalysis analysis;
  render::PartRenders renders;
  std::vector<vision::PoseRenders> pose_renders;  // in pose order
};

// Analyses `mesh` (mm) and renders its top views; px_per_mm 0 lets the renderer choose
// (512 px on the longer side). Aborts the test (ADD_FAILURE) and returns an empty part when a
// step fails.
RenderedPart RenderMesh(const geometry::TriangleMesh& mesh, double px_per_mm = 0);
// The same from a mesh file.
RenderedPart RenderMeshFile(const std::string& path, double px_per_mm = 0);

// A box template by hand, no renderer: sx x sy mm at s px/mm, every pixel `height_mm` tall,
// the rest origin at its centre (closed-form checks of the projection and the outline).
vision::PoseTemplate BoxTemplate(double sx, double sy, double height_mm, double s);

// The index's input for one rendered pose.
vision::PoseRenders PoseRendersOf(const geometry::Pose& pose, const render::TopView& view);

// Where one part lies in a synthetic frame: the pose's rest frame origin at (x, y) on the table,
// rotated by theta about the table normal, drawn `scale` times its size about that origin.
struct Placement {
  int pose = 0;  // position in RenderedPart::pose_renders
  double x_mm = 0;
  double y_mm = 0;
  double theta_rad = 0;
  double scale = 1;
};

struct FrameStyle {
  vision::Polarity polarity = vision::Polarity::kDarkOnLight;
  double table_level = 200;  // gray level of the table
  double part_level = 60;    // of the part's brightest face
  double shading = 0.25;     // how much of the contrast the shaded render modulates
  double gain = 1;
  double offset = 0;
  double noise_sigma = 0;      // additive Gaussian noise, gray levels
  double blur_sigma_px = 0.8;  // Gaussian point spread
  double ramp = 0;             // illumination varies by +-ramp/2 across the frame
  double ramp_angle_rad = 0;
  int supersample = 8;  // samples per pixel side for exact coverage
};

// Draws the parts into a width x height frame seen by `camera`: each frame pixel's coverage by
// each part's mask render is integrated over supersample^2 points, the part's brightness
// follows its shaded render, then blur, illumination ramp, gain, offset and noise are applied.
vision::GrayImage SynthesizeFrame(int width, int height, const vision::CameraModel& camera,
                                  const RenderedPart& part,
                                  const std::vector<Placement>& placements, const FrameStyle& style,
                                  std::uint32_t seed);

// Several parts (each with its own renders) in one frame.
struct PlacedPart {
  const RenderedPart* part = nullptr;
  Placement placement;
};
vision::GrayImage SynthesizeScene(int width, int height, const vision::CameraModel& camera,
                                  const std::vector<PlacedPart>& parts, const FrameStyle& style,
                                  std::uint32_t seed);

// The frame pixels a placement's silhouette covers (its bounding box), for keeping parts apart.
Eigen::AlignedBox2d FootprintPx(const vision::CameraModel& camera, const RenderedPart& part,
                                const Placement& placement);

// Index of the rendered part.
vision::ModelIndex IndexOf(const RenderedPart& part, const std::string& model_id);

// An ideal mm-per-px camera with the table origin at the frame centre.
vision::CameraModel ScaleCamera(double mm_per_px, int width, int height);

}  // namespace posedb::testing
