#include "gl_context.h"

#include <cstdio>
#include <mutex>
#include <string>

#include "base/error.h"
#include "gpu_error.h"

namespace vs::gpu {
namespace {

// KHR_debug messages of error type, collected by the callback and thrown by check().
std::mutex gDebugMutex;
std::string gDebugErrors;

void APIENTRY onDebugMessage(GLenum /*source*/, GLenum type, GLuint /*id*/, GLenum severity,
                             GLsizei length, const GLchar* message, const void* /*user*/) {
  if (type != GL_DEBUG_TYPE_ERROR && severity != GL_DEBUG_SEVERITY_HIGH) return;
  std::lock_guard<std::mutex> lock(gDebugMutex);
  if (!gDebugErrors.empty()) gDebugErrors += "; ";
  gDebugErrors.append(message,
                      length >= 0 ? size_t(length) : std::char_traits<char>::length(message));
}

}  // namespace

GlApi loadGlApi(GetProcFn getProc) {
  GlApi api;
#define VS_GL_LOAD(name, type)                               \
  api.name = reinterpret_cast<type>(getProc("gl" #name));    \
  if (!api.name)                                             \
    throw GpuError("the GL driver does not provide gl" #name \
                   " (GL 4.5 core "                          \
                   "needed)");
  VS_GL_FUNCTIONS(VS_GL_LOAD)
#undef VS_GL_LOAD
  return api;
}

GlBackend parseGlBackend(const std::string& name) {
  if (name == "osmesa") return GlBackend::OSMesa;
  if (name == "egl") return GlBackend::Egl;
  throw InputError("<command line>", "--gl", "unknown GL backend '" + name + "' (osmesa, egl)");
}

const char* glBackendName(GlBackend b) { return b == GlBackend::OSMesa ? "osmesa" : "egl"; }

GlContext::GlContext(std::unique_ptr<NativeContext> native) : native_(std::move(native)) {
  gl_ = loadGlApi(native_->getProc());
  GLint major = 0, minor = 0;
  gl_.GetIntegerv(GL_MAJOR_VERSION, &major);
  gl_.GetIntegerv(GL_MINOR_VERSION, &minor);
  if (major * 10 + minor < 45)
    throw GpuError("the context is GL " + std::to_string(major) + "." + std::to_string(minor) +
                   ", GL 4.5 core is needed (" + description() + ")");
  {
    std::lock_guard<std::mutex> lock(gDebugMutex);
    gDebugErrors.clear();
  }
  // KHR_debug (core in 4.3): driver-detected errors arrive with a message, not just a code.
  gl_.Enable(GL_DEBUG_OUTPUT);
#ifdef VOLSHADOW_GL_DEBUG
  gl_.Enable(GL_DEBUG_OUTPUT_SYNCHRONOUS);  // the message names the call that raised it
#endif
  gl_.DebugMessageCallback(onDebugMessage, nullptr);
  gl_.DebugMessageControl(GL_DONT_CARE, GL_DONT_CARE, GL_DONT_CARE, 0, nullptr, GL_TRUE);
}

std::string GlContext::description() const {
  auto str = [&](GLenum e) {
    const GLubyte* s = gl_.GetString(e);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
  };
  return str(GL_RENDERER) + ", " + str(GL_VERSION);
}

void GlContext::check(const std::string& where) const {
  GLenum err = gl_.GetError();
  std::string debug;
  {
    std::lock_guard<std::mutex> lock(gDebugMutex);
    debug.swap(gDebugErrors);
  }
  if (err == GL_NO_ERROR && debug.empty()) return;
  char code[32];
  std::snprintf(code, sizeof code, "0x%04x", unsigned(err));
  throw GpuError(where + ": GL error " + (err == GL_NO_ERROR ? std::string("(none)") : code) +
                 (debug.empty() ? "" : ": " + debug));
}

std::unique_ptr<GlContext> createGlContext(GlBackend backend) {
  if (backend == GlBackend::OSMesa) return std::make_unique<GlContext>(createOSMesaNative());
#ifdef VOLSHADOW_EGL
  return std::make_unique<GlContext>(createEglNative());
#else
  throw GpuError("this build has no EGL backend (libegl-dev was not found at configure time)");
#endif
}

}  // namespace vs::gpu
