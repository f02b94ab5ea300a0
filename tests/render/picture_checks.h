#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "geometry/mesh.h"
#include "geometry/part_analysis.h"
#include "render/image.h"
#include "render/renderer.h"
#include "render/top_view.h"

// What the render tests measure pictures against: the analysis of a generated solid, and
// silhouettes and height maps computed on the CPU from the geometry and a RenderInfo alone.
namespace posedb::render::testing {

// The part analysis of `mesh`, loaded through the real loader from binary STL bytes. Fails the
// calling test (and returns an empty analysis) on error.
geometry::PartAnalysis AnalyzeShape(const geometry::TriangleMesh& mesh);

// A fresh OSMesa renderer; fails the calling test on error.
std::unique_ptr<Renderer> NewRenderer();

// Pixels whose centre lies inside (or on the edge of) any triangle of `mesh` moved by X_RM and
// projected as `info` says (docs/DESIGN.md section 3): 255 inside, 0 outside.
GrayImage ProjectedSilhouette(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& X_RM,
                              const RenderInfo& info);

// The highest z (0.01 mm units, rounded) of the triangles over each pixel centre; 0 elsewhere.
HeightImage ProjectedHeights(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& X_RM,
                             const RenderInfo& info);

// The convex hull of the projected `points_M` (moved by X_RM), rasterized at pixel centres.
GrayImage ProjectedConvexHull(const std::vector<Eigen::Vector3d>& points_M,
                              const Eigen::Isometry3d& X_RM, const RenderInfo& info);

// The image mirrored left to right.
GrayImage Mirrored(const GrayImage& image);

// Number of non-zero pixels.
int CountNonZero(const GrayImage& image);
// Intersection over union of the non-zero pixels of two images of one size.
double IoU(const GrayImage& a, const GrayImage& b);

}  // namespace posedb::render::testing
