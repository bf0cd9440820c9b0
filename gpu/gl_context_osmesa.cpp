// The OSMesa backend: a GL 4.5 core context on Mesa's software rasterizer (llvmpipe). Its
// 1x1 RGBA8 buffer only satisfies OSMesaMakeCurrent; all rendering goes to framebuffer objects.
#include <GL/osmesa.h>

#include <cstdint>
#include <memory>

#include "gl_native.h"
#include "gpu_error.h"

namespace vs::gpu {
namespace {

class OSMesaNative final : public NativeContext {
 public:
  OSMesaNative() {
    const int attribs[] = {OSMESA_FORMAT,
                           OSMESA_RGBA,
                           OSMESA_DEPTH_BITS,
                           0,
                           OSMESA_STENCIL_BITS,
                           0,
                           OSMESA_ACCUM_BITS,
                           0,
                           OSMESA_PROFILE,
                           OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION,
                           4,
                           OSMESA_CONTEXT_MINOR_VERSION,
                           5,
                           0};
    ctx_ = OSMesaCreateContextAttribs(attribs, nullptr);
    if (!ctx_)
      throw GpuError(
          "OSMesaCreateContextAttribs failed: no GL 4.5 core profile context from OSMesa "
          "(needs Mesa's llvmpipe; check LIBGL_ALWAYS_SOFTWARE / GALLIUM_DRIVER)");
    if (!OSMesaMakeCurrent(ctx_, pixel_, GL_UNSIGNED_BYTE, 1, 1)) {
      OSMesaDestroyContext(ctx_);
      throw GpuError("OSMesaMakeCurrent failed");
    }
  }
  void makeCurrent() override {
    if (OSMesaGetCurrentContext() == ctx_) return;
    if (!OSMesaMakeCurrent(ctx_, pixel_, GL_UNSIGNED_BYTE, 1, 1))
      throw GpuError("OSMesaMakeCurrent failed");
  }
  ~OSMesaNative() override { OSMesaDestroyContext(ctx_); }
  GetProcFn getProc() const override {
    return [](const char* name) -> void* {
      return reinterpret_cast<void*>(OSMesaGetProcAddress(name));
    };
  }

 private:
  OSMesaContext ctx_ = nullptr;
  uint8_t pixel_[4] = {0, 0, 0, 0};
};

}  // namespace

std::unique_ptr<NativeContext> createOSMesaNative() { return std::make_unique<OSMesaNative>(); }

}  // namespace vs::gpu
