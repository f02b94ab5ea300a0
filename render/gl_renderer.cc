#include "render/gl_renderer.h"

#include <GL/glcorearb.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <numbers>
#include <span>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace posedb::render::internal {
namespace {

// Every GL entry point used, loaded through the context's loader (no link-time GL symbols, so
// another libGL in the process cannot capture the calls).
#define POSEDB_GL_FUNCTIONS(X)                                               \
  X(PFNGLGETERRORPROC, GetError)                                             \
  X(PFNGLGETSTRINGPROC, GetString)                                           \
  X(PFNGLVIEWPORTPROC, Viewport)                                             \
  X(PFNGLCLEARCOLORPROC, ClearColor)                                         \
  X(PFNGLCLEARDEPTHPROC, ClearDepth)                                         \
  X(PFNGLCLEARPROC, Clear)                                                   \
  X(PFNGLENABLEPROC, Enable)                                                 \
  X(PFNGLDISABLEPROC, Disable)                                               \
  X(PFNGLDEPTHFUNCPROC, DepthFunc)                                           \
  X(PFNGLDEPTHMASKPROC, DepthMask)                                           \
  X(PFNGLBLENDFUNCPROC, BlendFunc)                                           \
  X(PFNGLPIXELSTOREIPROC, PixelStorei)                                       \
  X(PFNGLREADBUFFERPROC, ReadBuffer)                                         \
  X(PFNGLREADPIXELSPROC, ReadPixels)                                         \
  X(PFNGLDRAWELEMENTSPROC, DrawElements)                                     \
  X(PFNGLCULLFACEPROC, CullFace)                                             \
  X(PFNGLFRONTFACEPROC, FrontFace)                                           \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                                         \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                                         \
  X(PFNGLBUFFERDATAPROC, BufferData)                                         \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                   \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                               \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                               \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                         \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                       \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)               \
  X(PFNGLCREATESHADERPROC, CreateShader)                                     \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                                     \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                                   \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                                       \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                             \
  X(PFNGLDELETESHADERPROC, DeleteShader)                                     \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                                   \
  X(PFNGLATTACHSHADERPROC, AttachShader)                                     \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                                       \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                                     \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                           \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                                         \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                         \
  X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)                             \
  X(PFNGLUNIFORMMATRIX3FVPROC, UniformMatrix3fv)                             \
  X(PFNGLUNIFORM4FVPROC, Uniform4fv)                                         \
  X(PFNGLUNIFORM3FVPROC, Uniform3fv)                                         \
  X(PFNGLUNIFORM2FVPROC, Uniform2fv)                                         \
  X(PFNGLUNIFORM1FVPROC, Uniform1fv)                                         \
  X(PFNGLUNIFORM1FPROC, Uniform1f)                                           \
  X(PFNGLUNIFORM1IPROC, Uniform1i)                                           \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                               \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                               \
  X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                         \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)               \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)                 \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)                             \
  X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)                             \
  X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers)                       \
  X(PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC, RenderbufferStorageMultisample) \
  X(PFNGLBLITFRAMEBUFFERPROC, BlitFramebuffer)

struct Gl {
#define POSEDB_GL_MEMBER(type, name) type name = nullptr;
  POSEDB_GL_FUNCTIONS(POSEDB_GL_MEMBER)
#undef POSEDB_GL_MEMBER
};

core::Status LoadGl(GlProcLoader loader, Gl* gl) {
#define POSEDB_GL_LOAD(type, name)                                                            \
  gl->name = reinterpret_cast<type>(loader("gl" #name));                                      \
  if (gl->name == nullptr) {                                                                  \
    return core::UnavailableError("no_gl_context", "OpenGL function gl" #name " is missing"); \
  }
  POSEDB_GL_FUNCTIONS(POSEDB_GL_LOAD)
#undef POSEDB_GL_LOAD
  return core::OkStatus();
}

// Positions relative to the mesh centre (float keeps sub-micrometre detail that way), the
// corner's shading normal, and the triangle's colour.
struct Vertex {
  float position[3];
  float normal[3];
  std::uint8_t color[4];
};
static_assert(sizeof(Vertex) == 28);

bool SameVertex(const Vertex& a, const Vertex& b) {
  return std::equal(a.position, a.position + 3, b.position) &&
         std::equal(a.normal, a.normal + 3, b.normal) && std::equal(a.color, a.color + 4, b.color);
}

// Attribute offsets into the bound buffer, passed as pointers as the GL API has it.
const void* BufferOffset(size_t bytes) {
  return reinterpret_cast<const void*>(bytes);  // NOLINT(performance-no-int-to-ptr)
}

constexpr char kVertexShader[] = R"(#version 330 core
layout(location = 0) in vec3 position_M;
layout(location = 1) in vec3 normal_M;
layout(location = 2) in vec4 vertex_color;
uniform mat4 clip_from_model;
uniform mat3 R_WM;
uniform vec4 item_color;
uniform int use_vertex_color;
out vec3 normal_W;
out vec4 base_color;
void main() {
  gl_Position = clip_from_model * vec4(position_M, 1.0);
  normal_W = R_WM * normal_M;
  base_color = use_vertex_color != 0 ? vec4(vertex_color.rgb, item_color.a) : item_color;
}
)";

constexpr char kFragmentShader[] = R"(#version 330 core
in vec3 normal_W;
in vec4 base_color;
uniform float ambient;
uniform int light_count;
uniform vec3 toward_light[2];
uniform float light_intensity[2];
uniform vec3 toward_viewer;
uniform float specular;
uniform float shininess;
out vec4 frag_color;
void main() {
  vec3 n = normalize(normal_W);
  if (!gl_FrontFacing) n = -n;
  float diffuse = ambient;
  float highlight = 0.0;
  for (int i = 0; i < light_count; ++i) {
    diffuse += light_intensity[i] * max(dot(n, toward_light[i]), 0.0);
    if (specular > 0.0) {
      vec3 h = normalize(toward_light[i] + toward_viewer);
      highlight += light_intensity[i] * specular * pow(max(dot(n, h), 0.0), shininess);
    }
  }
  frag_color = vec4(min(base_color.rgb * diffuse + vec3(highlight), vec3(1.0)), base_color.a);
}
)";

// The same lighting for the common case of one uniform colour and no highlight (every top
// view), evaluated per vertex: llvmpipe sets up every varying of every triangle, and two
// varyings instead of seven took a 50,000-triangle top view from 16.5-20.6 to 9.4-10.5 ms
// (bench/RESULTS.md). Lambert light varies slowly across a triangle, so per vertex and per
// pixel differ by at most 2 grey levels on a smooth sphere (renderer_test); flat faces are
// identical.
constexpr char kLambertVertexShader[] = R"(#version 330 core
layout(location = 0) in vec3 position_M;
layout(location = 1) in vec3 normal_M;
uniform mat4 clip_from_model;
uniform mat3 R_WM;
uniform float ambient;
uniform int light_count;
uniform vec3 toward_light[2];
uniform float light_intensity[2];
out float diffuse_front;
out float diffuse_back;
void main() {
  gl_Position = clip_from_model * vec4(position_M, 1.0);
  vec3 n = normalize(R_WM * normal_M);
  diffuse_front = ambient;
  diffuse_back = ambient;
  for (int i = 0; i < light_count; ++i) {
    float facing = dot(n, toward_light[i]);
    diffuse_front += light_intensity[i] * max(facing, 0.0);
    diffuse_back += light_intensity[i] * max(-facing, 0.0);
  }
}
)";

constexpr char kLambertFragmentShader[] = R"(#version 330 core
in float diffuse_front;
in float diffuse_back;
uniform vec4 item_color;
out vec4 frag_color;
void main() {
  float diffuse = gl_FrontFacing ? diffuse_front : diffuse_back;
  frag_color = vec4(min(item_color.rgb * diffuse, vec3(1.0)), item_color.a);
}
)";

// Exact depth, for the draws whose depth is read back (top views' heights). The rasterizer
// tests coverage on vertices snapped to its sub-pixel grid (1/256 px in llvmpipe) but
// interpolates depth on the plane through the exact vertices. A triangle seen nearly edge-on (a
// wall standing vertical in the pose) has a plane as steep as its projection is thin, so at a
// pixel centre that the snapped triangle covers and the exact one misses by a fraction of a
// sub-pixel step, the depth was extrapolated far outside the triangle, up to the ends of the
// depth range: heights millimetres above the part's top or below the table (issue 18,
// docs/ALGORITHMS.md section 7). So a geometry shader hands each triangle's own depths to the
// fragment shader, which
//   - for a triangle thinner than kSliverWidthPx (seen edge-on): takes the depth the camera
//     sees of it along the line through the pixel, the nearest point of its cross-section at
//     the pixel's position along its longest side (computed from gl_FragCoord, with nothing
//     interpolated across the triangle);
//   - for any triangle: keeps the depth inside the triangle's depth range.
constexpr char kSliverWidthPx[] = "0.0625";  // 1/16 px: 16 llvmpipe sub-pixel steps

struct Varying {
  const char* type;
  const char* name;
};

// The geometry shader passing `varyings` through (renamed NAME_g) with the triangle's depths.
std::string ExactDepthGeometryShader(std::span<const Varying> varyings) {
  std::string source =
      "#version 330 core\n"
      "layout(triangles) in;\n"
      "layout(triangle_strip, max_vertices = 3) out;\n"
      "uniform vec2 viewport_px;\n"
      "flat out vec2 depth_range;\n"
      "flat out vec4 sliver_axis;\n"    // window origin xy, unit direction zw (0: no sliver)
      "flat out vec3 sliver_t;\n"       // corners' positions along the axis, ascending
      "flat out vec3 sliver_depth;\n";  // their window depths
  for (const Varying& v : varyings) {
    source +=
        std::string("in ") + v.type + " " + v.name + "[];\nout " + v.type + " " + v.name + "_g;\n";
  }
  source += std::string(
                "void main() {\n"
                "  vec2 w[3];\n"
                "  float d[3];\n"
                "  for (int i = 0; i < 3; ++i) {\n"
                "    vec3 ndc = gl_in[i].gl_Position.xyz / gl_in[i].gl_Position.w;\n"
                "    w[i] = (ndc.xy * 0.5 + 0.5) * viewport_px;\n"
                "    d[i] = ndc.z * 0.5 + 0.5;\n"
                "  }\n"
                "  vec2 range = vec2(min(min(d[0], d[1]), d[2]), max(max(d[0], d[1]), d[2]));\n"
                "  int k = 0;\n"  // the longest side runs from corner k to corner k + 1
                "  float longest = 0.0;\n"
                "  for (int i = 0; i < 3; ++i) {\n"
                "    float len = length(w[(i + 1) % 3] - w[i]);\n"
                "    if (len > longest) { longest = len; k = i; }\n"
                "  }\n"
                "  vec2 a = w[1] - w[0], b = w[2] - w[0];\n"
                "  vec4 axis = vec4(0.0);\n"
                "  vec3 t = vec3(0.0), depth = vec3(0.0);\n"
                "  if (longest > 0.0 && abs(a.x * b.y - a.y * b.x) < ") +
            kSliverWidthPx +
            " * longest) {\n"
            "    vec2 dir = (w[(k + 1) % 3] - w[k]) / longest;\n"
            "    axis = vec4(w[k], dir);\n"
            "    for (int i = 0; i < 3; ++i) { t[i] = dot(w[i] - w[k], dir); depth[i] = d[i]; }\n"
            "    for (int i = 0; i < 2; ++i) {\n"
            "      for (int j = 0; j < 2 - i; ++j) {\n"
            "        if (t[j] > t[j + 1]) {\n"
            "          float s = t[j]; t[j] = t[j + 1]; t[j + 1] = s;\n"
            "          s = depth[j]; depth[j] = depth[j + 1]; depth[j + 1] = s;\n"
            "        }\n"
            "      }\n"
            "    }\n"
            "  }\n"
            "  for (int i = 0; i < 3; ++i) {\n"
            "    gl_Position = gl_in[i].gl_Position;\n"
            "    depth_range = range;\n"
            "    sliver_axis = axis;\n"
            "    sliver_t = t;\n"
            "    sliver_depth = depth;\n";
  for (const Varying& v : varyings) {
    source += std::string("    ") + v.name + "_g = " + v.name + "[i];\n";
  }
  source +=
      "    EmitVertex();\n"
      "  }\n"
      "  EndPrimitive();\n"
      "}\n";
  return source;
}

// The depth of a fragment of a sliver: along the axis, the nearer of its long side and the
// path over its third corner; elsewhere the interpolated depth kept in the triangle's range.
constexpr char kExactDepthFunction[] = R"(flat in vec2 depth_range;
flat in vec4 sliver_axis;
flat in vec3 sliver_t;
flat in vec3 sliver_depth;
float Along(float t, float t0, float t1, float d0, float d1) {
  return t1 > t0 ? mix(d0, d1, clamp((t - t0) / (t1 - t0), 0.0, 1.0)) : min(d0, d1);
}
float ExactDepth() {
  if (sliver_axis.zw == vec2(0.0)) return clamp(gl_FragCoord.z, depth_range.x, depth_range.y);
  float t = dot(gl_FragCoord.xy - sliver_axis.xy, sliver_axis.zw);
  float whole = Along(t, sliver_t.x, sliver_t.z, sliver_depth.x, sliver_depth.z);
  float part = t < sliver_t.y ? Along(t, sliver_t.x, sliver_t.y, sliver_depth.x, sliver_depth.y)
                              : Along(t, sliver_t.y, sliver_t.z, sliver_depth.y, sliver_depth.z);
  return min(whole, part);
}
)";

// `fragment_source` reading the geometry shader's NAME_g varyings, writing ExactDepth().
std::string ExactDepthFragmentShader(const char* fragment_source,
                                     std::span<const Varying> varyings) {
  std::string source = fragment_source;
  std::string defines;
  for (const Varying& v : varyings) {
    defines += std::string("#define ") + v.name + " " + v.name + "_g\n";
  }
  const std::string version = "#version 330 core\n";
  const std::string main = "void main() {\n";
  source.insert(source.find(main) + main.size(), "  gl_FragDepth = ExactDepth();\n");
  source.insert(source.find(main), kExactDepthFunction);
  source.insert(version.size(), defines);
  return source;
}

constexpr Varying kFullVaryings[] = {{"vec3", "normal_W"}, {"vec4", "base_color"}};
constexpr Varying kLambertVaryings[] = {{"float", "diffuse_front"}, {"float", "diffuse_back"}};

core::Status GlErrorStatus(GLenum error, const char* where) {
  if (error == GL_OUT_OF_MEMORY) {
    return core::ResourceExhaustedError("gl_out_of_memory",
                                        std::string("out of memory in ") + where);
  }
  return core::InternalError("gl_error",
                             std::string("OpenGL error ") + std::to_string(error) + " in " + where);
}

// Unit face normals and the triangles around each vertex.
struct MeshTopology {
  std::vector<Eigen::Vector3d> face_normal;  // area-weighted
  std::vector<Eigen::Vector3d> face_unit;    // zero for degenerate triangles
  std::vector<int> first;                    // CSR offsets into `incident`, per vertex
  std::vector<int> incident;                 // triangle indices
};

MeshTopology TopologyOf(const geometry::TriangleMesh& mesh) {
  MeshTopology topo;
  const size_t n = mesh.triangles.size();
  topo.face_normal.resize(n);
  topo.face_unit.resize(n);
  std::vector<int> count(mesh.vertices.size() + 1, 0);
  for (size_t t = 0; t < n; ++t) {
    const geometry::Triangle& tri = mesh.triangles[t];
    const Eigen::Vector3d& a = mesh.vertices[tri[0]];
    topo.face_normal[t] = (mesh.vertices[tri[1]] - a).cross(mesh.vertices[tri[2]] - a);
    const double norm = topo.face_normal[t].norm();
    topo.face_unit[t] =
        norm > 0 ? Eigen::Vector3d(topo.face_normal[t] / norm) : Eigen::Vector3d::Zero();
    for (int v : tri) ++count[v + 1];
  }
  for (size_t v = 1; v < count.size(); ++v) count[v] += count[v - 1];
  topo.first = count;
  topo.incident.resize(3 * n);
  for (size_t t = 0; t < n; ++t) {
    for (int v : mesh.triangles[t]) topo.incident[count[v]++] = static_cast<int>(t);
  }
  return topo;
}

// Vertex and index buffers of a mesh: one vertex per distinct (position, normal, colour), so
// smooth surfaces share their vertices and the vertex shader runs once per vertex.
struct Geometry {
  std::vector<Vertex> vertices;
  std::vector<std::uint32_t> indices;  // three per triangle, in the mesh's order
};

// Per-corner normals: the area-weighted mean of the triangles at the corner's vertex whose
// normal lies within the crease angle of the corner's own triangle.
Geometry GeometryOf(const geometry::TriangleMesh& mesh, const MeshTopology& topo,
                    std::span<const Rgb> colors, const Eigen::Vector3d& center_M,
                    double crease_angle_deg) {
  const double cos_crease = std::cos(crease_angle_deg * std::numbers::pi / 180.0);
  Geometry out;
  out.indices.reserve(3 * mesh.triangles.size());
  std::vector<std::vector<std::uint32_t>> copies(mesh.vertices.size());  // per mesh vertex
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3d& own = topo.face_unit[t];
    const Rgb color = colors.empty() ? Rgb{255, 255, 255} : colors[t];
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.triangles[t][k];
      Eigen::Vector3d normal = own;
      if (crease_angle_deg > 0 && own.squaredNorm() > 0) {
        normal.setZero();
        for (int i = topo.first[v]; i < topo.first[v + 1]; ++i) {
          const int other = topo.incident[i];
          if (topo.face_unit[other].dot(own) >= cos_crease) normal += topo.face_normal[other];
        }
        normal.normalize();
      }
      if (normal.squaredNorm() == 0) normal = Eigen::Vector3d::UnitZ();
      Vertex corner{};
      const Eigen::Vector3d p = mesh.vertices[v] - center_M;
      for (int i = 0; i < 3; ++i) {
        corner.position[i] = static_cast<float>(p[i]);
        corner.normal[i] = static_cast<float>(normal[i]);
      }
      corner.color[0] = color.r;
      corner.color[1] = color.g;
      corner.color[2] = color.b;
      corner.color[3] = 255;
      // Reuse an identical copy of this vertex when there is one.
      std::uint32_t index = static_cast<std::uint32_t>(out.vertices.size());
      for (std::uint32_t candidate : copies[v]) {
        if (SameVertex(out.vertices[candidate], corner)) index = candidate;
      }
      if (index == out.vertices.size()) {
        out.vertices.push_back(corner);
        copies[v].push_back(index);
      }
      out.indices.push_back(index);
    }
  }
  return out;
}

// Whether the mesh bounds a solid with outward triangles: at every vertex, the edges leaving
// it (distinct) are the edges arriving at it reversed, and the volume is positive. Then back
// faces are always hidden and need not be drawn.
bool IsClosedOutward(const geometry::TriangleMesh& mesh, const MeshTopology& topo) {
  std::vector<int> leaving, arriving;
  for (size_t v = 0; v + 1 < topo.first.size(); ++v) {
    leaving.clear();
    arriving.clear();
    for (int i = topo.first[v]; i < topo.first[v + 1]; ++i) {
      const geometry::Triangle& tri = mesh.triangles[topo.incident[i]];
      const int k = tri[0] == static_cast<int>(v) ? 0 : tri[1] == static_cast<int>(v) ? 1 : 2;
      leaving.push_back(tri[(k + 1) % 3]);
      arriving.push_back(tri[(k + 2) % 3]);
    }
    std::sort(leaving.begin(), leaving.end());
    std::sort(arriving.begin(), arriving.end());
    if (leaving != arriving ||
        std::adjacent_find(leaving.begin(), leaving.end()) != leaving.end()) {
      return false;
    }
  }
  double volume6 = 0;
  for (const geometry::Triangle& tri : mesh.triangles) {
    volume6 += mesh.vertices[tri[0]].dot(mesh.vertices[tri[1]].cross(mesh.vertices[tri[2]]));
  }
  return volume6 > 0;
}

core::Status ValidateMesh(const geometry::TriangleMesh& mesh, std::span<const Rgb> colors) {
  if (mesh.triangles.empty() || mesh.vertices.empty()) {
    return core::InvalidArgumentError("bad_mesh", "the mesh has no triangles");
  }
  if (!colors.empty() && colors.size() != mesh.triangles.size()) {
    return core::InvalidArgumentError(
        "bad_mesh", "got " + std::to_string(colors.size()) + " triangle colours for " +
                        std::to_string(mesh.triangles.size()) + " triangles");
  }
  for (const Eigen::Vector3d& p : mesh.vertices) {
    if (!p.allFinite()) return core::InvalidArgumentError("bad_mesh", "a vertex is not finite");
  }
  const int n = static_cast<int>(mesh.vertices.size());
  for (const geometry::Triangle& tri : mesh.triangles) {
    for (int v : tri) {
      if (v < 0 || v >= n) {
        return core::InvalidArgumentError("bad_mesh", "a triangle index is out of range");
      }
    }
  }
  return core::OkStatus();
}

core::Status ValidateScene(const Scene& scene, Readback readback) {
  const Camera& c = scene.camera;
  if (c.width_px < 1 || c.height_px < 1 || c.width_px > kMaxImageSide ||
      c.height_px > kMaxImageSide) {
    return core::InvalidArgumentError(
        "bad_size", "image size " + std::to_string(c.width_px) + "x" + std::to_string(c.height_px) +
                        " is outside 1.." + std::to_string(kMaxImageSide));
  }
  if (scene.lighting.lights.size() > static_cast<size_t>(kMaxLights)) {
    return core::InvalidArgumentError("bad_scene", "at most 2 lights");
  }
  if (scene.samples != 1 && scene.samples != 4) {
    return core::InvalidArgumentError("bad_scene", "samples must be 1 or 4");
  }
  if (scene.samples > 1 && readback == Readback::kColorAndDepth) {
    return core::InvalidArgumentError("bad_scene", "depth is read back only without multisampling");
  }
  if (!c.clip_from_world.allFinite()) {
    return core::InvalidArgumentError("bad_scene", "the camera matrix is not finite");
  }
  for (const DrawItem& item : scene.items) {
    if (item.blend == Blend::kTranslucent && !(item.opacity > 0 && item.opacity <= 1)) {
      return core::InvalidArgumentError("bad_scene", "opacity must lie in (0, 1]");
    }
  }
  return core::OkStatus();
}

// One framebuffer with colour (RGBA8) and depth (32-bit float) renderbuffers.
struct Target {
  GLuint framebuffer = 0;
  GLuint color = 0;
  GLuint depth = 0;
  int width = 0;
  int height = 0;
  int samples = 0;
};

// A linked shader program and its uniform locations (-1 for those it does not use, which GL
// then ignores).
struct Program {
  GLuint id = 0;
  std::map<std::string, GLint, std::less<>> uniforms;
};

struct GpuMesh {
  GLuint vertex_array = 0;
  GLuint buffers[2] = {0, 0};  // vertices, indices
  GLsizei index_count = 0;
  bool closed_outward = false;
  Eigen::Vector3d center_M;
};

class GlRenderer final : public Renderer {
 public:
  GlRenderer(std::unique_ptr<GlContext> context, Gl gl)
      : context_(std::move(context)),
        gl_(gl),
        owner_(std::this_thread::get_id()),
        serial_(NextSerial()) {}
  GlRenderer(const GlRenderer&) = delete;
  GlRenderer& operator=(const GlRenderer&) = delete;
  // GL objects die with the context, which the backend destroys.
  ~GlRenderer() override = default;

  core::Status Init();

  core::Result<MeshHandle> AddMesh(const geometry::TriangleMesh& mesh_M,
                                   std::span<const Rgb> triangle_colors,
                                   const MeshUploadOptions& options) override;
  core::Status RemoveMesh(const MeshHandle& mesh) override;
  core::Result<Frame> Draw(const Scene& scene, Readback readback) override;
  core::Status DrawInto(const Scene& scene, Readback readback, Frame& frame) override;
  std::string Description() const override { return description_; }

 private:
  // The owner thread check, then this renderer's context made current.
  core::Status Prepare();
  core::Status CheckGl(const char* where) const;
  core::Result<GLuint> CompileShader(GLenum type, const char* source) const;
  core::Result<Program> LinkProgram(const char* vertex_source, const char* fragment_source,
                                    const char* geometry_source = nullptr) const;
  core::Status EnsureTarget(Target& target, int width, int height, int samples);
  void SetLighting(const Scene& scene, const Program& program) const;
  const Program& ProgramFor(const Scene& scene, const DrawItem& item, Readback readback) const;
  core::Status DrawItems(const Scene& scene, Blend pass, Readback readback) const;
  void ReadBack(int width, int height, Readback readback, Frame& frame);

  std::unique_ptr<GlContext> context_;
  Gl gl_;
  // The owner's mesh lookup: a handle of this renderer, still uploaded.
  const GpuMesh* Find(const MeshHandle& mesh) const;
  static std::uint64_t NextSerial() {
    static std::atomic<std::uint64_t> next{1};
    return next++;
  }

  std::thread::id owner_;
  std::uint64_t serial_;
  std::string description_;
  Program full_;              // per-pixel lighting, highlights, per-triangle colours
  Program lambert_;           // per-vertex Lambert in one colour: see kLambertVertexShader
  Program full_exact_depth_;  // the same two with exact depth: see kSliverWidthPx
  Program lambert_exact_depth_;
  std::map<int, GpuMesh> meshes_;
  int next_mesh_id_ = 0;
  Target single_;  // exact coverage; also the resolve target of `multi_`
  Target multi_;   // 4x multisampled
  // Read-back scratch, kept between frames (fresh megabytes each frame cost page faults).
  std::vector<std::uint8_t> rgba_;
  std::vector<float> depth_;
};

core::Status GlRenderer::Prepare() {
  if (std::this_thread::get_id() != owner_) {
    return core::FailedPreconditionError("wrong_thread",
                                         "a Renderer is used only on the thread that created it");
  }
  return context_->MakeCurrent();
}

const GpuMesh* GlRenderer::Find(const MeshHandle& mesh) const {
  auto it = meshes_.find(mesh.id);
  return mesh.renderer == serial_ && it != meshes_.end() ? &it->second : nullptr;
}

core::Status GlRenderer::CheckGl(const char* where) const {
  const GLenum error = gl_.GetError();
  return error == GL_NO_ERROR ? core::OkStatus() : GlErrorStatus(error, where);
}

core::Result<GLuint> GlRenderer::CompileShader(GLenum type, const char* source) const {
  const GLuint shader = gl_.CreateShader(type);
  gl_.ShaderSource(shader, 1, &source, nullptr);
  gl_.CompileShader(shader);
  GLint ok = GL_FALSE;
  gl_.GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[1024] = {};
    gl_.GetShaderInfoLog(shader, sizeof(log), nullptr, log);
    gl_.DeleteShader(shader);
    return core::UnavailableError("no_gl_context", std::string("shader does not compile: ") + log);
  }
  return shader;
}

core::Result<Program> GlRenderer::LinkProgram(const char* vertex_source,
                                              const char* fragment_source,
                                              const char* geometry_source) const {
  POSEDB_ASSIGN_OR_RETURN(const GLuint vs, CompileShader(GL_VERTEX_SHADER, vertex_source));
  POSEDB_ASSIGN_OR_RETURN(const GLuint fs, CompileShader(GL_FRAGMENT_SHADER, fragment_source));
  GLuint gs = 0;
  if (geometry_source != nullptr) {
    POSEDB_ASSIGN_OR_RETURN(gs, CompileShader(GL_GEOMETRY_SHADER, geometry_source));
  }
  Program program;
  program.id = gl_.CreateProgram();
  gl_.AttachShader(program.id, vs);
  gl_.AttachShader(program.id, fs);
  if (gs != 0) gl_.AttachShader(program.id, gs);
  gl_.LinkProgram(program.id);
  gl_.DeleteShader(vs);
  gl_.DeleteShader(fs);
  if (gs != 0) gl_.DeleteShader(gs);
  GLint ok = GL_FALSE;
  gl_.GetProgramiv(program.id, GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[1024] = {};
    gl_.GetProgramInfoLog(program.id, sizeof(log), nullptr, log);
    return core::UnavailableError("no_gl_context", std::string("shaders do not link: ") + log);
  }
  for (const char* name : {"clip_from_model", "R_WM", "item_color", "use_vertex_color", "ambient",
                           "light_count", "toward_light", "light_intensity", "toward_viewer",
                           "specular", "shininess", "viewport_px"}) {
    program.uniforms[name] = gl_.GetUniformLocation(program.id, name);
  }
  return program;
}

core::Status GlRenderer::Init() {
  const auto* renderer = reinterpret_cast<const char*>(gl_.GetString(GL_RENDERER));
  const auto* version = reinterpret_cast<const char*>(gl_.GetString(GL_VERSION));
  description_ = context_->backend() + ": " + (renderer ? renderer : "?") + ", OpenGL " +
                 (version ? version : "?");
  POSEDB_ASSIGN_OR_RETURN(full_, LinkProgram(kVertexShader, kFragmentShader));
  POSEDB_ASSIGN_OR_RETURN(lambert_, LinkProgram(kLambertVertexShader, kLambertFragmentShader));
  POSEDB_ASSIGN_OR_RETURN(
      full_exact_depth_,
      LinkProgram(kVertexShader, ExactDepthFragmentShader(kFragmentShader, kFullVaryings).c_str(),
                  ExactDepthGeometryShader(kFullVaryings).c_str()));
  POSEDB_ASSIGN_OR_RETURN(
      lambert_exact_depth_,
      LinkProgram(kLambertVertexShader,
                  ExactDepthFragmentShader(kLambertFragmentShader, kLambertVaryings).c_str(),
                  ExactDepthGeometryShader(kLambertVaryings).c_str()));
  gl_.PixelStorei(GL_PACK_ALIGNMENT, 1);
  return CheckGl("initialisation");
}

core::Result<MeshHandle> GlRenderer::AddMesh(const geometry::TriangleMesh& mesh_M,
                                             std::span<const Rgb> triangle_colors,
                                             const MeshUploadOptions& options) {
  POSEDB_RETURN_IF_ERROR(Prepare());
  POSEDB_RETURN_IF_ERROR(ValidateMesh(mesh_M, triangle_colors));
  Eigen::Vector3d lo = mesh_M.vertices[0], hi = mesh_M.vertices[0];
  for (const Eigen::Vector3d& p : mesh_M.vertices) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  MeshHandle handle;
  handle.id = next_mesh_id_++;
  handle.renderer = serial_;
  handle.center_M = 0.5 * (lo + hi);
  for (const Eigen::Vector3d& p : mesh_M.vertices) {
    handle.radius_mm = std::max(handle.radius_mm, (p - handle.center_M).norm());
  }
  handle.vertices_M = std::make_shared<const std::vector<Eigen::Vector3d>>(mesh_M.vertices);
  const MeshTopology topo = TopologyOf(mesh_M);
  const Geometry geometry =
      GeometryOf(mesh_M, topo, triangle_colors, handle.center_M, options.crease_angle_deg);

  // One interleaved vertex buffer and one index buffer, described once by a vertex array.
  GpuMesh gpu;
  gpu.center_M = handle.center_M;
  gpu.index_count = static_cast<GLsizei>(geometry.indices.size());
  gpu.closed_outward = IsClosedOutward(mesh_M, topo);
  gl_.GenVertexArrays(1, &gpu.vertex_array);
  gl_.BindVertexArray(gpu.vertex_array);
  gl_.GenBuffers(2, gpu.buffers);
  gl_.BindBuffer(GL_ARRAY_BUFFER, gpu.buffers[0]);
  gl_.BufferData(GL_ARRAY_BUFFER,
                 static_cast<GLsizeiptr>(geometry.vertices.size() * sizeof(Vertex)),
                 geometry.vertices.data(), GL_STATIC_DRAW);
  gl_.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, gpu.buffers[1]);
  gl_.BufferData(GL_ELEMENT_ARRAY_BUFFER,
                 static_cast<GLsizeiptr>(geometry.indices.size() * sizeof(std::uint32_t)),
                 geometry.indices.data(), GL_STATIC_DRAW);
  const auto stride = static_cast<GLsizei>(sizeof(Vertex));
  gl_.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride,
                          BufferOffset(offsetof(Vertex, position)));
  gl_.VertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride, BufferOffset(offsetof(Vertex, normal)));
  gl_.VertexAttribPointer(2, 4, GL_UNSIGNED_BYTE, GL_TRUE, stride,
                          BufferOffset(offsetof(Vertex, color)));
  for (GLuint i = 0; i < 3; ++i) gl_.EnableVertexAttribArray(i);
  gl_.BindVertexArray(0);
  if (core::Status status = CheckGl("mesh upload"); !status.ok()) {
    gl_.DeleteBuffers(2, gpu.buffers);
    gl_.DeleteVertexArrays(1, &gpu.vertex_array);
    return status;
  }
  meshes_[handle.id] = gpu;
  return handle;
}

core::Status GlRenderer::RemoveMesh(const MeshHandle& mesh) {
  POSEDB_RETURN_IF_ERROR(Prepare());
  auto it = meshes_.find(mesh.id);
  if (mesh.renderer != serial_ || it == meshes_.end()) {
    return core::NotFoundError("unknown_mesh", "no such mesh in this renderer");
  }
  gl_.DeleteBuffers(2, it->second.buffers);
  gl_.DeleteVertexArrays(1, &it->second.vertex_array);
  meshes_.erase(it);
  return CheckGl("mesh removal");
}

core::Status GlRenderer::EnsureTarget(Target& target, int width, int height, int samples) {
  if (target.framebuffer != 0 && target.width == width && target.height == height &&
      target.samples == samples) {
    return core::OkStatus();
  }
  if (target.framebuffer == 0) {
    gl_.GenFramebuffers(1, &target.framebuffer);
    gl_.GenRenderbuffers(1, &target.color);
    gl_.GenRenderbuffers(1, &target.depth);
  }
  const int gl_samples = samples > 1 ? samples : 0;
  gl_.BindRenderbuffer(GL_RENDERBUFFER, target.color);
  gl_.RenderbufferStorageMultisample(GL_RENDERBUFFER, gl_samples, GL_RGBA8, width, height);
  gl_.BindRenderbuffer(GL_RENDERBUFFER, target.depth);
  gl_.RenderbufferStorageMultisample(GL_RENDERBUFFER, gl_samples, GL_DEPTH_COMPONENT32F, width,
                                     height);
  gl_.BindFramebuffer(GL_FRAMEBUFFER, target.framebuffer);
  gl_.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, target.color);
  gl_.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, target.depth);
  POSEDB_RETURN_IF_ERROR(CheckGl("framebuffer allocation"));
  if (gl_.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    target.width = 0;
    return core::InternalError("gl_error", "the framebuffer is incomplete");
  }
  target.width = width;
  target.height = height;
  target.samples = samples;
  return core::OkStatus();
}

void GlRenderer::SetLighting(const Scene& scene, const Program& program) const {
  const Lighting& lighting = scene.lighting;
  float toward_light[2 * 3] = {};
  float intensity[2] = {};
  for (size_t i = 0; i < lighting.lights.size(); ++i) {
    const Eigen::Vector3d l = lighting.lights[i].toward_light_W.normalized();
    for (int k = 0; k < 3; ++k) toward_light[3 * i + k] = static_cast<float>(l[k]);
    intensity[i] = static_cast<float>(lighting.lights[i].intensity);
  }
  const Eigen::Vector3f viewer = scene.camera.toward_viewer_W.normalized().cast<float>();
  const auto& uniforms = program.uniforms;
  gl_.UseProgram(program.id);
  gl_.Uniform1f(uniforms.at("ambient"), static_cast<float>(lighting.ambient));
  gl_.Uniform1i(uniforms.at("light_count"), static_cast<GLint>(lighting.lights.size()));
  gl_.Uniform3fv(uniforms.at("toward_light"), 2, toward_light);
  gl_.Uniform1fv(uniforms.at("light_intensity"), 2, intensity);
  gl_.Uniform3fv(uniforms.at("toward_viewer"), 1, viewer.data());
  gl_.Uniform1f(uniforms.at("specular"), static_cast<float>(lighting.specular));
  gl_.Uniform1f(uniforms.at("shininess"), static_cast<float>(lighting.shininess));
}

const Program& GlRenderer::ProgramFor(const Scene& scene, const DrawItem& item,
                                      Readback readback) const {
  const bool plain = item.coloring == Coloring::kUniform && scene.lighting.specular == 0;
  if (readback == Readback::kColorAndDepth) return plain ? lambert_exact_depth_ : full_exact_depth_;
  return plain ? lambert_ : full_;
}

core::Status GlRenderer::DrawItems(const Scene& scene, Blend pass, Readback readback) const {
  const float viewport_px[2] = {static_cast<float>(scene.camera.width_px),
                                static_cast<float>(scene.camera.height_px)};
  for (const DrawItem& item : scene.items) {
    if (item.blend != pass) continue;
    const GpuMesh* found = Find(item.mesh);
    if (found == nullptr) {
      return core::NotFoundError("unknown_mesh", "no such mesh in this renderer");
    }
    const GpuMesh& mesh = *found;
    // Composed in double, so only the final matrix is rounded to float.
    const Eigen::Matrix4d clip_from_model =
        scene.camera.clip_from_world * (item.X_WM * Eigen::Translation3d(mesh.center_M)).matrix();
    const Eigen::Matrix4f m = clip_from_model.cast<float>();
    const Eigen::Matrix3f r = item.X_WM.linear().cast<float>();
    const float alpha = item.blend == Blend::kTranslucent ? static_cast<float>(item.opacity) : 1.f;
    const float color[4] = {item.color.r / 255.f, item.color.g / 255.f, item.color.b / 255.f,
                            alpha};
    const Program& program = ProgramFor(scene, item, readback);
    const auto& uniforms = program.uniforms;
    gl_.UseProgram(program.id);
    gl_.UniformMatrix4fv(uniforms.at("clip_from_model"), 1, GL_FALSE, m.data());
    gl_.UniformMatrix3fv(uniforms.at("R_WM"), 1, GL_FALSE, r.data());
    gl_.Uniform4fv(uniforms.at("item_color"), 1, color);
    gl_.Uniform1i(uniforms.at("use_vertex_color"), item.coloring == Coloring::kPerTriangle);
    gl_.Uniform2fv(uniforms.at("viewport_px"), 1, viewport_px);
    // A closed outward mesh hides its back faces: skipping them halves the rasterizing.
    if (mesh.closed_outward) {
      gl_.Enable(GL_CULL_FACE);
    } else {
      gl_.Disable(GL_CULL_FACE);
    }
    gl_.BindVertexArray(mesh.vertex_array);
    gl_.DrawElements(GL_TRIANGLES, mesh.index_count, GL_UNSIGNED_INT, nullptr);
  }
  gl_.BindVertexArray(0);
  return core::OkStatus();
}

// glReadPixels returns the bottom row first; the images keep the top row first.
void GlRenderer::ReadBack(int width, int height, Readback readback, Frame& frame) {
  frame.color.width = width;
  frame.color.height = height;
  frame.color.pixels.resize(static_cast<size_t>(width) * height * 3);
  rgba_.resize(static_cast<size_t>(width) * height * 4);
  gl_.ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl_.ReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rgba_.data());
  for (int v = 0; v < height; ++v) {
    const std::uint8_t* src = &rgba_[static_cast<size_t>(height - 1 - v) * width * 4];
    std::uint8_t* dst = &frame.color.at(0, v);
    for (int u = 0; u < width; ++u) {
      dst[3 * u + 0] = src[4 * u + 0];
      dst[3 * u + 1] = src[4 * u + 1];
      dst[3 * u + 2] = src[4 * u + 2];
    }
  }
  if (readback == Readback::kColorAndDepth) {
    depth_.resize(static_cast<size_t>(width) * height);
    gl_.ReadPixels(0, 0, width, height, GL_DEPTH_COMPONENT, GL_FLOAT, depth_.data());
    frame.depth.resize(depth_.size());
    for (int v = 0; v < height; ++v) {
      std::memcpy(&frame.depth[static_cast<size_t>(v) * width],
                  &depth_[static_cast<size_t>(height - 1 - v) * width], width * sizeof(float));
    }
  } else {
    frame.depth.clear();
  }
}

core::Result<Frame> GlRenderer::Draw(const Scene& scene, Readback readback) {
  Frame frame;
  POSEDB_RETURN_IF_ERROR(DrawInto(scene, readback, frame));
  return frame;
}

core::Status GlRenderer::DrawInto(const Scene& scene, Readback readback, Frame& frame) {
  POSEDB_RETURN_IF_ERROR(Prepare());
  POSEDB_RETURN_IF_ERROR(ValidateScene(scene, readback));
  const int width = scene.camera.width_px, height = scene.camera.height_px;
  POSEDB_RETURN_IF_ERROR(EnsureTarget(single_, width, height, 1));
  if (scene.samples > 1) POSEDB_RETURN_IF_ERROR(EnsureTarget(multi_, width, height, scene.samples));
  const Target& target = scene.samples > 1 ? multi_ : single_;

  gl_.BindFramebuffer(GL_FRAMEBUFFER, target.framebuffer);
  gl_.Viewport(0, 0, width, height);
  gl_.ClearColor(scene.background.r / 255.f, scene.background.g / 255.f, scene.background.b / 255.f,
                 1.f);
  gl_.ClearDepth(1.0);
  gl_.DepthMask(GL_TRUE);
  gl_.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  gl_.Enable(GL_DEPTH_TEST);
  gl_.DepthFunc(GL_LESS);
  gl_.CullFace(GL_BACK);
  gl_.FrontFace(GL_CCW);
  gl_.Disable(GL_BLEND);
  for (const Program* program : {&full_, &lambert_, &full_exact_depth_, &lambert_exact_depth_}) {
    SetLighting(scene, *program);
  }
  POSEDB_RETURN_IF_ERROR(DrawItems(scene, Blend::kOpaque, readback));

  // Translucent items blend over the opaque picture without hiding each other.
  gl_.Enable(GL_BLEND);
  gl_.BlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  gl_.DepthMask(GL_FALSE);
  POSEDB_RETURN_IF_ERROR(DrawItems(scene, Blend::kTranslucent, readback));
  gl_.DepthMask(GL_TRUE);
  gl_.Disable(GL_BLEND);

  if (scene.samples > 1) {
    gl_.BindFramebuffer(GL_READ_FRAMEBUFFER, multi_.framebuffer);
    gl_.BindFramebuffer(GL_DRAW_FRAMEBUFFER, single_.framebuffer);
    gl_.BlitFramebuffer(0, 0, width, height, 0, 0, width, height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  gl_.BindFramebuffer(GL_FRAMEBUFFER, single_.framebuffer);
  ReadBack(width, height, readback, frame);
  return CheckGl("draw");
}

}  // namespace

core::Result<std::unique_ptr<Renderer>> CreateGlRenderer(std::unique_ptr<GlContext> context) {
  Gl gl;
  POSEDB_RETURN_IF_ERROR(LoadGl(context->loader(), &gl));
  auto renderer = std::make_unique<GlRenderer>(std::move(context), gl);
  POSEDB_RETURN_IF_ERROR(renderer->Init());
  return std::unique_ptr<Renderer>(std::move(renderer));
}

}  // namespace posedb::render::internal
