#pragma once

#include <span>

#include "core/result.h"
#include "geometry/convex_hull.h"
#include "geometry/mesh.h"
#include "geometry/stable_poses.h"
#include "render/image.h"
#include "render/overview.h"
#include "render/renderer.h"

// The drop test's landing map (the paper's Fig. 4): the part drawn like the overview, each
// face it came to rest on coloured by how often it did. render/ knows nothing of the physics:
// the caller hands in the faces and their counts.
namespace posedb::render {

// One face the part can rest on, with what the drop test measured on it.
struct LandedFace {
  // A computed pose, or, for a resting face the computation missed, a pose with only its
  // normal_M (the direction that points down) set.
  geometry::Pose face;
  bool computed = true;
  int count = 0;           // drops that came to rest on it
  double frequency = 0;    // count / drops at rest
  double probability = 0;  // the computed quasi-static probability; 0 for a missed face
};

struct LandingMapOptions {
  OverviewOptions overview;
  MeshUploadOptions upload;
};

// The colour of a face landed on with `fraction` of the most frequent face's frequency
// (0..1): pale yellow through orange to dark red. Thread-safe.
Rgb HeatColor(double fraction);
// The colour of a computed pose that never landed (a Type I pose).
inline constexpr Rgb kNeverLandedColor{96, 112, 140};

// Uploads `mesh_M` coloured by landing frequency, draws the two views with a legend that puts
// each face's measured frequency beside its computed probability, and frees the mesh again.
// `hull_M` is the mesh's convex hull; `at_rest` the number of drops that came to rest.
// Errors of Overview and the renderer. Thread-safety: the renderer's (renderer.h).
core::Result<RgbImage> LandingMap(Renderer& renderer, const geometry::TriangleMesh& mesh_M,
                                  const geometry::ConvexHull& hull_M,
                                  std::span<const LandedFace> faces, int at_rest,
                                  const LandingMapOptions& options);

}  // namespace posedb::render
