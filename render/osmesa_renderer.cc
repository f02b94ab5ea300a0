// The OSMesa backend: an OpenGL 3.3 core context on Mesa's llvmpipe, current on the creating
// thread, drawing into framebuffer objects (the 1x1 OSMesa buffer is never drawn to).
#include <GL/osmesa.h>
#include <dlfcn.h>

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

// OSMesa is opened on first use rather than linked: it brings LLVM, whose loading and static
// constructors would cost every posedb process (a CLI call, a parser child) 30 ms and 45 MB.
struct OsMesaApi {
  decltype(&::OSMesaCreateContextAttribs) create_context = nullptr;
  decltype(&::OSMesaDestroyContext) destroy_context = nullptr;
  decltype(&::OSMesaMakeCurrent) make_current = nullptr;
  decltype(&::OSMesaGetCurrentContext) current_context = nullptr;
  decltype(&::OSMesaGetProcAddress) get_proc_address = nullptr;
  std::string error;
};

const OsMesaApi& Api() {
  static const OsMesaApi api = [] {
    OsMesaApi loaded;
    void* library = dlopen("libOSMesa.so.8", RTLD_NOW | RTLD_LOCAL);
    if (library == nullptr) {
      const char* why = dlerror();
      loaded.error = why != nullptr ? why : "dlopen failed";
      return loaded;
    }
    auto symbol = [library](const char* name) { return dlsym(library, name); };
    loaded.create_context =
        reinterpret_cast<decltype(loaded.create_context)>(symbol("OSMesaCreateContextAttribs"));
    loaded.destroy_context =
        reinterpret_cast<decltype(loaded.destroy_context)>(symbol("OSMesaDestroyContext"));
    loaded.make_current =
        reinterpret_cast<decltype(loaded.make_current)>(symbol("OSMesaMakeCurrent"));
    loaded.current_context =
        reinterpret_cast<decltype(loaded.current_context)>(symbol("OSMesaGetCurrentContext"));
    loaded.get_proc_address =
        reinterpret_cast<decltype(loaded.get_proc_address)>(symbol("OSMesaGetProcAddress"));
    if (!loaded.create_context || !loaded.destroy_context || !loaded.make_current ||
        !loaded.current_context || !loaded.get_proc_address) {
      loaded.error = "libOSMesa.so.8 lacks an OSMesa entry point";
    }
    return loaded;
  }();
  return api;
}

class OsMesaContext final : public internal::GlContext {
 public:
  explicit OsMesaContext(OSMesaContext context) : context_(context) {}
  OsMesaContext(const OsMesaContext&) = delete;
  OsMesaContext& operator=(const OsMesaContext&) = delete;
  ~OsMesaContext() override {
    std::lock_guard<std::mutex> lock(OsMesaLifecycleMutex());
    if (Api().current_context() == context_) {
      Api().make_current(nullptr, nullptr, GL_UNSIGNED_BYTE, 0, 0);
    }
    Api().destroy_context(context_);
  }

  core::Status MakeCurrent() override {
    if (Api().current_context() == context_) return core::OkStatus();
    if (!Api().make_current(context_, buffer_.data(), GL_UNSIGNED_BYTE, 1, 1)) {
      return core::UnavailableError("no_gl_context", "OSMesaMakeCurrent failed");
    }
    return core::OkStatus();
  }
  internal::GlProcLoader loader() const override { return Api().get_proc_address; }
  std::string backend() const override { return "OSMesa"; }

 private:
  OSMesaContext context_;
  std::array<unsigned char, 4> buffer_{};
};

}  // namespace

core::Result<std::unique_ptr<Renderer>> CreateOsMesaRenderer() {
  if (!Api().error.empty()) {
    return core::UnavailableError("no_osmesa", "OSMesa is not available: " + Api().error);
  }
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
    OSMesaContext raw = Api().create_context(attributes, nullptr);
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
