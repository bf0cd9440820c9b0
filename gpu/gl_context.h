// @brief An offscreen GL 4.5 core context: OSMesa (llvmpipe, no GPU needed) or EGL (a real GPU,
// surfaceless). The context is current on the creating thread for its whole life; everything
// renders into framebuffer objects, so the context's own buffer format never matters.
#pragma once

#include <memory>
#include <string>

#include "gl_api.h"
#include "gl_native.h"

namespace vs::gpu {

GlBackend parseGlBackend(const std::string& name);  // "osmesa" | "egl"; throws InputError
const char* glBackendName(GlBackend b);

class GlContext {
 public:
  explicit GlContext(std::unique_ptr<NativeContext> native);
  const GlApi& gl() const { return gl_; }
  // Makes this context current on the calling thread (several may exist in one process).
  void makeCurrent() { native_->makeCurrent(); }
  // "<GL_RENDERER>, <GL_VERSION>" of the context.
  std::string description() const;
  // Throws GpuError with the pending GL error or KHR_debug error message, naming `where`.
  void check(const std::string& where) const;

 private:
  std::unique_ptr<NativeContext> native_;
  GlApi gl_;
};

// Creates and makes current a context of the backend; throws GpuError saying why it cannot.
std::unique_ptr<GlContext> createGlContext(GlBackend backend);

}  // namespace vs::gpu
