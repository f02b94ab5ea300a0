#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/result.h"
#include "core/status.h"
#include "geometry/mesh.h"
#include "render/image.h"

// The offscreen rasterizer behind every picture posedb draws: meshes uploaded once into GPU
// buffers, scenes of placed meshes drawn into colour and depth images. The backend is chosen by
// a factory (OSMesa's llvmpipe today, EGL later); nothing outside render/ sees OpenGL.
namespace posedb::render {

// The longest image side any renderer accepts, in pixels.
inline constexpr int kMaxImageSide = 8192;
// Directional lights per scene.
inline constexpr int kMaxLights = 2;

// A mesh held by a renderer, valid there until RemoveMesh or the renderer's end. The bounding
// sphere (model frame M, mm) lets callers place cameras and depth ranges; the vertices give a
// pose's exact extent (top views clamp their heights to it).
struct MeshHandle {
  int id = -1;
  std::uint64_t renderer = 0;  // which renderer holds it (a handle of another is refused)
  Eigen::Vector3d center_M = Eigen::Vector3d::Zero();
  double radius_mm = 0;
  std::shared_ptr<const std::vector<Eigen::Vector3d>> vertices_M;  // shared, read-only
};

struct MeshUploadOptions {
  // Corners of triangles whose normals differ by less than this share an averaged normal
  // (smooth scans, crisp CAD edges); 0 shades every triangle flat.
  double crease_angle_deg = 30;
};

// Where the camera looks from. `clip_from_world` maps scene points p_W to OpenGL clip
// coordinates; after the divide by w, image column u = (x + 1) / 2 * width_px and image row
// v = (1 - y) / 2 * height_px (row 0 at the top), depth (z + 1) / 2 in [0, 1], 0 nearest.
// Continuous pixel coordinates as docs/DESIGN.md section 3: pixel (u, v) is drawn when its centre
// (u + 0.5, v + 0.5) is covered (a centre exactly on an edge goes to the triangle on its right
// and below). The mapping must not mirror: back faces of closed outward meshes are culled.
struct Camera {
  int width_px = 0;
  int height_px = 0;
  Eigen::Matrix4d clip_from_world = Eigen::Matrix4d::Identity();
  // Unit vector from the scene toward the viewer (for highlights).
  Eigen::Vector3d toward_viewer_W = Eigen::Vector3d::UnitZ();
};

struct DirectionalLight {
  Eigen::Vector3d toward_light_W = Eigen::Vector3d::UnitZ();  // unit vector, scene frame
  double intensity = 1;
};

// Lambert plus ambient, with an optional Blinn-Phong highlight; surfaces are lit on both sides.
// A surface colour c comes out as c * (ambient + sum intensity * max(0, n.l)) + highlight,
// clamped to 1.
struct Lighting {
  double ambient = 0.25;
  std::vector<DirectionalLight> lights;  // at most kMaxLights
  double specular = 0;                   // highlight weight, 0: none
  double shininess = 32;
};

// Where a drawn mesh takes its colour from.
enum class Coloring { kUniform, kPerTriangle };
// How a drawn mesh covers what lies behind it.
enum class Blend { kOpaque, kTranslucent };

struct DrawItem {
  MeshHandle mesh;
  Eigen::Isometry3d X_WM = Eigen::Isometry3d::Identity();  // places the mesh in the scene
  Coloring coloring = Coloring::kUniform;
  Rgb color{255, 255, 255};  // for kUniform
  Blend blend = Blend::kOpaque;
  double opacity = 1;  // for kTranslucent, in (0, 1]
};

struct Scene {
  Camera camera;
  Lighting lighting;
  Rgb background{0, 0, 0};
  // Opaque items are drawn first, then translucent ones in this order, depth-tested against the
  // opaque ones but not against each other.
  std::vector<DrawItem> items;
  // Multisample antialiasing: 1 (exact coverage) or 4. Depth is read back only with 1.
  int samples = 1;
};

enum class Readback { kColor, kColorAndDepth };

struct Frame {
  RgbImage color;
  // Window depth per pixel in [0, 1], 1 where nothing was drawn; row-major, top row first.
  // Empty unless Readback::kColorAndDepth.
  std::vector<float> depth;
};

// One GL context and the meshes uploaded to it.
//
// Thread-safety: a Renderer belongs to the thread that created it (its GL context is current
// there); every call from another thread fails with kFailedPrecondition "wrong_thread", and it
// is destroyed on that thread too. Give each worker thread its own Renderer (or several: each
// call makes its own context current): different Renderers run concurrently, and the same
// inputs give the same pixels on any of them.
class Renderer {
 public:
  virtual ~Renderer() = default;

  // Uploads `mesh_M` once into vertex and index buffers. `triangle_colors` is empty or holds
  // one colour per triangle (used by Coloring::kPerTriangle). A mesh that bounds a solid with
  // outward triangles is drawn without its back faces; any other mesh with both sides.
  // kInvalidArgument "bad_mesh" for an empty mesh, an index out of range, a non-finite coordinate
  // or a colour count that does not match; kResourceExhausted "gl_out_of_memory".
  virtual core::Result<MeshHandle> AddMesh(const geometry::TriangleMesh& mesh_M,
                                           std::span<const Rgb> triangle_colors,
                                           const MeshUploadOptions& options) = 0;
  // Frees an uploaded mesh. kNotFound "unknown_mesh".
  virtual core::Status RemoveMesh(const MeshHandle& mesh) = 0;

  // Draws `scene` and reads the picture back. kInvalidArgument "bad_size" for a side outside
  // [1, kMaxImageSide], "bad_scene" for more than kMaxLights lights, samples other than 1 or 4,
  // depth asked with samples > 1, or an opacity outside (0, 1]; kNotFound "unknown_mesh";
  // kResourceExhausted "gl_out_of_memory"; kInternal "gl_error".
  virtual core::Result<Frame> Draw(const Scene& scene, Readback readback) = 0;
  // Draw into `frame`, reusing its buffers where they have the size already: repeated frames
  // of one size then touch no fresh memory (fresh megabytes cost page faults, about 1 ms a
  // 512 x 512 frame). The same errors as Draw; `frame` is unspecified after an error.
  virtual core::Status DrawInto(const Scene& scene, Readback readback, Frame& frame) = 0;

  // The backend in words, e.g. "OSMesa: llvmpipe (LLVM 15.0.6, 256 bits), OpenGL 4.5".
  virtual std::string Description() const = 0;
};

// A renderer on Mesa's OSMesa (software rasterizer llvmpipe, no display, no GPU), bound to the
// calling thread. llvmpipe's own rasterizer threads follow the LP_NUM_THREADS environment
// variable (0: draw on the calling thread only). kUnavailable "no_gl_context" when no OpenGL 3.3
// core context can be made. Thread-safe (each call makes an independent renderer).
core::Result<std::unique_ptr<Renderer>> CreateOsMesaRenderer();

}  // namespace posedb::render
