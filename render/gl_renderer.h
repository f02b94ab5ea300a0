#pragma once

#include <memory>
#include <string>

#include "core/result.h"
#include "render/renderer.h"

// Internal to render/: the OpenGL 3.3 core drawing that every backend shares. A backend makes a
// context current on the calling thread and hands it over; GL headers stay in the .cc files.
namespace posedb::render::internal {

using GlProc = void (*)();
using GlProcLoader = GlProc (*)(const char* name);

// A GL context, made on the thread that uses it.
class GlContext {
 public:
  virtual ~GlContext() = default;
  // Makes the context current on the calling thread unless it is already (another context
  // of the same thread may have been made current since). kUnavailable "no_gl_context".
  virtual core::Status MakeCurrent() = 0;
  // Looks up OpenGL functions of this context (OSMesaGetProcAddress, eglGetProcAddress).
  virtual GlProcLoader loader() const = 0;
  // The backend's name, e.g. "OSMesa".
  virtual std::string backend() const = 0;
};

// A Renderer that draws with `context`, which must be current on the calling thread; the
// renderer owns it and belongs to this thread (renderer.h). kUnavailable "no_gl_context" when a
// needed function is missing or the shaders do not build.
core::Result<std::unique_ptr<Renderer>> CreateGlRenderer(std::unique_ptr<GlContext> context);

}  // namespace posedb::render::internal
