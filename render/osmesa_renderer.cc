// The OSMesa backend: an OpenGL 3.3 core context on Mesa's llvmpipe, current on the creating
// thread, drawing into framebuffer objects (the 1x1 OSMesa buffer is never drawn to).
#include <GL/osmesa.h>

#include <array>
#include <memory>
#include <mutex>

#include "render/gl_renderer.h"
#include "render/renderer.h"

namespace posedb::render {
namespace {

// Context creation and destruction touch OSMesa's process-wide state; drawing does not.
std::mutex& OsMesaLifecycleMutex() {
  static std::mutex mu;
  return mu;
}

class OsMesaContext final : public internal::GlContext {
 public:
  explicit OsMesaContext(OSMesaContext context) : context_(context) {}
  OsMesaContext(const OsMesaContext&) = delete;
  OsMesaContext& operator=(const OsMesaContext&) = delete;
  ~OsMesaContext() override {
    std::lock_guard<std::mutex> lock(OsMesaLifecycleMutex());
    if (OSMesaGetCurrentContext() == context_) {
      OSMesaMakeCurrent(nullptr, nullptr, GL_UNSIGNED_BYTE, 0, 0);
    }
    OSMesaDestroyContext(context_);
  }

  core::Status MakeCurrent() override {
    if (OSMesaGetCurrentContext() == context_) return core::OkStatus();
    if (!OSMesaMakeCurrent(context_, buffer_.data(), GL_UNSIGNED_BYTE, 1, 1)) {
      return core::UnavailableError("no_gl_context", "OSMesaMakeCurrent failed");
    }
    return core::OkStatus();
  }
  internal::GlProcLoader loader() const override { return &OSMesaGetProcAddress; }
  std::string backend() const override { return "OSMesa"; }

 private:
  OSMesaContext context_;
  std::array<unsigned char, 4> buffer_{};
};

}  // namespace

core::Result<std::unique_ptr<Renderer>> CreateOsMesaRenderer() {
  std::unique_ptr<OsMesaContext> context;
  {
    std::lock_guard<std::mutex> lock(OsMesaLifecycleMutex());
    const int attributes[] = {OSMESA_FORMAT,
                              OSMESA_RGBA,
                              OSMESA_DEPTH_BITS,
                              0,
                              OSMESA_PROFILE,
                              OSMESA_CORE_PROFILE,
                              OSMESA_CONTEXT_MAJOR_VERSION,
                              3,
                              OSMESA_CONTEXT_MINOR_VERSION,
                              3,
                              0};
    OSMesaContext raw = OSMesaCreateContextAttribs(attributes, nullptr);
    if (raw == nullptr) {
      return core::UnavailableError("no_gl_context",
                                    "OSMesa cannot create an OpenGL 3.3 core context");
    }
    context = std::make_unique<OsMesaContext>(raw);
  }
  POSEDB_RETURN_IF_ERROR(context->MakeCurrent());
  return internal::CreateGlRenderer(std::move(context));
}

}  // namespace posedb::render
