// The EGL backend: desktop GL 4.5 core without a window, on the first EGL device
// (EGL_PLATFORM_DEVICE_EXT) or else the default display; surfaceless when the display offers
// EGL_KHR_surfaceless_context, else a 1x1 pbuffer. Meant for machines with a real GPU.
#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "gl_native.h"
#include "gpu_error.h"

namespace vs::gpu {
namespace {

std::string eglErrorText(const char* what) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%s failed (EGL error 0x%04x)", what, unsigned(eglGetError()));
  return buf;
}

bool hasExtension(const char* list, const char* name) {
  if (!list) return false;
  size_t n = std::strlen(name);
  for (const char* p = list; (p = std::strstr(p, name)) != nullptr; p += n)
    if ((p == list || p[-1] == ' ') && (p[n] == ' ' || p[n] == '\0')) return true;
  return false;
}

class EglNative final : public NativeContext {
 public:
  EglNative() {
    // Step 1: a display: the first device, else the default one.
    const char* clientExt = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (hasExtension(clientExt, "EGL_EXT_platform_device")) {
      auto queryDevices =
          reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
      auto platformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
          eglGetProcAddress("eglGetPlatformDisplayEXT"));
      EGLDeviceEXT device;
      EGLint count = 0;
      if (queryDevices && platformDisplay && queryDevices(1, &device, &count) && count > 0)
        display_ = platformDisplay(EGL_PLATFORM_DEVICE_EXT, device, nullptr);
    }
    if (display_ == EGL_NO_DISPLAY) display_ = eglGetDisplay(EGL_DEFAULT_DISPLAY);
    if (display_ == EGL_NO_DISPLAY) throw GpuError("EGL: no display");
    EGLint major = 0, minor = 0;
    if (!eglInitialize(display_, &major, &minor)) throw GpuError(eglErrorText("eglInitialize"));
    // Step 2: desktop GL, a config and a 4.5 core context.
    if (!eglBindAPI(EGL_OPENGL_API)) fail("eglBindAPI(EGL_OPENGL_API)");
    const EGLint configAttribs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE,
                                    EGL_OPENGL_BIT, EGL_NONE};
    EGLConfig config;
    EGLint configs = 0;
    if (!eglChooseConfig(display_, configAttribs, &config, 1, &configs) || configs == 0)
      fail("eglChooseConfig (pbuffer, desktop GL)");
    const EGLint contextAttribs[] = {EGL_CONTEXT_MAJOR_VERSION,
                                     4,
                                     EGL_CONTEXT_MINOR_VERSION,
                                     5,
                                     EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                     EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                     EGL_NONE};
    context_ = eglCreateContext(display_, config, EGL_NO_CONTEXT, contextAttribs);
    if (context_ == EGL_NO_CONTEXT) fail("eglCreateContext (GL 4.5 core)");
    // Step 3: current without a window.
    if (!hasExtension(eglQueryString(display_, EGL_EXTENSIONS), "EGL_KHR_surfaceless_context")) {
      const EGLint pbufferAttribs[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
      surface_ = eglCreatePbufferSurface(display_, config, pbufferAttribs);
      if (surface_ == EGL_NO_SURFACE) fail("eglCreatePbufferSurface");
    }
    if (!eglMakeCurrent(display_, surface_, surface_, context_)) fail("eglMakeCurrent");
  }
  ~EglNative() override { release(); }
  void makeCurrent() override {
    if (eglGetCurrentContext() == context_) return;
    if (!eglMakeCurrent(display_, surface_, surface_, context_))
      throw GpuError(eglErrorText("eglMakeCurrent"));
  }
  GetProcFn getProc() const override {
    return
        [](const char* name) -> void* { return reinterpret_cast<void*>(eglGetProcAddress(name)); };
  }

 private:
  [[noreturn]] void fail(const char* what) {
    std::string msg = "EGL: " + eglErrorText(what);
    release();
    throw GpuError(msg);
  }
  void release() {
    if (display_ == EGL_NO_DISPLAY) return;
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (surface_ != EGL_NO_SURFACE) eglDestroySurface(display_, surface_);
    if (context_ != EGL_NO_CONTEXT) eglDestroyContext(display_, context_);
    eglTerminate(display_);
    display_ = EGL_NO_DISPLAY;
  }
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  EGLSurface surface_ = EGL_NO_SURFACE;
};

}  // namespace

std::unique_ptr<NativeContext> createEglNative() { return std::make_unique<EglNative>(); }

}  // namespace vs::gpu
